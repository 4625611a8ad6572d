"""Every bad input a clear refusal: a seeded corpus of 446 bad inputs over the fourteen classes (configs, flags,
profiles, specs, surrogate files, campaign directories, outputs over inputs, number spellings, devices and FIFOs,
lists past their caps, a bad part over partial arcs, run through the command line in-process; jobs killed with
SIGKILL, two jobs into one output and a damaged cache, with real processes). Each must end with exit 2 and one line on stderr
(or exit 1 for a rejected part), never an internal error, a NaN in JSON, a hang, a replaced input or a PASS of a
part with an order above its limit. ``benchmarks/bench_fuzz.py`` runs more."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest


def _corpus_module():
    """tests/allocator/fuzz_corpus.py, loaded by path (the tests are not a package; the benchmark loads it too)."""
    spec = importlib.util.spec_from_file_location("fuzz_corpus", Path(__file__).with_name("fuzz_corpus.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules["fuzz_corpus"] = module  # (its dataclasses look their module up)
    spec.loader.exec_module(module)
    return module


fuzz = _corpus_module()
CLASSES, corpus, run_case, summary = fuzz.CLASSES, fuzz.corpus, fuzz.run_case, fuzz.summary

PER_CLASS = 14  # the default suite's share; the slow suite runs FULL_PER_CLASS
FULL_PER_CLASS = 40
FULL_PER_JOB_CLASS = 2
PER_JOB_CLASS = 1  # (the slow suite: FULL_PER_JOB_CLASS) kill -9, two jobs at once, a damaged cache (each variant once): real processes, seconds each
SEED = 20261215


def _outcomes(default_allocation, tmp_path_factory, per_class: int, per_job_class: int = PER_JOB_CLASS):
    spec, _ = default_allocation
    work = tmp_path_factory.mktemp("fuzz")
    spec_path = work / "spec.json"
    spec.save(spec_path)
    cases = corpus(np.random.default_rng(SEED), work, spec_path, per_class, per_job_class)
    return [run_case(c, timeout_s=15.0) for c in cases]


@pytest.fixture(scope="module")
def outcomes(default_allocation, tmp_path_factory):
    return _outcomes(default_allocation, tmp_path_factory, PER_CLASS)


def test_the_corpus_covers_every_class(outcomes):
    assert len(outcomes) >= 120
    assert {o.case.kind for o in outcomes} == set(CLASSES)
    assert len({(o.case.kind, o.case.note) for o in outcomes}) >= 90  # varied, not one input repeated


@pytest.mark.slow
def test_the_full_corpus_is_refused_clearly(default_allocation, tmp_path_factory):
    every = _outcomes(default_allocation, tmp_path_factory, FULL_PER_CLASS, FULL_PER_JOB_CLASS)
    assert len(every) >= 300 and len({(o.case.kind, o.case.note) for o in every}) >= 150
    bad = [f"{o.case.kind} {o.case.note!r}: {'; '.join(o.problems)}" for o in every if o.problems]
    assert not bad, "\n".join(bad[:15]) + "\n" + summary(every)


@pytest.mark.parametrize("kind", CLASSES)
def test_every_bad_input_is_a_clear_refusal(outcomes, kind):
    bad = [f"{o.case.note!r} ({' '.join(o.case.argv)[:120]}): {'; '.join(o.problems)}: {o.stderr.strip()[:200]}"
           for o in outcomes if o.case.kind == kind and o.problems]
    assert not bad, f"{len(bad)} of {len([o for o in outcomes if o.case.kind == kind])} {kind} inputs went wrong:\n" + "\n".join(bad[:15]) + "\n" + \
        summary(outcomes)
