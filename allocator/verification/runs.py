"""Full simulation of a spec's runs: the 3-DOF shaft's, or the 5-DOF shaft's when the spec's shaft tilts
(``[shaft]``, docs/model.md section 3.3), each run as a :class:`surrogate.physics.simulate.RunResult`; several
wavy rings each alone, added over their orientations (:mod:`surrogate.physics.rings`)."""

from __future__ import annotations

from surrogate.physics.rings import ring_systems, worst_orientation
from surrogate.physics.simulate import simulate


def simulate_runs(system, runs, options=None, progress=None, shaft=None) -> list:
    """The results of ``runs`` on ``system``: the 3-DOF simulator's, or with a ``shaft`` the 5-DOF shaft's at the
    bearing whose radial RMS is the larger (:func:`surrogate.physics.tilt_dynamics.run_results`); with several
    wavy rings, the sum of each ring's alone (:func:`surrogate.physics.rings.worst_orientation`)."""
    runs = list(runs)
    each = [_one_ring(s, runs, options, progress, shaft) for s in ring_systems(system)]
    return [worst_orientation(rs) for rs in zip(*each)]


def _one_ring(system, runs, options, progress, shaft) -> list:
    if shaft is None:
        return list(simulate(system, runs, options, progress=progress).results)
    from surrogate.physics.tilt_dynamics import run_results

    return run_results(system, shaft, runs, options, progress)
