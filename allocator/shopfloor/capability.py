"""Process capability from measured parts: per order the amplitude a process leaves, as a catalog entry
(``wavetol capability``; docs/model.md section 8.2).

The model. A process leaves on order k the harmonic c_k = X + iY with X, Y independent normal deviations of one
sigma_k and zero mean (no systematic phase): its amplitude |c_k| is Rayleigh distributed, the catalog's own
model (:data:`allocator.allocation.catalog.DISTRIBUTIONS`). From n parts:

- **Estimate.** sigma_k^2 = sum |c_k|^2 / (2 n) (maximum likelihood); the quantile p of the amplitude is
  q_k = sigma_k sqrt(-2 ln(1 - p)).
- **Interval.** sum |c_k|^2 / sigma_k^2 is chi-square with 2n degrees of freedom, so the interval of sigma_k^2
  at confidence C is [S / chi2_{2n}(1 - a/2), S / chi2_{2n}(a/2)], a = 1 - C: exact for Rayleigh parts; the
  quantile's interval is its square root times sqrt(-2 ln(1 - p)). Its width depends on n only: the upper end
  is sqrt(2n / chi2_{2n}(a/2)) times the estimate (1.30 for 30 parts at the default 99 %, 1.22 at 95 %).
- **Fit test.** |c_k|^2 is exponential under the model: the Anderson-Darling test of exponentiality with
  estimated scale (scipy.stats.anderson) rejects the Rayleigh fit of an order at 5 %; the phases' uniformity is
  tested by the Rayleigh test of circular statistics (a phase the process repeats: a systematic harmonic, which a
  Rayleigh model understates at high quantiles).
- **Signatures.** Odd lobes (centreless grinding: odd orders 3-9 clearly above their even neighbours) and
  chatter (one to three adjacent orders clearly above their band), "clearly": the order's interval lies wholly
  above twice its neighbours' estimate.
- **The entry.** Bands of the catalog's form: form (2-4 UPR), waviness (5-15, 16-50) and higher orders up to the
  highest order measured, each at the quantile of its orders that are no signature: pooled when they share one
  scale (a likelihood-ratio test), else the largest of theirs; odd lobes as ``odd_lobes``; chatter orders as
  narrow bands of their own. Order 1 (centring) takes the form band's value.
- **A chain step** (parts measured before it, ``before``): the step keeps ``residual_fraction`` of the incoming
  waviness, estimated as the largest ratio of the quantiles after / before over the orders (at most 1); its own
  bands are the quantiles after it. For the incoming waviness of the study the chain model max(own, r x incoming)
  then gives at least what was measured after the step (conservative by construction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import tomli_w
from scipy import stats

from surrogate.errors import InvalidInputError

from .profiles import Profile, coverage_deg, harmonic_coefficients
from .results import unresolved_orders

MIN_PARTS = 8
"""Fewest parts a study takes: the fit test and the interval mean little below this."""
MAX_UPPER_RATIO = 1.5
"""A study is refused when its quantiles' upper confidence bound exceeds the estimate by more than this factor
(the count of parts sets it: 14 parts at 99 %, 9 at 95 %)."""
DEFAULT_CONFIDENCE = 0.99
"""Of each order's interval by default. A study states 15 to 50 order intervals at once and a catalog entry built
on them assures function: at 95 % one order in twenty misses its interval (a study of 49 orders about two), at
99 % one in a hundred. The intervals are exact for Rayleigh parts at any confidence (calibration measured in
``benchmarks/bench_capability.py`` at both)."""
BANDS_UPR = ((2, 4), (5, 15), (16, 50), (51, 150), (151, 500))
"""Form, two waviness bands and the higher orders, cut at the highest order measured."""
FIT_LEVEL = 0.05
"""Significance of the Anderson-Darling and phase-uniformity tests."""
SIGNATURE_FACTOR = 2.0
"""A signature order's lower bound lies above this many times its neighbours' estimate."""
ODD_LOBE_ORDERS = (3, 5, 7, 9)


@dataclass(frozen=True)
class OrderCapability:
    """One order of a study: the Rayleigh scale and quantile [um], the quantile's interval, the fit tests."""

    order: int
    sigma_um: float
    quantile_um: float
    interval_um: tuple[float, float]
    fit_pvalue: float
    """Anderson-Darling p-value of |c_k|^2 exponential (a bound below SciPy 1.17: its table's levels)."""
    phase_pvalue: float
    """Rayleigh test of the phases' uniformity."""
    signature: str | None = None

    @property
    def rayleigh_fits(self) -> bool:
        return self.fit_pvalue >= FIT_LEVEL and self.phase_pvalue >= FIT_LEVEL

    def to_document(self) -> dict:
        return {"order": self.order, "sigma_um": self.sigma_um, "quantile_um": self.quantile_um,
                "interval_um": list(self.interval_um), "fit_pvalue": self.fit_pvalue,
                "phase_pvalue": self.phase_pvalue, "rayleigh_fits": self.rayleigh_fits, "signature": self.signature}


