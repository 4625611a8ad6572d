"""Format version 2 keeps every part's table under ``parts``; version-1 files (written by wavetol before it) are
still read. The two files under data/ were written by the version-1 code: the default outer-race job and the
default three-part job (``wavetol allocate [--parts outer,inner,ball]``)."""

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from allocator.spec import VERSION, Spec
from surrogate.errors import InvalidInputError

DATA = Path(__file__).parent / "data"


def v1_file(name: str, tmp_path) -> Path:
    path = tmp_path / f"{name}.json"
    path.write_bytes(gzip.decompress((DATA / f"{name}.json.gz").read_bytes()))
    return path


def test_a_version_1_outer_race_spec_reads_as_a_bearing_of_one_part(tmp_path, default_allocation):
    path = v1_file("spec_v1_outer", tmp_path)
    doc = json.loads(path.read_text())
    assert doc["version"] == 1 and "parts" not in doc and "orders" in doc
    old = Spec.load(path)
    assert list(old.parts) == ["outer"] and old.part_surrogates == {}
    table = old.part("outer")
    assert table.order_numbers == [o["order"] for o in doc["orders"]]
    assert table.roundness_tolerance_um == doc["roundness_tolerance_um"]
    # today's allocation of the same case: every amplitude, line, binding kind and forbidden order unchanged
    new = default_allocation[0].part("outer")
    np.testing.assert_allclose(new.amplitudes_um, table.amplitudes_um, rtol=1e-9)
    assert [(o.line, o.binding, o.forbidden) for o in new.orders] == [(o.line, o.binding, o.forbidden)
                                                                     for o in table.orders]
    assert new.forbidden_order_numbers == table.forbidden_order_numbers == [7, 9]


def test_a_version_1_whole_bearing_spec_reads_every_part(tmp_path):
    path = v1_file("spec_v1_whole", tmp_path)
    doc = json.loads(path.read_text())
    spec = Spec.load(path)
    assert list(spec.parts) == ["outer", "inner", "ball"] == list(doc["parts"])
    for part, table in spec.parts.items():
        assert table.to_document() == doc["parts"][part]
    assert set(spec.part_surrogates) == {"inner", "ball:in_phase", "ball:forward", "ball:backward"}


def test_a_version_1_spec_is_written_again_as_version_2(tmp_path):
    old = Spec.load(v1_file("spec_v1_outer", tmp_path))
    written = old.save(tmp_path / "again.json")
    doc = json.loads(written.read_text())
    assert doc["version"] == VERSION == 2
    assert "orders" not in doc and list(doc["parts"]) == ["outer"]
    again = Spec.load(written)
    assert again.to_document() == old.to_document()


@pytest.mark.parametrize("version", [0, 3, True, "1"])
def test_other_versions_are_refused_by_name(tmp_path, version):
    doc = json.loads(v1_file("spec_v1_outer", tmp_path).read_text())
    doc["version"] = version
    with pytest.raises(InvalidInputError, match="version 1 or 2"):
        Spec.from_document(doc)


def test_a_version_2_spec_without_its_parts_is_refused(default_allocation):
    doc = default_allocation[0].to_document()
    del doc["parts"]
    with pytest.raises(InvalidInputError, match="parts"):
        Spec.from_document(doc)
