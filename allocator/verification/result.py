"""What a verification reports, for any set of parts: one :class:`Verification`."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Verification:
    """The verdict on a spec checked by full simulation (``wavetol verify``; JSON: :meth:`to_document`).

    Attributes
    ----------
    passed : bool
        Every requirement met within the surrogate's stated error (a statistical spec: every exceedance consistent
        with its yield).
    parts : tuple of str
        The parts that were wavy (the spec's).
    samples, runs, seed, speeds_checked : int
        Random-phase profiles (per part), simulation runs, the seed, speeds of the dense grid.
    worst : dict
        Per requirement its worst value [um], limit [um], speed [rpm] and verdict.
    ratio_to_limit : dict
        Per requirement the distribution of value / limit over the samples (min, median, p95, max).
    adversarial : dict
        Per requirement the adversarial phases' ratio to the limit, speed and verdict (empty when not searched).
    coupling : tuple of dict
        Every coupled (band, line, direction) at its worst (the outer race alone; the whole bearing's are in
        ``worst`` and ``all_at_once``).
    predicted_peak_um : dict or None
        The spec's own prediction of the peak radial and axial RMS (the outer race alone).
    all_at_once : tuple of dict
        The whole bearing: the confirmation runs with every part wavy at once (the samples above are the parts'
        runs superposed); ``interaction`` how far the two differ.
    exceedance : dict or None
        A statistical spec: the share of samples exceeding each limit, with its 95 % interval.
    test_rig : dict or None
        A spec with the test rig's band limits: its verdict by full simulation on the rig
        (:func:`allocator.verification.rig.verify_rig`).
    contact_lost_runs, not_converged_runs : int
    min_ball_load_n : float
    load_zone : bool
        The bearing carries its load over a load zone: balls outside it carry nothing by design, so a run's
        smallest ball load is 0 and ``contact_lost_runs`` counts runs, not failures (the loaded balls' approach is
        the allocation's contact requirement).
    """

    passed: bool
    parts: tuple[str, ...]
    samples: int
    runs: int
    seed: int
    speeds_checked: int
    worst: dict
    ratio_to_limit: dict
    contact_lost_runs: int
    min_ball_load_n: float
    not_converged_runs: int
    adversarial: dict = field(default_factory=dict)
    coupling: tuple = ()
    predicted_peak_um: dict | None = None
    all_at_once: tuple = ()
    interaction: dict | None = None
    exceedance: dict | None = None
    test_rig: dict | None = None
    load_zone: bool = False

    def to_document(self) -> dict:
        """The JSON record of ``wavetol verify --json`` (keys without a value left out)."""
        doc = {"passed": self.passed, "parts": list(self.parts), "samples": self.samples, "runs": self.runs,
               "seed": self.seed, "speeds_checked": self.speeds_checked, "worst": self.worst,
               "ratio_to_limit": self.ratio_to_limit, "contact_lost_runs": self.contact_lost_runs,
               "min_ball_load_n": self.min_ball_load_n, "not_converged_runs": self.not_converged_runs,
               "load_zone": self.load_zone}
        optional = {"adversarial": self.adversarial, "coupling": list(self.coupling),
                    "predicted_peak_um": self.predicted_peak_um, "all_at_once": list(self.all_at_once),
                    "interaction": self.interaction, "exceedance": self.exceedance, "test_rig": self.test_rig}
        doc.update({k: v for k, v in optional.items() if v})
        return doc

    def __repr__(self) -> str:
        worst = ", ".join(f"{k} {w['value_um'] / w['limit_um']:.3f}" for k, w in self.worst.items())
        return (f"Verification({'PASSED' if self.passed else 'FAILED'}, parts={'+'.join(self.parts)}, "
                f"{self.runs} runs, worst / limit: {worst})")
