"""One contract every surrogate class passes (surrogate/protocol.py), and breaches it names."""

from pathlib import Path

import numpy as np
import pytest

from surrogate.builtin import builtin_surrogate
from surrogate.protocol import ContractError, Surrogate, check_surrogate, is_surrogate

DATA = Path(__file__).resolve().parents[1] / "data"


def _load_zone(race):
    from allocator.config import load_case
    from surrogate.load_zone import build_inner_load_zone_surrogate, build_load_zone_surrogate

    system, settings = load_case(str(DATA / "kinds" / "deep_groove_load_zone.toml"))
    lo = settings.limits.speed_range_rpm[0]
    build = build_inner_load_zone_surrogate if race == "inner" else build_load_zone_surrogate
    return build(system, [5, 9, 10], (lo, lo + 100.0), 4)


def _tilting():
    from allocator.config import load_case
    from surrogate.tilt_surrogate import build_tilt_surrogate

    system, settings = load_case(str(DATA / "tilt" / "table1_tilt.toml"))
    return build_tilt_surrogate(system, settings.shaft, [7, 8, 9], (4000.0, 4400.0), 3)


SURROGATES = {
    "campaign outer race (built-in)": lambda: builtin_surrogate(),
    "campaign inner race (built-in)": lambda: builtin_surrogate("inner"),
    "campaign ball pattern (built-in)": lambda: builtin_surrogate("ball", "forward"),
    "load zone, outer race": lambda: _load_zone("outer"),
    "load zone, inner race": lambda: _load_zone("inner"),
    "tilting shaft": _tilting,
}


@pytest.mark.parametrize("name", list(SURROGATES))
def test_every_surrogate_class_passes_the_contract(name, tmp_path):
    model = SURROGATES[name]()
    assert is_surrogate(model) and isinstance(model, Surrogate)
    report = check_surrogate(model, tmp_path)
    assert report["cases"] > 0 and report["outputs"] >= 2


class _Wrapped:
    """A surrogate that forwards to the built-in one, with one member broken at a time."""

    def __init__(self, model, **broken):
        self._m, self._broken = model, broken

    def __getattr__(self, name):
        if name in self._broken:
            return self._broken[name]
        return getattr(self._m, name)

    @property
    def part(self):
        return self._m.part

    def max_amplitude_um(self, order, rpm):
        return self._broken.get("max_amplitude_um", self._m.max_amplitude_um)(order, rpm)

    def predict(self, order, amplitude_um, rpm, strict=True):
        return self._broken.get("predict", self._m.predict)(order, amplitude_um, rpm, strict)

    def sensitivity_table(self, orders, rpms):
        return self._m.sensitivity_table(orders, rpms)

    def casadi_rows(self, amplitudes_um, columns, rows):
        return self._broken.get("casadi_rows", self._m.casadi_rows)(amplitudes_um, columns, rows)

    def to_document(self):
        return self._m.to_document()

    def save(self, path):
        return self._m.save(path)


def test_the_contract_names_what_a_surrogate_breaks(builtin, tmp_path):
    check_surrogate(_Wrapped(builtin), tmp_path)  # forwarding alone keeps it

    def negative(order, amplitude_um, rpm, strict=True):
        p = builtin.predict(order, amplitude_um, rpm, strict)
        p.values["radial_rms"] = -p.values["radial_rms"]
        return p

    with pytest.raises(ContractError, match="output radial_rms is negative"):
        check_surrogate(_Wrapped(builtin, predict=negative), tmp_path)
    with pytest.raises(ContractError, match="system_hash_ is not its system's hash"):
        check_surrogate(_Wrapped(builtin, system_hash_="0" * 64), tmp_path)
    with pytest.raises(ContractError, match="max_amplitude_um"):
        check_surrogate(_Wrapped(builtin, max_amplitude_um=lambda k, r: np.zeros(np.size(r))), tmp_path)

    def doubled(amplitudes_um, columns, rows):
        return 2 * builtin.casadi_rows(amplitudes_um, columns, rows)

    with pytest.raises(ContractError, match="casadi_rows"):
        check_surrogate(_Wrapped(builtin, casadi_rows=doubled), tmp_path)

    class Half:  # members missing
        system_ = builtin.system_

    assert not is_surrogate(Half())
    with pytest.raises(ContractError, match="missing .*predict"):
        check_surrogate(Half(), tmp_path)
