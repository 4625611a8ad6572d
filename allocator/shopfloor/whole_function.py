"""Acceptance by function of one part of a whole-bearing spec (docs/model.md section 9.1).

A ring or a ball set of a whole bearing works when the bearing it goes into meets every requirement, whatever
its mates are, as long as they meet their own tables. So the part measured is judged in a bearing whose other
parts sit at their allowed amplitudes, every requirement of the allocation (RMS at every speed, every coupled
line, the races' intermodulation) evaluated by the allocation's own rule on a dense speed grid (the
verification's: the range at most 25 rpm apart, every crossing and band edge):

- **amplitudes, worst phases.** The rule is the exact worst case over the phases of every part, the measured
  one's too (its measured phases are not used: a phase-resolved prediction needs the inner race's and the balls'
  line phasors in their own frames, which are not built). Accepting on the worst case keeps the first maxim (an
  accepted part works with any conforming mates, mounted any way round); it accepts every part whose
  amplitudes work, whatever its per-order table says (the second maxim, up to the phases, which on an axially
  symmetric bearing only the intermodulation products and the weak off-group lines feel: at first order each
  line and whirl is one order's);
- **measurement uncertainty** U adds to every measured amplitude;
- **contact**: the part's own deepest loss of approach (a race: its deepest valley; a ball: the deepest valley of
  w(theta) + w(theta + pi), its diameter) plus U (2 U on a ball) plus the mates' worst sum;
- **what the model does not cover** is not accepted by function: an amplitude above the part's surrogate's
  trained range is rejected as beyond the model, and an order beyond the spec's orders is held to the part's
  largest-order limit, as in spec mode (its vibration was never budgeted);
- the part's own roundness against its table's (FGC1 stays a drawing requirement).

A statistical spec is judged by its own rule: every limit for the yield fraction of the phases, with the
quantile factors calibrated at the allowed spectrum (as the allocation's own fixed point; the factors move
little with the amplitudes), instead of the worst case.

A ball is judged as if every ball of its set had its spectrum. That is sound for a set of balls each accepted so:
the balls' lines are bounded through |S_n| <= sum_j C_j = Z mean_j C_j (docs/model.md section 4.5), so the set
acts at most like Z balls of the per-order mean spectrum, and the rule is convex in the amplitudes (norms of
responses that grow with them), so by Jensen the mean of accepted spectra is accepted; contact is decided at one
ball, the deepest.

A requirement is met when its value times (1 + guard) is within the limit. The guard is 0 by default: the
rule is the one the spec was allocated by, so a part within its table with mates within theirs is accepted (a
guard would reject parts the spec accepts); how far that rule is from the full model with every part wavy at
once is what ``wavetol verify`` measures on the spec (docs/model.md section 7.2).
"""

from __future__ import annotations

import numpy as np

from ..allocation.combination import Kind
from ..allocation.problem import contact_weight
from ..allocation.statistical import calibrate
from ..allocation.surrogates import problem_for_spec
from ..settings import PART_WORDS, part_possessive, with_overrides
from ..spec import Spec
from ..verification.grid import verification_speeds
from .function import profile_heights
from .profiles import Profile, harmonic_coefficients
from .results import PartResult
from .spec_mode import SpecChecker

LOWEST_UM = 1e-6
"""Amplitudes are evaluated at least at this [um] (the surrogates' splines are in log amplitude)."""
TOLERANCE = 1e-9
"""Relative round-off allowed on a requirement (the spec's own optimum sits on its active limits)."""
WORDS = {Kind.RADIAL: ("radial_rms", "radial vibration RMS [um]"),
         Kind.AXIAL: ("axial_rms", "axial vibration RMS [um]"),
         Kind.RADIAL_VELOCITY: ("radial_velocity_rms", "radial velocity RMS [mm/s]"),
         Kind.AXIAL_VELOCITY: ("axial_velocity_rms", "axial velocity RMS [mm/s]")}


def dense_problem(spec: Spec):
    """The spec's whole-bearing problem on the verification's dense speeds (built once per checker)."""
    speeds = tuple(float(s) for s in verification_speeds(spec))
    return problem_for_spec(spec, settings=with_overrides(spec.settings, speeds_rpm=speeds), build=False)


def loss_of_approach_um(coefficients_um: np.ndarray, part: str) -> float:
    """The deepest loss of approach [um] a part's harmonics c_k (index k - 1; order 1 left out) make at one
    ball: a race's deepest valley; a ball's deepest valley of its diameter w(theta) + w(theta + pi)."""
    c = np.asarray(coefficients_um, dtype=complex).copy()
    if part == "ball":
        k = np.arange(1, len(c) + 1)
        c = np.where(k % 2 == 0, 2.0 * c, 0.0)  # w(theta) + w(theta + pi): even orders twice, odd ones cancel
    return float(-np.min(profile_heights(c)))


