"""cvxpy imported without scipy.stats (allocator.cvxpy_loader): nothing of either is lost."""

import subprocess
import sys

PROBE = """
import sys
from allocator.cvxpy_loader import load_cvxpy
cp = load_cvxpy()
print("stats imported by cvxpy:", "scipy.stats" in sys.modules)
q = sys.modules["cvxpy.atoms.quantum_rel_entr"]
print("forwarded:", q.entropy([0.25, 0.75]))
import scipy.stats
print("real:", type(scipy.stats).__name__, scipy.stats.entropy([0.25, 0.75]), hasattr(scipy.stats, "norm"))
x = cp.Variable(2)
prob = cp.Problem(cp.Minimize(cp.sum_squares(x - 1)), [x >= 0])
prob.solve(solver=cp.CLARABEL)
print("solved:", round(float(prob.value), 9), cp.installed_solvers().count("CLARABEL"))
"""


def test_cvxpy_loads_without_scipy_stats_and_both_still_work():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True).stdout
    lines = dict(line.split(": ", 1) for line in out.strip().splitlines())
    assert lines["stats imported by cvxpy"] == "False"
    real = lines["real"].split()
    assert real[0] == "module" and real[2] == "True"
    assert float(lines["forwarded"]) == float(real[1]) > 0.56  # the stand-in's entropy is scipy's
    assert lines["solved"] == "0.0 1"


def test_a_process_that_has_scipy_stats_imports_cvxpy_plainly():
    probe = ("import scipy.stats, sys\nfrom allocator.cvxpy_loader import load_cvxpy\nload_cvxpy()\n"
             "print(sys.modules['cvxpy.atoms.quantum_rel_entr'].entropy is scipy.stats.entropy)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "True"
