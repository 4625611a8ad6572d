"""The spec for the drawing: UPR bands, limits rounded down to the instrument, checked again after rounding."""

import csv
import io
import json
import shutil
import subprocess

import pytest

from allocator.reports.drawing import DRAWING_COLUMNS, drawing
from surrogate.errors import InvalidInputError

WAVETOL = shutil.which("wavetol")


def test_bands_never_allow_more_than_the_spec_and_keep_forbidden_orders(default_allocation):
    spec, problem = default_allocation
    d = drawing(spec, 0.001, problem=problem)
    assert [b.first_order for b in d.parts["outer"][0] if b.forbidden] == spec.part("outer").forbidden_order_numbers == [7, 9]
    covered = [k for b in d.parts["outer"][0] for k in range(b.first_order, b.last_order + 1)]
    assert covered == spec.part("outer").order_numbers  # every order once, in order
    for o in spec.part("outer").orders:
        lim = d.amplitude(o.order)
        assert lim <= o.max_amplitude_um + 1e-12
        assert lim >= 0.75 * o.max_amplitude_um - 0.001  # banding takes at most 25 %, rounding one resolution
        assert abs(lim / 0.001 - round(lim / 0.001)) < 1e-9  # a multiple of the resolution
    assert len(d.parts["outer"][0]) < len(spec.part("outer").orders) / 2  # fewer rows than orders
    assert all(0 < v <= 1 + 1e-9 for v in d.used.values())  # every requirement still met after rounding
    rows = list(csv.reader(io.StringIO(d.csv())))
    assert rows[0] == ["part"] + DRAWING_COLUMNS and rows[-1][:2] == ["outer", "roundness"]


def test_rounding_that_would_break_the_spec_is_refused(default_allocation):
    spec, problem = default_allocation
    with pytest.raises(InvalidInputError, match="^resolution_um = 0.01 .*rounds the limit of outer race UPR 7 .* down to 0"):
        drawing(spec, 0.01, problem=problem)
    # a process floor of 0.004 um: 0.003 um steps would ask orders 7 and 9 for less than the process makes
    import allocator

    st = allocator.Settings(process=allocator.ProcessFloors(floor_um=0.004))
    a = allocator.allocate(settings=st)
    with pytest.raises(InvalidInputError, match="^resolution_um = 0.003 .*outer race order 7 to 0.003 um, below its process floor"):
        drawing(a.spec, 0.003, problem=a.problem)
    with pytest.raises(InvalidInputError, match="^resolution_um = -1"):
        drawing(spec, -1)


def test_cli_drawing(tmp_path):
    p = subprocess.run([WAVETOL, "allocate", "--drawing", "--no-plots", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "waviness per UPR band (limits rounded down to 0.001 um)" in p.stdout
    assert "FORBIDDEN" in p.stdout.split("waviness per UPR band")[1]
    assert (tmp_path / "drawing.csv").read_text().startswith(",".join(["part"] + DRAWING_COLUMNS))
    bad = subprocess.run([WAVETOL, "allocate", "--drawing", "--resolution-um", "0.01", "--no-plots", "--out",
                          str(tmp_path / "b")], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stderr.startswith("wavetol allocate: error: --resolution-um = 0.01")
    assert len(bad.stderr.strip().splitlines()) == 1
    assert json.loads((tmp_path / "spec.json").read_text())["format"] == "wavetol-spec"