@dataclass(frozen=True)
class CapabilityStudy:
    """A process's capability from measured parts (:func:`capability_study`); :meth:`catalog_entry` is the
    ``[[process]]`` table ``allocate --process --catalog`` reads."""

    name: str
    relative_cost: float
    parts: int
    quantile: float
    confidence: float
    orders: tuple[OrderCapability, ...]
    bands: tuple[tuple[int, int, float], ...]
    odd_lobes: tuple[tuple[int, ...], float] | None
    residual_fraction: float
    before_parts: int = 0

    @property
    def chatter_orders(self) -> list[int]:
        return [o.order for o in self.orders if o.signature == "chatter"]

    @property
    def misfit_orders(self) -> list[int]:
        return [o.order for o in self.orders if not o.rayleigh_fits]

    def __repr__(self) -> str:
        return (f"CapabilityStudy({self.name!r}, {self.parts} parts, orders {self.orders[0].order}-"
                f"{self.orders[-1].order}, {len(self.bands)} bands)")

    def to_document(self) -> dict:
        return {"name": self.name, "relative_cost": self.relative_cost, "parts": self.parts,
                "quantile": self.quantile, "confidence": self.confidence, "residual_fraction": self.residual_fraction,
                "before_parts": self.before_parts,
                "bands": [{"upr": [lo, hi], "amplitude_um": a} for lo, hi, a in self.bands],
                "odd_lobes": ({"orders": list(self.odd_lobes[0]), "amplitude_um": self.odd_lobes[1]}
                              if self.odd_lobes else None),
                "chatter_orders": self.chatter_orders, "misfit_orders": self.misfit_orders,
                "orders": [o.to_document() for o in self.orders]}

    def catalog_entry(self) -> str:
        """The ``[[process]]`` TOML table of this process (with the study's provenance as comments)."""
        misfit = self.misfit_orders
        lines = [f"# learned by `wavetol capability` from {self.parts} parts"
                 + (f" (and {self.before_parts} measured before the step)" if self.before_parts else "")
                 + f": Rayleigh quantile {self.quantile:g} per order, {100 * self.confidence:g} % intervals from "
                 f"x{self._ratio(0):.2f} to x{self._ratio(1):.2f} of each amplitude",
                 ]
        if misfit:
            lines.append(f"# the Rayleigh model is rejected at {100 * FIT_LEVEL:g} % on orders "
                         f"{', '.join(map(str, misfit))} (see the study's report)")
        if self.chatter_orders:
            lines.append(f"# chatter: orders {', '.join(map(str, self.chatter_orders))} (narrow bands below)")
        bands = ", ".join(f"{{upr = [{lo}, {hi}], amplitude_um = {a:.6g}}}" for lo, hi, a in self.bands)
        lines += ["[[process]]", tomli_w.dumps({"name": self.name}).strip(),  # (TOML's escaping of the name)
                  f"relative_cost = {self.relative_cost:.6g}",
                  f"residual_fraction = {self.residual_fraction:.6g}", f"quantile = {self.quantile:.6g}",
                  f"bands = [{bands}]"]
        if self.odd_lobes:
            lines.append(f"odd_lobes = {{orders = [{', '.join(map(str, self.odd_lobes[0]))}], "
                         f"amplitude_um = {self.odd_lobes[1]:.6g}}}")
        return "\n".join(lines) + "\n"

    def _ratio(self, end: int) -> float:
        o = self.orders[0]
        return o.interval_um[end] / o.quantile_um if o.quantile_um > 0 else float("nan")


