"""The public Python API: the front door a notebook or another program uses."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
FLAG = re.compile(r"""['"]--[a-z{]""")


def test_the_readme_example_runs_as_a_user_would(tmp_path):
    code = ("import allocator; a = allocator.allocate(); print(a.spec.forbidden_orders); "
            "a.spec.save('spec.json'); s = allocator.Spec.load('spec.json'); "
            "assert s == a.spec; print(s.forbidden_order_numbers)")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "[7, 9]"
    assert (tmp_path / "spec.json").exists()


def test_versions_agree():
    import allocator
    import surrogate

    assert allocator.__version__ == surrogate.__version__
    p = subprocess.run(["wavetol", "--version"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == f"wavetol {allocator.__version__}"


@pytest.mark.parametrize("package", ["allocator", "surrogate"])
def test_every_public_name_resolves_and_is_documented(package):
    mod = __import__(package)
    for name in mod.__all__:
        obj = getattr(mod, name)
        if callable(obj) and name != "__version__":
            assert (obj.__doc__ or "").strip(), f"{package}.{name} has no docstring"


def test_importing_wavetol_leaves_the_matplotlib_backend_alone():
    code = ("import matplotlib; before = matplotlib.rcParams._get_backend_or_none(); "
            "import allocator, surrogate; from allocator import plots, pipeline, sweeps; "
            "from allocator.shopfloor import check; "
            "assert matplotlib.rcParams._get_backend_or_none() == before, matplotlib.get_backend()")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={"PATH": "/usr/bin:/bin", "HOME": str(ROOT)})
    assert p.returncode == 0, p.stderr


def test_no_flag_names_outside_the_command_line():
    """Library code names its own arguments; only allocator/cli knows flags."""
    offenders = []
    for package in ("surrogate", "allocator"):
        for path in (ROOT / package).rglob("*.py"):
            if "cli" in path.relative_to(ROOT / package).parts:
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if FLAG.search(line):
                    offenders.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_the_repository_cites_only_files_it_holds():
    cited = []
    for path in list(ROOT.rglob("*.py")) + list(ROOT.rglob("*.md")) + list(ROOT.rglob("*.ipynb")):
        if ".git" in path.parts or "build" in path.parts:
            continue
        if "physics.md" in path.read_text(errors="replace") and path.name != "test_api.py":
            cited.append(str(path.relative_to(ROOT)))
    assert not cited, cited
    assert (ROOT / "docs" / "model.md").exists()


def test_a_surrogate_is_never_used_for_another_system():
    import allocator
    import surrogate
    from surrogate.errors import InvalidInputError

    other = surrogate.System(operation=surrogate.Operation(preload_per_ball=20.0))
    with pytest.raises(InvalidInputError, match="^surrogate = .*trained for another bearing"):
        allocator.resolve_surrogate(other, allocator.Settings(), surrogate.builtin_surrogate())


def test_a_failed_cross_check_warns_and_is_recorded(monkeypatch):
    import allocator
    from allocator import solvers
    from surrogate.errors import SolverError

    def failing(*args, **kwargs):
        raise SolverError("Clarabel failed: status infeasible_inaccurate; no spec written")

    monkeypatch.setattr(solvers, "solve_clarabel", failing)
    with pytest.warns(allocator.CrossCheckWarning, match="cross-check failed"):
        a = allocator.allocate()
    assert a.spec.solver.cross_check["status"] == "failed"
    assert "infeasible_inaccurate" in a.spec.solver.cross_check["message"]
    assert a.spec.solver.status == "Solve_Succeeded" and a.spec.forbidden_order_numbers == [7, 9]


def test_the_command_line_starts_without_the_numerical_stack():
    """`wavetol --help` builds every parser without importing numpy, scipy, casadi, cvxpy, matplotlib or dask:
    they load where a command uses them."""
    code = ("import sys; from allocator.cli import build_parser; build_parser(); "
            "heavy = [m for m in ('numpy', 'scipy', 'casadi', 'cvxpy', 'matplotlib', 'dask') if m in sys.modules]; "
            "print(heavy)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "[]", p.stdout + p.stderr
