"""The rotor's modes (issue 32): ``wavetol rotor`` on the flexible rotor, warm, against a target of 10 s; ROSS's
import time reported separately; and the two figures (the own shaft's first radial mode against the 3-DOF
shaft's; the flexible rotor's first bending mode in the first ball-pass band).

"Warm": a second run of the command (the first of a machine writes caches). The baseline measured side by side is
the import of ROSS alone in a fresh process (what any user of it pays), so the ratio says what wavetol adds.

Run: ``python benchmarks/bench_rotor.py`` (needs ``pip install ".[rotor]"``).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FLEXIBLE = Path(__file__).resolve().parents[1] / "tests" / "data" / "rotor" / "flexible_rotor.toml"


def timed(cmd) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {done.stderr.strip()[-400:]}")
    return time.perf_counter() - t0


def main() -> None:
    t_import = min(timed([sys.executable, "-c", "import warnings; warnings.simplefilter('ignore'); import ross"])
                   for _ in range(2))
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "allocator", "rotor", "--config", str(FLEXIBLE), "--out", tmp]
        timed(cmd)
        t_warm = min(timed(cmd) for _ in range(2))
    print(f"bench_rotor: import ross in a fresh process {t_import:.2f} s (the baseline); wavetol rotor on the "
          f"flexible rotor (21 speeds, Campbell diagram) warm {t_warm:.2f} s (target <= 10 s) = "
          f"{t_warm / t_import:.2f} x the import alone")

    import surrogate
    from allocator.config import load_case
    from allocator.rotor import crossings, rotor_modes
    from surrogate.physics.assembly import Assembly, static_equilibrium

    system = surrogate.default_system()
    eq = static_equilibrium(Assembly.build(system))
    own = rotor_modes(system, speeds_rpm=[5000.0])
    cyl = [m.frequency_hz[0] for m in own.modes if m.kind == "cylindrical"]
    f3 = eq.natural_frequency("radial")
    print(f"  Table 1 shaft as a short stiff ROSS rotor: first radial mode {cyl[0]:.2f} Hz against the 3-DOF "
          f"shaft's {f3:.2f} Hz ({100 * (cyl[0] / f3 - 1):+.2f} %; target within 0.5 %)")
    system, settings = load_case(FLEXIBLE)
    modes = rotor_modes(system, settings.rotor, np.linspace(4000, 6000, 21))
    bending = next(m for m in modes.modes if m.kind == "bending")
    met = [c for c in crossings(modes, 285.6333 / 5000, 3) if c["kind"] == "bending" and c["line"] == 1]
    print(f"  flexible rotor: first bending mode {bending.frequency_hz[0]:.1f} Hz ({bending.whirl}); l = 1 meets the "
          f"bending pair at " + ", ".join(f"{c['speed_rpm']:.0f} rpm ({c['whirl']})" for c in met))


if __name__ == "__main__":
    main()
