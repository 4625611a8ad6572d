import pytest

from surrogate.builtin import builtin_surrogate


@pytest.fixture(scope="session")
def builtin():
    return builtin_surrogate()


@pytest.fixture(scope="session")
def default_allocation(builtin):
    import allocator

    a = allocator.allocate(surrogate=builtin)
    return a.spec, a.problem
