"""Specs are validated, not trusted: structure, types, consistency and a content hash (issue 11, item 1)."""

import copy
import json
import shutil
import subprocess

import numpy as np
import pytest

from allocator.spec import Spec
from surrogate.errors import InvalidInputError

WAVETOL = shutil.which("wavetol")


@pytest.fixture(scope="module")
def doc(default_allocation):
    return json.loads(default_allocation[0].to_json())


def edited(doc, change):
    d = copy.deepcopy(doc)
    change(d)
    return d


def _set(path, value):
    def change(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return change


CASES = [
    ("top level list", lambda d: None, [1, 2, 3], "must be a JSON object"),
    ("null", lambda d: None, None, "must be a JSON object"),
    ("missing key", lambda d: d["parts"]["outer"].pop("orders"), None, "orders"),
    ("parts missing", lambda d: d.pop("parts"), None, "parts"),
    ("outer race missing", lambda d: d["parts"].pop("outer"), None, "parts"),
    ("orders not a list", _set(["parts", "outer", "orders"], 5), None, "orders"),
    ("order null", _set(["parts", "outer", "orders", 0, "order"], None), None, "orders[0].order"),
    ("order zero", _set(["parts", "outer", "orders", 0, "order"], 0), None, "orders"),
    ("duplicate order", _set(["parts", "outer", "orders", 1, "order"], 2), None, "orders"),
    ("amplitude text", _set(["parts", "outer", "orders", 3, "max_amplitude_um"], "big"), None, "max_amplitude_um"),
    ("amplitude infinite", _set(["parts", "outer", "orders", 3, "max_amplitude_um"], float("inf")), None, "finite"),
    ("amplitude negative", _set(["parts", "outer", "orders", 3, "max_amplitude_um"], -0.01), None, "max_amplitude_um"),
    ("roundness loosened", _set(["parts", "outer", "roundness_tolerance_um"], 5.0), None, "roundness_tolerance_um"),
    ("hash of another system", _set(["system", "config_hash"], "0" * 16), None, "config_hash"),
    ("coupling lines deleted", _set(["coupling_lines"], []), None, "coupling_lines"),
]


@pytest.mark.parametrize("name, change, whole, needle", CASES, ids=[c[0] for c in CASES])
def test_bad_documents_are_refused_naming_the_key(doc, name, change, whole, needle):
    bad = whole if name in ("top level list", "null") else edited(doc, change)
    with pytest.raises(InvalidInputError) as err:
        Spec.from_document(bad)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_a_spec_edited_by_hand_is_detected(tmp_path, default_allocation):
    spec = default_allocation[0]
    path = spec.save(tmp_path / "spec.json")
    assert Spec.load(path) == spec
    d = json.loads(path.read_text())
    d["limits"]["limits"]["radial_limit_um"] = 0.05  # a loosened limit keeps the document consistent
    path.write_text(json.dumps(d))
    with pytest.raises(InvalidInputError, match="edited after it was written"):
        Spec.load(path)
    assert Spec.load(path, trust_edited=True).limits.radial_limit_um == 0.05
    d.pop("content_hash")
    path.write_text(json.dumps(d))
    with pytest.raises(InvalidInputError, match="no content hash"):
        Spec.load(path)


def test_latin1_bytes_are_one_line(tmp_path):
    p = tmp_path / "spec.json"
    p.write_bytes("{\"format\": \"wavetol-spec\", \"x\": \"caf\xe9\"}".encode("latin-1"))
    with pytest.raises(InvalidInputError, match="is not UTF-8 text"):
        Spec.load(p)


def test_cli_refuses_an_edited_spec_unless_trusted(tmp_path, default_allocation):
    spec = default_allocation[0]
    path = spec.save(tmp_path / "spec.json")
    d = json.loads(path.read_text())
    d["limits"]["limits"]["radial_limit_um"] = 0.05
    path.write_text(json.dumps(d))
    part = tmp_path / "a.csv"
    th = np.arange(720) * 0.5
    part.write_text("angle_deg,deviation_um\n" + "\n".join(f"{a},{0.001 * np.sin(np.radians(3 * a)):.9f}"
                                                            for a in th) + "\n")
    p = subprocess.run([WAVETOL, "check", str(part), "--spec", str(path), "--no-predict"], capture_output=True,
                       text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "--trust-edited" in p.stderr
    ok = subprocess.run([WAVETOL, "check", str(part), "--spec", str(path), "--no-predict", "--trust-edited"],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr


def test_what_is_not_a_small_regular_file_is_refused_before_it_is_read(tmp_path):
    """A FIFO blocked forever, /dev/zero was read without end (3.5 GB), a link loop read as 'file not found',
    a deeply nested document a RecursionError: each is one line naming the argument."""
    import os

    from allocator import Spec
    from allocator.allocation.catalog import load_catalog
    from allocator.config import load_case

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    deep_toml = tmp_path / "deep.toml"
    deep_toml.write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    cases = [(lambda p: Spec.load(p), "spec"), (load_case, "config"), (load_catalog, "catalog")]
    for read, field in cases:
        for path, needle in ((fifo, "is not a regular file"), ("/dev/zero", "is not a regular file"),
                             (tmp_path, "is not a regular file"), (tmp_path / "loop", "loop of symbolic links")):
            with pytest.raises(InvalidInputError, match=needle) as info:
                read(path)
            assert str(info.value).startswith(f"{field} = ") and "\n" not in str(info.value)
    with pytest.raises(InvalidInputError, match="nested too deeply"):
        Spec.load(deep)
    for read in (load_case, load_catalog):
        with pytest.raises(InvalidInputError, match="nested too deeply|not valid TOML"):
            read(deep_toml)


def test_a_version_of_true_and_an_amplitude_of_1e308_are_refused(default_allocation):
    """``"version": true`` passed (True == 1); an order at 1e308 um made the roundness Infinity, and with
    --trust-edited such a spec passed a part."""
    from allocator import Spec

    spec = default_allocation[0]
    doc = spec.to_document()
    doc["version"] = True
    with pytest.raises(InvalidInputError, match="version"):
        Spec.from_document(doc)
    doc = spec.to_document()
    doc["parts"]["outer"]["orders"][0]["max_amplitude_um"] = 1e308
    with pytest.raises(InvalidInputError, match=r"max_amplitude_um = 1e\+308 is not allowed: must be a finite "
                                                 r"amplitude in \(0, 100\]"):
        Spec.from_document(doc)
