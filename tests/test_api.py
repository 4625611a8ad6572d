"""The public Python API: the front door a notebook or another program uses."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parents[1]
FLAG = re.compile(r"""['"]--[a-z{]""")


def test_the_readme_example_runs_as_a_user_would(tmp_path):
    code = ("import allocator; a = allocator.allocate(); print(a.spec.part('outer').forbidden_orders); "
            "a.spec.save('spec.json'); s = allocator.Spec.load('spec.json'); "
            "assert s == a.spec; print(s.part('outer').forbidden_order_numbers)")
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
    """Importing every module that draws neither imports pyplot (which resolves a backend) nor changes one the
    user chose; drawing a spec's figures (write_figures: plain Figures) keeps the user's backend too."""
    code = ("import sys, matplotlib; import allocator, surrogate; from allocator import job, sweeps; from allocator.reports import plots; "
            "from allocator.shopfloor import check; "
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'; "
            "matplotlib.use('svg'); "
            "import tempfile; a = allocator.allocate(cross_check=False); "
            "plots.write_figures(a.spec, tempfile.mkdtemp()); "
            "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env={"PATH": "/usr/bin:/bin", "HOME": str(ROOT)})
    assert p.returncode == 0, p.stderr


ERRORS = ("WavetolError", "InvalidInputError", "SolverError", "FileInputError", "OutOfDomainError",
          "InfeasibleError", "CrossCheckWarning", "CacheWarning")


def test_every_error_a_caller_may_catch_comes_from_the_front_door():
    import allocator
    import surrogate

    for name in ERRORS:
        error = getattr(allocator, name)
        assert issubclass(error, Exception), name
    assert issubclass(allocator.InvalidInputError, ValueError) and issubclass(allocator.SolverError, RuntimeError)
    assert issubclass(allocator.InfeasibleError, allocator.InvalidInputError)
    assert allocator.InvalidInputError is surrogate.InvalidInputError
    assert issubclass(allocator.FileInputError, allocator.InvalidInputError)


def test_a_path_is_taken_where_a_spec_or_profiles_are_expected(tmp_path, default_allocation):
    import numpy as np

    import allocator

    spec = default_allocation[0]
    path = tmp_path / "spec.json"
    spec.save(path)
    th = np.arange(3600) * 0.1
    part = tmp_path / "part.csv"
    part.write_text("angle_deg,deviation_um\n" + "\n".join(f"{a:.2f},{0.002 * np.sin(np.radians(9 * a)):.8f}"
                                                          for a in th) + "\n")
    one = allocator.check(str(part), str(path))  # one path, not its characters
    assert len(one) == 1 and one[0].accepted
    assert [r.accepted for r in allocator.check([part, part], path, predict=False)] == [True, True]
    routes = allocator.select_processes(str(path))
    assert routes == allocator.select_processes(spec)
    with pytest.raises(allocator.InvalidInputError, match="^spec = 'dict' is not allowed: must be an allocator.Spec or the path"):
        allocator.check(str(part), {"orders": []})
    with pytest.raises(allocator.InvalidInputError, match="^profiles = 'int' is not allowed: must be a Profile, a path"):
        allocator.check(3, spec)
    with pytest.raises(allocator.InvalidInputError, match="^settings = 'x.toml' is not allowed: .*allocator.load_settings"):
        allocator.allocate(settings="x.toml")
    with pytest.raises(allocator.InvalidInputError, match="^system = 'x.toml' is not allowed: .*surrogate.load_config"):
        allocator.allocate(system="x.toml")


def test_a_spec_never_states_a_tolerance_above_its_own_limit(default_allocation):
    """IPOPT meets each limit to its round-off (it relaxes bounds by 1e-8); the spec must meet it exactly."""
    import allocator
    from allocator.settings import Settings, with_overrides

    spec, problem = default_allocation
    assert spec.part("outer").roundness_tolerance_um <= spec.limits.roundness_limit_um
    g = problem.constraint_values()(spec.part("outer").amplitudes_um)
    assert np.all(g <= problem.upper_bounds()), "a requirement above its limit"
    for limit in (0.5, 0.8):
        s = allocator.allocate(settings=with_overrides(Settings(), roundness_limit_um=limit),
                               cross_check=False).spec
        roundness = s.part("outer").roundness_tolerance_um
        assert limit * (1 - 1e-6) < roundness <= limit


def test_a_cross_check_beyond_its_tolerance_warns_every_time(monkeypatch):
    """At a radial limit of 0.01 um orders 7 and 9 sit on their floors and intermodulation takes most of the
    radial budget. The convex variant linearises the products at its fixed point and agrees with IPOPT within its
    tolerance there (4.3 % on order 30, the costs 0.03 % apart: a flat direction; with the products as constants
    it was 49 % apart, which this test once asserted); the warning path is taken with a tolerance below that
    difference, on every allocation."""
    import allocator
    from allocator.allocation import solvers
    from allocator.settings import Settings, with_overrides

    settings = with_overrides(Settings(), radial_limit_um=0.01)
    cc = allocator.allocate(settings=settings).spec.solver.cross_check
    assert cc["within_tolerance"] and 1e-4 < cc["max_relative_difference"] < solvers.CROSS_CHECK_TOLERANCE
    monkeypatch.setattr(solvers, "CROSS_CHECK_TOLERANCE", 1e-4)
    for _ in range(2):
        with pytest.warns(allocator.CrossCheckWarning, match=r"differs from the IPOPT spec by \d+ % at order \d+, "
                          r"more than its tolerance 0 %"):
            a = allocator.allocate(settings=settings)
        cc = a.spec.solver.cross_check
        assert cc["max_relative_difference"] > 1e-4 and cc["within_tolerance"] is False
    monkeypatch.undo()
    # the built-in case agrees: no warning (filterwarnings = error would fail the test)
    cc = allocator.allocate().spec.solver.cross_check
    assert cc["within_tolerance"] and cc["max_relative_difference"] < solvers.CROSS_CHECK_TOLERANCE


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
    from allocator.allocation import solvers
    from surrogate.errors import SolverError

    def failing(*args, **kwargs):
        raise SolverError("Clarabel failed: status infeasible_inaccurate; no spec written")

    monkeypatch.setattr(solvers.ClarabelBackend, "solve", failing)
    with pytest.warns(allocator.CrossCheckWarning, match="cross-check failed"):
        a = allocator.allocate()
    assert a.spec.solver.cross_check["status"] == "failed"
    assert "infeasible_inaccurate" in a.spec.solver.cross_check["message"]
    assert a.spec.solver.status == "Solve_Succeeded" and a.spec.part("outer").forbidden_order_numbers == [7, 9]


def test_the_command_line_starts_without_the_numerical_stack():
    """`wavetol --help` builds every parser without importing numpy, scipy, casadi, cvxpy, matplotlib or dask:
    they load where a command uses them."""
    code = ("import sys; from allocator.cli import build_parser; build_parser(); "
            "heavy = [m for m in ('numpy', 'scipy', 'casadi', 'cvxpy', 'matplotlib', 'dask') if m in sys.modules]; "
            "print(heavy)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "[]", p.stdout + p.stderr