def interval_factors(n: int, confidence: float) -> tuple[float, float]:
    """(low, high): the quantile's confidence interval as factors of its estimate, for ``n`` Rayleigh parts."""
    a = 1.0 - confidence
    dof = 2 * n
    return (math.sqrt(dof / stats.chi2.ppf(1.0 - a / 2.0, dof)), math.sqrt(dof / stats.chi2.ppf(a / 2.0, dof)))


def parts_needed(confidence: float, ratio: float = MAX_UPPER_RATIO) -> int:
    """The fewest parts whose quantile's upper bound at ``confidence`` is within ``ratio`` of the estimate."""
    n = MIN_PARTS
    while interval_factors(n, confidence)[1] > ratio:
        n += 1
    return n


def _fit_pvalue(x: np.ndarray) -> float:
    """Anderson-Darling p-value of ``x`` exponential with estimated scale."""
    try:
        return float(stats.anderson(x, dist="expon", method="interpolate").pvalue)
    except TypeError:  # SciPy < 1.17: critical values at 15, 10, 5, 2.5, 1 % only; the largest level exceeded
        r = stats.anderson(x, dist="expon")
        exceeded = [lvl for cv, lvl in zip(r.critical_values, r.significance_level) if r.statistic > cv]
        return float(min(exceeded)) / 100.0 if exceeded else 0.15


def _phase_pvalue(phases: np.ndarray) -> float:
    """The Rayleigh test of circular uniformity (Zar's approximation of its p-value)."""
    n = len(phases)
    r = abs(np.mean(np.exp(1j * phases)))
    z = n * r * r
    p = math.exp(-z) * (1.0 + (2.0 * z - z * z) / (4.0 * n)
                        - (24.0 * z - 132.0 * z ** 2 + 76.0 * z ** 3 - 9.0 * z ** 4) / (288.0 * n * n))
    return float(min(max(p, 0.0), 1.0))


def harmonics_of(profiles, max_order: int) -> np.ndarray:
    """The complex harmonics (parts, orders 1..max_order) [um] of measured profiles."""
    return np.array([harmonic_coefficients(p, max_order) for p in profiles])


