"""Every error and warning wavetol raises, in one module (all importable from ``allocator``).

The base classes live in :mod:`surrogate.errors` (the simulation side raises them too) and are handed on here:

- :class:`WavetolError`: every error of wavetol;
- :class:`InvalidInputError` (a ``ValueError``): bad input, naming the field, its value and what is allowed;
  :class:`FileInputError` for a file's content, :class:`OutOfDomainError` for a query outside a surrogate's
  training domain, :class:`InfeasibleError` for requirements no allowed spectrum can meet;
- :class:`SolverError` (a ``RuntimeError``): a failed solve, which never yields a spec;
- :class:`CacheWarning`: a cached result that could not be used (it is rebuilt);
- :class:`CrossCheckWarning`: the convex cross-check of an IPOPT allocation failed or differs beyond its
  tolerance;
- :class:`UncheckedCouplingWarning`: a coupled band is crossed by a ball-pass line above ``coupling.lines``,
  which the allocation cannot budget.
"""

from __future__ import annotations

from surrogate.errors import CacheWarning, FileInputError, InvalidInputError, SolverError, WavetolError
from surrogate.model import OutOfDomainError


class InfeasibleError(InvalidInputError):
    """Requirements that no allowed spectrum can meet; the message names the constraint and the numbers."""


class CrossCheckWarning(UserWarning):
    """The convex (Clarabel) cross-check of an IPOPT allocation failed, or differs from it beyond its tolerance
    (:data:`allocator.allocation.solvers.CROSS_CHECK_TOLERANCE`, ``YIELD_CROSS_CHECK_TOLERANCE``); the spec
    records the cross-check."""


class UncheckedCouplingWarning(UserWarning):
    """A coupled band (a natural frequency, ``coupling.avoid``) is crossed in the speed range by a ball-pass line
    above ``coupling.lines`` (the surrogates resolve lines 1-3): the allocation does not budget it, ``verify``
    checks it."""


__all__ = ["CacheWarning", "CrossCheckWarning", "UncheckedCouplingWarning", "FileInputError", "InfeasibleError", "InvalidInputError",
           "OutOfDomainError", "SolverError", "WavetolError"]
