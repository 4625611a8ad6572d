import pytest

from surrogate.builtin import builtin_surrogate


@pytest.fixture(scope="session")
def builtin():
    return builtin_surrogate()


@pytest.fixture(scope="session")
def default_allocation(builtin):
    from allocator.allocate import allocate
    from allocator.settings import Settings
    from surrogate.physics.system import System

    spec, problem = allocate(System(), Settings(), builtin)
    return spec, problem
