"""Verification of a spec by full simulation: :func:`verify` (any set of parts), the speed grid it shares."""

from .result import Verification
from .verify import verify

__all__ = ["Verification", "verify"]