def capability_study(profiles, name: str, relative_cost: float, quantile: float = 0.9973,
                     confidence: float = DEFAULT_CONFIDENCE, max_order: int = 50, before=None) -> CapabilityStudy:
    """A process's capability from measured parts (see the module docstring).

    Parameters
    ----------
    profiles : list of Profile
        Parts the process made (whole-circle profiles: every order 2..max_order resolved).
    name, relative_cost : str, float
        The catalog entry's name and cost per part (the catalog's units).
    quantile : float in [0.5, 1)
        The share of parts within the amplitude written (0.9973: a 3-sigma process).
    confidence : float in (0.5, 1)
        Of each order's interval (:data:`DEFAULT_CONFIDENCE`, 0.99).
    max_order : int
        The highest order studied (the last band ends there; a spec with higher orders is refused by the
        catalog).
    before : list of Profile, optional
        Parts measured before this step (a chain step): its residual fraction from both batches.
    """
    if not isinstance(name, str) or not name.strip():
        raise InvalidInputError("name", name, "must be a non-empty process name")
    for field, value, lo, hi in (("relative_cost", relative_cost, 0.0, math.inf), ("quantile", quantile, 0.5, 1.0),
                                 ("confidence", confidence, 0.5, 1.0)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or not lo <= value < hi or (field == "confidence" and value <= 0.5):
            raise InvalidInputError(field, value, f"must be a number in [{lo:g}, {hi:g})" if field != "confidence"
                                    else "must be a number in (0.5, 1)")
    if isinstance(max_order, bool) or not isinstance(max_order, int) or not 4 <= max_order <= 500:
        raise InvalidInputError("max_order", max_order, "must be an integer in [4, 500]")
    profiles = _checked(profiles, max_order, "profiles")
    n = len(profiles)
    need = parts_needed(confidence)
    if n < need:
        upper = interval_factors(n, confidence)[1]
        raise InvalidInputError("profiles", f"{n} parts", f"are too few for a capability at {100 * confidence:g} % "
                                f"confidence: the quantile's upper bound would lie x{upper:.2f} above its estimate "
                                f"(at most x{MAX_UPPER_RATIO:g}); measure at least {need} parts")
    orders = np.arange(2, max_order + 1)
    c = harmonics_of(profiles, max_order)[:, orders - 1]
    amps2 = np.abs(c) ** 2
    z_p = math.sqrt(-2.0 * math.log(1.0 - quantile))
    lo_f, hi_f = interval_factors(n, confidence)
    studied = []
    for j, k in enumerate(orders):
        sigma = math.sqrt(float(amps2[:, j].sum()) / (2.0 * n))
        q = sigma * z_p
        fit = _fit_pvalue(amps2[:, j]) if sigma > 0 else 1.0
        studied.append(OrderCapability(int(k), sigma, q, (q * lo_f, q * hi_f), fit,
                                       _phase_pvalue(np.angle(c[:, j]))))
    studied = _signatures(studied)
    residual, n_before = 0.0, 0
    if before is not None:
        before = _checked(before, max_order, "before")
        n_before = len(before)
        cb = harmonics_of(before, max_order)[:, orders - 1]
        q_before = np.sqrt((np.abs(cb) ** 2).sum(axis=0) / (2.0 * n_before)) * z_p
        q_after = np.array([o.quantile_um for o in studied])
        ratios = q_after / np.maximum(q_before, 1e-300)
        residual = float(min(1.0, ratios.max()))
    bands, odd = _bands(studied, max_order, n)
    flat = [f"{lo}-{hi}" for lo, hi, a in bands if not a > 0.0]
    if flat:
        raise InvalidInputError("profiles", f"{n} parts", f"show no waviness at orders {', '.join(flat)} (every "
                                "amplitude zero): measured parts always do; check the profiles' units and source")
    return CapabilityStudy(name.strip(), float(relative_cost), n, float(quantile), float(confidence),
                           tuple(studied), bands, odd, residual, n_before)


def _checked(profiles, max_order: int, field: str) -> list[Profile]:
    profiles = list(profiles)
    if not profiles or not all(isinstance(p, Profile) for p in profiles):
        raise InvalidInputError(field, type(profiles).__name__, "must be a list of measured profiles")
    for p in profiles:
        lost = unresolved_orders(p, max_order) if len(p.angle_deg) > 2 * max_order else [max_order]
        if lost or coverage_deg(p.angle_deg) < 359.0:
            raise InvalidInputError(field, p.name, f"covers part of the circle only or too few points (orders "
                                    f"{lost[0]}-{lost[-1]} not resolved): a capability study needs whole profiles "
                                    f"resolving every order to {max_order}" if lost else
                                    "covers part of the circle only: a capability study needs whole profiles")
    return profiles


def _signatures(orders: list[OrderCapability]) -> list[OrderCapability]:
    """Mark odd lobes and chatter (see the module docstring)."""
    by_k = {o.order: o for o in orders}
    marked = dict.fromkeys(by_k)

    def neighbours_level(ks, width=3):
        near = [by_k[j].quantile_um for k in ks for j in range(k - width, k + width + 1)
                if j in by_k and j not in ks and not (j in ODD_LOBE_ORDERS and j % 2)]
        return float(np.median(near)) if near else math.inf

    odd = [k for k in ODD_LOBE_ORDERS if k in by_k]
    evens = [k + 1 for k in odd if k + 1 in by_k] + [k - 1 for k in odd if k - 1 in by_k and k - 1 >= 2]
    if odd and evens:
        level = float(np.median([by_k[k].quantile_um for k in evens]))
        lobes = [k for k in odd if by_k[k].interval_um[0] > SIGNATURE_FACTOR * level]
        if len(lobes) >= 2:
            for k in lobes:
                marked[k] = "odd lobes"
    for k in sorted(by_k):
        if marked[k] or k < 5:  # (form orders are one band: no chatter there)
            continue
        for width in (1, 2, 3):
            group = list(range(k, k + width))
            if not all(j in by_k and not marked[j] for j in group):
                break
            level = neighbours_level(group)
            if all(by_k[j].interval_um[0] > SIGNATURE_FACTOR * level for j in group):
                after = k + width
                if after not in by_k or by_k[after].interval_um[0] <= SIGNATURE_FACTOR * level:
                    for j in group:
                        marked[j] = "chatter"
                    break
    return [OrderCapability(o.order, o.sigma_um, o.quantile_um, o.interval_um, o.fit_pvalue, o.phase_pvalue,
                            marked[o.order]) for o in orders]


def _band_level(inside: list[OrderCapability], n: int) -> float:
    """One band's amplitude: the pooled estimate of its orders' common Rayleigh scale when the orders share one
    (the likelihood-ratio test of equal scales, sum_k n ln(pooled / own) x 2 ~ chi2 with m - 1 degrees of
    freedom, passes at :data:`FIT_LEVEL`): the band's m orders then estimate it together, m times more precisely;
    else the largest of the orders' own estimates (the band holds each of them). The largest of m noisy
    estimates alone would overstate a flat band by its noise (a fifth, for 11 orders of 30 parts)."""
    q = np.array([o.quantile_um for o in inside])
    if len(q) < 2 or np.any(q <= 0):
        return float(q.max())
    pooled2 = float(np.mean(q ** 2))  # (the quantile is sigma times one factor: its square pools like sigma^2)
    lr = 2.0 * n * float(np.sum(np.log(np.sqrt(pooled2) / q) * 2.0))
    if stats.chi2.sf(lr, len(q) - 1) >= FIT_LEVEL:
        return math.sqrt(pooled2)
    return float(q.max())


def _bands(orders: list[OrderCapability], max_order: int, n: int):
    """The catalog's bands and odd lobes from a study's orders (see the module docstring)."""
    level = {}
    for lo, hi in BANDS_UPR:
        if lo > max_order:
            break
        inside = [o for o in orders if lo <= o.order <= min(hi, max_order)]
        plain = [o for o in inside if o.signature is None] or inside
        for o in inside:
            level[o.order] = _band_level(plain, n)
    for o in orders:
        if o.signature == "chatter":
            level[o.order] = o.quantile_um
    lobes = [o for o in orders if o.signature == "odd lobes"]
    odd = (tuple(o.order for o in lobes), max(o.quantile_um for o in lobes)) if lobes else None
    ks = sorted(level)
    level[1] = level[ks[0]]  # order 1 (centring) with the form band
    bands, start = [], 1
    for k in range(2, max_order + 2):
        if k > max_order or level[k] != level[start]:
            bands.append((start, k - 1, float(level[start])))
            start = k
    return tuple(bands), odd


__all__ = ["CapabilityStudy", "OrderCapability", "capability_study", "interval_factors", "parts_needed",
           "MIN_PARTS", "MAX_UPPER_RATIO", "BANDS_UPR"]
