"""Shared fixtures: the Table 1 system and a second bearing with another ball count."""

import pytest

from surrogate.physics.system import Bearing, System


@pytest.fixture(scope="session")
def table1():
    return System()


@pytest.fixture(scope="session")
def ten_balls():
    """A 10-ball variant of Table 1 (same rings, 6.5 mm balls), for selection rules at another Z."""
    mm = 1e-3
    return System(bearing=Bearing(ball_count=10, ball_diameter=6.5 * mm, inner_groove_radius=3.35 * mm,
                                  outer_groove_radius=3.75 * mm))


@pytest.fixture(scope="session")
def builtin():
    from surrogate.builtin import builtin_surrogate

    return builtin_surrogate()


@pytest.fixture(scope="session")
def default_allocation(builtin):
    import allocator

    a = allocator.allocate(surrogate=builtin)
    return a.spec, a.problem
