"""What every surrogate is to the rest of wavetol: the :class:`Surrogate` protocol, and the one contract test every
surrogate class passes (:func:`check_surrogate`, after scikit-learn's ``check_estimator``).

The allocation, the shop floor and the command line read a surrogate through these members only: a campaign's
:class:`~surrogate.model.WavinessSurrogate` and a load zone's or a tilting shaft's
:class:`~surrogate.linear_surrogate.LineResolvedSurrogate` alike (``line_resolved_`` says which rule reads its
lines). A new kind of surrogate is a class with these members that passes :func:`check_surrogate`.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from .errors import WavetolError
from .physics.config import system_hash
from .physics.waviness import RACES


@runtime_checkable
class Surrogate(Protocol):
    """A trained model of the waviness-induced vibration of one part of one system, order by order.

    Attributes: ``system_`` (the :class:`~surrogate.physics.system.System`) and its ``system_hash_``;
    ``orders_`` and ``speeds_rpm_`` (increasing) it covers; ``race_`` (outer, inner, ball) and ``ball_pattern_``
    (a ball surrogate's phase pattern, else None); ``frf_`` the shaft's frequency response; ``uncertainty_``
    (output -> {"relative", "absolute_um"}: the stated error); ``validation_`` (how that error was measured);
    ``line_resolved_`` (True: every line of every order resolved, read by line-resolved terms)."""

    system_: object
    system_hash_: str
    orders_: np.ndarray
    speeds_rpm_: np.ndarray
    race_: str
    ball_pattern_: str | None
    frf_: object
    uncertainty_: dict
    validation_: dict
    line_resolved_: bool

    @property
    def part(self) -> str:
        """What it models, as a person says it (``outer-race``)."""

    def max_amplitude_um(self, order: int, rpm) -> np.ndarray:
        """The largest amplitude of its domain [um] at speeds ``rpm``."""

    def predict(self, order: int, amplitude_um, rpm, strict: bool = True):
        """A :class:`~surrogate.prediction.Prediction` (outputs [um], their stated error, in-domain flags)."""

    def sensitivity_table(self, orders, rpms) -> dict:
        """{(order, rpm): {output: small-amplitude sensitivity [um/um]}}."""

    def casadi_rows(self, amplitudes_um, columns, rows):
        """The outputs ``rows`` = (order, rpm, output) of the CasADi vector's elements ``columns`` [um]."""

    def to_document(self) -> dict:
        """A JSON-ready document that :func:`surrogate.model.WavinessSurrogate.from_document` reads back."""

    def save(self, path):
        """Write :meth:`to_document` to ``path``, whole or not at all."""


def is_surrogate(model) -> bool:
    """True for a model the allocation reads: an instance with the members of :class:`Surrogate` (a campaign's
    :class:`~surrogate.model.WavinessSurrogate`, a load zone's or a tilting shaft's
    :class:`~surrogate.linear_surrogate.LineResolvedSurrogate`, or any class that passes :func:`check_surrogate`)."""
    return not isinstance(model, type) and isinstance(model, Surrogate)


class ContractError(WavetolError, AssertionError):
    """A surrogate that breaks the :class:`Surrogate` contract (the message names the member and the case)."""


VIBRATION_SKIP = ("min_ball_load_n",)
"""Predicted quantities that are not a waviness-induced vibration (not zero without waviness, not linear)."""


def check_surrogate(model, tmp_dir: str | Path | None = None, orders=None, rtol: float = 1e-9) -> dict:
    """Check ``model`` against the :class:`Surrogate` contract; raise :class:`ContractError` naming the first
    breach, else return what was checked. The checks, at its first, middle and last order (or ``orders``) and
    its lowest, middle and highest speed:

    1. the protocol's members are there; the hash is its system's; the race is known; orders and speeds increase;
    2. the domain is positive and finite; inside it every vibration output is finite and >= 0, and does not fall
       as the amplitude grows from half the domain to its top (beyond its stated absolute error); a query beyond
       the domain is refused (``strict``) or flagged out of the domain;
    3. the sensitivity table has every order and speed, finite and >= 0, and a line-resolved surrogate's outputs
       are its sensitivities times the amplitude;
    4. the CasADi rows are the predictions;
    5. its document read back (and its file saved and loaded) predicts the same to ``rtol``.
    """
    def fail(what: str):
        raise ContractError(f"{type(model).__name__} breaks the surrogate contract: {what}")

    picked, rpms = _members(model, orders, fail)
    cases = sum(_domain(model, k, rpms, fail) for k in picked)
    _sensitivities(model, picked, rpms, rtol, fail)
    amps = np.array([0.5 * float(model.max_amplitude_um(k, rpms).min()) for k in picked])
    names = _casadi_rows(model, picked, rpms, amps, fail)
    _round_trip(model, picked, rpms, amps, rtol, tmp_dir, fail)
    return {"class": type(model).__name__, "part": model.part, "orders": picked, "speeds_rpm": rpms.tolist(),
            "outputs": len(names), "cases": cases}


MEMBERS = ("system_", "system_hash_", "orders_", "speeds_rpm_", "race_", "ball_pattern_", "frf_", "uncertainty_",
           "validation_", "line_resolved_", "part", "max_amplitude_um", "predict", "sensitivity_table",
           "casadi_rows", "to_document", "save")


def _members(model, orders, fail) -> tuple[list[int], np.ndarray]:
    """Check 1; the orders and speeds checked."""
    if not isinstance(model, Surrogate):
        fail(f"missing {', '.join(m for m in MEMBERS if not hasattr(model, m))}")
    if model.system_hash_ != system_hash(model.system_):
        fail("system_hash_ is not its system's hash")
    if model.race_ not in RACES:
        fail(f"race_ {model.race_!r} is not one of {', '.join(RACES)}")
    every = np.asarray(model.orders_)
    speeds = np.asarray(model.speeds_rpm_, dtype=float)
    if every.size == 0 or np.any(np.diff(every) <= 0) or np.any(np.diff(speeds) <= 0) or \
            not np.all(np.isfinite(speeds)):
        fail("orders_ and speeds_rpm_ must be non-empty and increasing")
    picked = [int(k) for k in (orders if orders is not None else sorted({every[0], every[every.size // 2],
                                                                         every[-1]}))]
    return picked, np.array(sorted({speeds[0], speeds[speeds.size // 2], speeds[-1]}))


def _domain(model, k: int, rpms, fail) -> int:
    """Check 2 for order ``k``; the outputs checked."""
    top = np.asarray(model.max_amplitude_um(k, rpms), dtype=float)
    if top.shape != rpms.shape or not np.all(np.isfinite(top)) or np.any(top <= 0):
        fail(f"max_amplitude_um(order {k}) must be finite and > 0 at every speed, one per speed")
    lo, hi = model.predict(k, 0.5 * top, rpms), model.predict(k, 0.95 * top, rpms)
    if not (np.all(lo.in_domain) and np.all(hi.in_domain)):
        fail(f"order {k}: amplitudes inside max_amplitude_um are out of its domain")
    largest = max(float(np.max(v)) for n, v in hi.values.items() if n not in VIBRATION_SKIP)
    checked = 0
    for name, v in hi.values.items():
        if name in VIBRATION_SKIP:
            continue
        a, b = np.asarray(lo.values[name]), np.asarray(v)
        if not (np.all(np.isfinite(b)) and np.all(b >= 0)):
            fail(f"order {k}: output {name} is negative or not finite inside the domain")
        # (beyond its stated absolute error and round-off of the order's largest output: an output an order
        # barely drives is its fit's noise)
        slack = float(model.uncertainty_.get(name, {}).get("absolute_um", 0.0)) + 1e-6 * largest
        if np.any(b < a * (1 - 1e-6) - slack):
            fail(f"order {k}: output {name} falls as the amplitude grows")
        checked += 1
    try:
        out = model.predict(k, 2.0 * top, rpms, strict=False)
    except Exception as exc:  # noqa: BLE001 - any refusal is a refusal
        fail(f"order {k}: a non-strict query beyond the domain raised {type(exc).__name__}")
    if np.any(out.in_domain):
        fail(f"order {k}: twice max_amplitude_um is flagged inside the domain")
    try:
        model.predict(k, 2.0 * top, rpms)
    except (WavetolError, ValueError):
        return checked
    fail(f"order {k}: a strict query beyond the domain was answered")


def _sensitivities(model, picked, rpms, rtol: float, fail) -> None:
    """Check 3."""
    table = model.sensitivity_table(picked, rpms.tolist())
    for k in picked:
        for r in rpms:
            row = table.get((k, float(r)))
            if row is None:
                fail(f"sensitivity_table lacks (order {k}, {float(r):g} rpm)")
            if any(not (math.isfinite(v) and v >= 0) for n, v in row.items() if n not in VIBRATION_SKIP):
                fail(f"sensitivity_table(order {k}, {float(r):g} rpm) holds a negative or non-finite value")
            if not model.line_resolved_:
                continue
            a = 0.5 * float(model.max_amplitude_um(k, [r])[0])
            pred = model.predict(k, a, r)
            for n, v in row.items():
                if not math.isclose(float(np.ravel(pred.values[n])[0]), v * a, rel_tol=rtol, abs_tol=1e-15):
                    fail(f"order {k}: a line-resolved output {n} is not its sensitivity times the amplitude")


def _casadi_rows(model, picked, rpms, amps, fail) -> list[str]:
    """Check 4; the outputs compared."""
    import casadi as ca

    names = [n for n in model.predict(picked[0], amps[0], rpms[:1]).values if n not in VIBRATION_SKIP]
    rows = [(k, float(r), n) for k in picked for r in rpms for n in names]
    columns = [picked.index(k) for k, _, _ in rows]
    x = ca.MX.sym("a", len(picked))
    got = np.array(ca.Function("rows", [x], [model.casadi_rows(x, columns, rows)])(amps)).ravel()
    want = np.array([float(np.ravel(model.predict(k, amps[picked.index(k)], r).values[n])[0]) for k, r, n in rows])
    if not np.allclose(got, want, rtol=1e-6, atol=1e-9 * max(float(np.abs(want).max()), 1e-300)):
        worst = int(np.argmax(np.abs(got - want)))
        fail(f"casadi_rows {rows[worst]} gives {got[worst]:.6g} where predict gives {want[worst]:.6g}")
    return names


def _round_trip(model, picked, rpms, amps, rtol: float, tmp_dir, fail) -> None:
    """Check 5 (the one reader of surrogate documents and files: :class:`~surrogate.model.WavinessSurrogate`)."""
    from .model import WavinessSurrogate

    def same(other, how):
        for k, a in zip(picked, amps):
            p, q = model.predict(k, a, rpms), other.predict(k, a, rpms)
            for n in p.values:
                if not np.allclose(p.values[n], q.values[n], rtol=rtol, atol=0.0, equal_nan=True):
                    fail(f"{how}: output {n} of order {k} changes")

    same(WavinessSurrogate.from_document(model.to_document()), "read back from its document")
    with tempfile.TemporaryDirectory(dir=tmp_dir) as d:
        path = Path(d) / "surrogate.json.gz"
        model.save(path)
        same(WavinessSurrogate.load(path), "saved and loaded")


__all__ = ["ContractError", "Surrogate", "check_surrogate", "is_surrogate"]