class WholeBearingFunctionChecker:
    """Judges measured profiles of one part of a whole-bearing spec by the function of the bearing they make with
    conforming mates (see the module docstring)."""

    def __init__(self, spec: Spec, part: str, cutoff_upr: float | None = None, uncertainty_um: float = 0.0,
                 guard: float = 0.0):
        self._spec_mode = SpecChecker(spec, cutoff_upr, predict=False, uncertainty_um=uncertainty_um, part=part)
        self.spec, self.part = spec, part
        self.cutoff, self.uncertainty = cutoff_upr, self._spec_mode.uncertainty
        self.guard = float(guard)
        self.table = self._spec_mode.table
        self.orders = list(self._spec_mode.orders)
        self.problem = problem = dense_problem(spec)
        allowed = {(p, o.order): o.max_amplitude_um for p, t in spec.parts.items() for o in t.orders}
        self._base = np.array([allowed[c] for c in problem.columns])
        if problem.statistical:  # a statistical spec: its quantile factors, at the allowed spectrum
            self.kappa2 = calibrate(problem, self._base)
        else:
            self.kappa2 = None
        values = problem.constraint_values()
        self._values = lambda a: values(a, self.kappa2)
        self._ubg = problem.upper_bounds()
        self._limits = problem.physical_values(self._ubg)
        self._mine = np.array([i for i, (p, _) in enumerate(problem.columns) if p == part])
        self._upper = problem.upper[self._mine]
        weights = np.array([contact_weight(p, k) for p, k in problem.columns])
        others = np.ones(len(problem.columns), dtype=bool)
        others[self._mine] = False
        self.mates_contact_um = float(weights[others] @ self._base[others])
        self.contact_limit_um = problem.contact_limit_um(spec.limits)
        self._groups = self._requirement_groups()

    def _requirement_groups(self) -> list[tuple[str, str, np.ndarray]]:
        """(label, reason, constraint indices): the vibration requirements, one group per RMS kind and per
        coupled line (its worst speed reported); a coupled line the part measured does not drive is left out
        (its mates keep it within its limit)."""
        lo, hi = self._base.copy(), self._base.copy()
        lo[self._mine], hi[self._mine] = LOWEST_UM, self._upper
        driven = np.abs(self._values(hi) - self._values(np.maximum(lo, LOWEST_UM))) > 1e-12 * self._ubg
        groups: dict[str, list[int]] = {}
        reasons: dict[str, str] = {}
        for i, c in enumerate(self.problem.constraints):
            if c.kind in WORDS:
                label, what = WORDS[c.kind]
            elif c.kind == Kind.COUPLING and driven[i]:
                label = "coupling " + c.name.split("@")[0].removeprefix("coupling:")
                what = "the line inside a coupled band [um]"
            else:
                continue  # roundness and contact are judged from the profile itself
            groups.setdefault(label, []).append(i)
            reasons[label] = what
        return [(label, reasons[label], np.array(idx)) for label, idx in groups.items()]

    def check(self, profile: Profile):
        top, unchecked = self._spec_mode.screen(profile, mode="function")
        if unchecked is not None:  # a partial arc: not accepted on what it did not measure
            return unchecked
        coef = harmonic_coefficients(profile, top, self.cutoff)
        amps = np.abs(coef)
        u = self.uncertainty
        measured = amps[np.array(self.orders) - 1] + u
        rows = []
        name = profile.name

        def row(label, value, allowed, passed, reason, predicted=True):
            rows.append({"part": name, "order": label, "measured_um": None if predicted else float(value),
                         "predicted_um": float(value) if predicted else None, "allowed_um": float(allowed),
                         "margin_um": float(allowed - value), "status": "PASS" if passed else "FAIL",
                         "reason": reason})

        beyond = measured > self._upper * (1 + 1e-9)
        for k, m, hi in zip(np.array(self.orders)[beyond], measured[beyond], self._upper[beyond]):
            row(int(k), m - u, hi - u, False, f"beyond the model: the {part_possessive(self.part)} surrogate is "
                f"trained up to {hi:.4g} um on order {k}; a part this wavy cannot be judged by function",
                predicted=False)
        full = self._base.copy()
        full[self._mine] = np.minimum(measured, self._upper)
        g = self._values(np.maximum(full, LOWEST_UM))
        phys = self.problem.physical_values(g)
        doc = {}
        for label, what, idx in self._groups:
            ratio = g[idx] / self._ubg[idx]
            w = int(idx[int(np.argmax(ratio))])
            c = self.problem.constraints[w]
            passed = bool(ratio.max() * (1 + self.guard) <= 1.0 + TOLERANCE)
            row(label, phys[w], self._limits[w] / (1 + self.guard), passed,
                f"{what}, worst at {c.speed_rpm:.0f} rpm (the measured amplitudes + U, worst phases, with the "
                "other parts at their allowed amplitudes" + (f"; {100 * self.guard:g} % guard band)" if self.guard
                                                             else ")"))
            doc[label] = {"value": float(phys[w]), "limit": float(self._limits[w]), "speed_rpm": float(c.speed_rpm),
                          "constraint": c.name, "passed": passed}
        depth = loss_of_approach_um(coef, self.part) + (2.0 if self.part == "ball" else 1.0) * u
        row("contact", depth + self.mates_contact_um, self.contact_limit_um,
            depth + self.mates_contact_um <= self.contact_limit_um,
            f"deepest loss of approach of the measured {PART_WORDS[self.part]} ({depth:.4g} um) plus the other "
            f"parts' worst at their allowed amplitudes ({self.mates_contact_um:.4g} um), against the contact margin")
        rows += self._spec_mode._outside_rows(profile, amps)  # never budgeted: held as in spec mode
        rnd, rrow = self._spec_mode._roundness_row(profile)
        rows.append(rrow)
        return PartResult(name, rows, rnd, rrow["allowed_um"], {}, mode="function", uncertainty_um=u,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg,
                          function={"part": self.part, "requirements": doc, "phases": "worst case"})


__all__ = ["WholeBearingFunctionChecker", "dense_problem", "loss_of_approach_um"]
