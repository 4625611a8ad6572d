"""wavetol's allocation side: order-resolved waviness tolerances from vibration requirements.

    import allocator
    a = allocator.allocate()              # the built-in Table 1 case
    print(a.spec.part("outer").forbidden_orders)
    a.spec.save("spec.json")
    spec = allocator.Spec.load("spec.json")

Names are imported on first use, so ``import allocator`` (and ``wavetol --help``) stays light.
"""

from __future__ import annotations


from surrogate import __version__
from surrogate._lazy import lazy_names

_WHERE = {
    "Settings": ".settings", "Limits": ".settings", "Coupling": ".settings", "AvoidBand": ".settings",
    "CostModel": ".settings", "ProcessFloors": ".settings", "with_overrides": ".settings",
    "load_settings": ".config", "load_case": ".config",
    "allocate": ".pipeline", "Allocation": ".pipeline", "resolve_surrogate": ".pipeline",
    "CrossCheckWarning": ".solvers",
    "WavetolError": "surrogate.errors", "InvalidInputError": "surrogate.errors", "SolverError": "surrogate.errors",
    "FileInputError": "surrogate.errors", "OutOfDomainError": "surrogate.model", "CacheWarning": "surrogate.errors",
    "AllocationProblem": ".problem", "InfeasibleError": ".problem",
    "Kind": ".combination", "CombinationRule": ".combination", "line_of": ".combination",
    "SolveResult": ".solvers", "solve": ".solvers",
    "Spec": ".spec", "OrderTolerance": ".spec", "SurrogateSource": ".spec",
    "verify": ".verification", "sweep": ".sweeps", "plot_sweep": ".sweeps", "Drawing": ".drawing", "DrawingBand": ".drawing",
    "check": ".shopfloor.check", "PartResult": ".shopfloor.check", "read_profile": ".shopfloor.profiles",
    "harmonic_amplitudes": ".shopfloor.profiles", "summarise": ".shopfloor.check",
    "Profile": ".shopfloor.profiles", "select_processes": ".shopfloor.processes",
    "harmonic_coefficients": ".shopfloor.profiles", "synthetic_parts": ".shopfloor.population",
    "SyntheticPart": ".shopfloor.population", "simulated_function": ".shopfloor.function",
    "FunctionModel": ".shopfloor.function",
    "plot_amplitudes": ".plots", "plot_campbell": ".plots", "plot_budget": ".plots",
}
__all__ = sorted(_WHERE) + ["__version__"]
__getattr__, __dir__ = lazy_names(__name__, globals(), _WHERE)
