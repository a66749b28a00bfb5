"""The result cache never serves a stale result (issue 9, "The cache serves stale results").

One test per way a cached PASS went stale: an edited case file, a replaced mesh file, an
edited user adapter, an edited project module the child imports, a framework upgrade, a
tampered derived-value or solution file, and concurrent writers of one key. Plus: an
unwritable cache is a warning with every result kept, and plots follow ``cache_dir``.
Each uses small meshes and the fast adapters (reference, skfem).
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import meshio
import numpy as np
import pytest

from femcheck.result_rows import ResultRow
from tests.test_cases import write_gmsh_rectangle
from tests.test_cli import _run

# A linear problem solved twice by the same code agrees to round-off of the direct solve;
# 1e-12 relative is far below any change the tests make (factors 2, 1.01, moved nodes).
ROUNDOFF = 1e-12

CASE_FILE = """\
mesh = "membrane.msh"
E = {E}
nu = 0.25
plane = "stress"
thickness = 0.5

[[dirichlet]]
boundary = "left"
components = [0, 1]

[[tractions]]
boundary = "right"
value = [1.0, -0.2]

[probes.corner_uy]
point = [3.0, 1.0]
component = 1
"""


def _by_adapter(result) -> dict[str, ResultRow]:
    return {row.adapter: row for row in result.rows}


def _write_case(folder: Path, E: float = 200.0, n: int = 8) -> Path:
    """A case file and its mesh (an n × n rectangle, (n+1)² nodes) in ``folder``."""
    write_gmsh_rectangle(folder / "membrane.msh", nx=n, ny=n)
    path = folder / "membrane.toml"
    path.write_text(CASE_FILE.format(E=E))
    return path


def _run_case_file(tmp_path: Path, case_file: Path, adapters=("reference", "skfem"), **kwargs):
    result, _ = _run(tmp_path, cases=[], case_files=[case_file], adapters=list(adapters), **kwargs)
    return result


def test_an_unchanged_rerun_is_served_from_the_cache_bit_for_bit(tmp_path):
    # the control for every test below: without a change the cache is used
    case_file = _write_case(tmp_path)
    first = _by_adapter(_run_case_file(tmp_path, case_file))
    second = _by_adapter(_run_case_file(tmp_path, case_file))
    assert [row.cached for row in first.values()] == [False, False]
    assert [row.cached for row in second.values()] == [True, True]
    for name in first:
        assert second[name].probes["corner_uy"] == first[name].probes["corner_uy"]


def test_an_edited_youngs_modulus_is_solved_again(tmp_path):
    case_file = _write_case(tmp_path, E=200.0)
    before = _by_adapter(_run_case_file(tmp_path, case_file))
    case_file.write_text(CASE_FILE.format(E=400.0))
    after = _by_adapter(_run_case_file(tmp_path, case_file))
    for name in ("reference", "skfem"):
        assert not after[name].cached
        # linear elasticity with zero Dirichlet data: u ∝ 1/E exactly
        halved = before[name].probes["corner_uy"].value / 2
        assert after[name].probes["corner_uy"].value == pytest.approx(halved, rel=ROUNDOFF)


def test_a_replaced_mesh_file_with_another_node_count_is_solved_again(tmp_path):
    case_file = _write_case(tmp_path, n=16)
    assert _by_adapter(_run_case_file(tmp_path, case_file))["reference"].n_nodes == 289
    write_gmsh_rectangle(tmp_path / "membrane.msh", nx=8, ny=8)  # same case file, coarser mesh
    after = _by_adapter(_run_case_file(tmp_path, case_file))
    assert {row.n_nodes for row in after.values()} == {81}
    assert not any(row.cached for row in after.values())
    assert (tmp_path / "report" / "index.md").is_file()  # the report no longer dies on 289 ≠ 81


def test_a_mesh_file_with_moved_nodes_is_solved_again(tmp_path):
    from femcheck import cases, reference

    case_file = _write_case(tmp_path)
    _run_case_file(tmp_path, case_file)
    mesh = meshio.read(tmp_path / "membrane.msh")
    x, y = mesh.points[:, 0], mesh.points[:, 1]
    interior = (x > 0) & (x < 3) & (y > 0) & (y < 1)
    mesh.points[interior, :2] += 0.02 * np.sin(7 * mesh.points[interior, :2])  # same nodes, moved
    meshio.write(tmp_path / "membrane.msh", mesh, file_format="gmsh22", binary=False)
    after = _by_adapter(_run_case_file(tmp_path, case_file))
    fresh = cases.mesh_file.load_case(case_file)
    probe = fresh.probes["corner_uy"]
    expected = reference.solve(fresh).displacement[probe.node, probe.component]
    for name in ("reference", "skfem"):
        assert not after[name].cached
        # SuperLU vs SuperLU
        assert after[name].probes["corner_uy"].value == pytest.approx(expected, rel=1e-10)


USER_ADAPTER = """\
from femcheck.adapters.reference_adapter import ReferenceAdapter

FACTOR = {factor}


class MyFem(ReferenceAdapter):
    \"\"\"The oracle, scaled by FACTOR: a user's own adapter under development.\"\"\"

    def solve(self, problem, options):
        solution = super().solve(problem, options)
        solution.displacement = FACTOR * solution.displacement
        return solution
"""


def test_an_edited_user_adapter_module_is_solved_again_and_fails(tmp_path, monkeypatch):
    module = tmp_path / "user_fem_adapter.py"
    module.write_text(USER_ADAPTER.format(factor="1.00"))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))  # the isolated child imports it too
    adapters = ("reference", "user_fem_adapter:MyFem")
    before = _by_adapter(_run_case_file(tmp_path, _write_case(tmp_path), adapters))
    assert before[adapters[1]].oracle.max_relative < 1e-12
    module.write_text(USER_ADAPTER.format(factor="1.01"))
    # same size: Python's .pyc check compares size and whole-second mtime; a human edit is
    # seconds later, this one is not, so move its mtime as the next second would
    stat = module.stat()
    os.utime(module, (stat.st_atime, stat.st_mtime + 2))
    result = _run_case_file(tmp_path, tmp_path / "membrane.toml", adapters)
    after = _by_adapter(result)
    assert not after[adapters[1]].cached and after["reference"].cached
    assert after[adapters[1]].oracle.max_relative == pytest.approx(0.01, rel=1e-9)
    assert any(check.adapter == adapters[1] and check.source == "oracle"
               for check in result.failures)


def test_an_edited_project_module_the_child_imported_invalidates_its_results(tmp_path, monkeypatch):
    # contracts/validation.py was outside the old code hash; the child's manifest lists it
    import femcheck.cache
    import femcheck.contracts.validation
    from femcheck import contracts

    case_file = _write_case(tmp_path)
    _run_case_file(tmp_path, case_file, adapters=("reference",))
    validation = str(Path(contracts.validation.__file__).resolve())
    entries = [femcheck.cache.load_solution(path) for path in (tmp_path / "cache").glob("*.npz")]
    assert [validation in entry.extra["code_manifest"] for entry in entries] == [True]
    real_sha256 = femcheck.cache.file_sha256
    # the file's bytes as they would hash after an edit, without editing the repository
    monkeypatch.setattr(femcheck.cache, "file_sha256",
                        lambda path: "edited" if str(path) == validation else real_sha256(path))
    result = _run_case_file(tmp_path, case_file, adapters=("reference",))
    assert not _by_adapter(result)["reference"].cached


def test_an_upgraded_framework_invalidates_its_results(tmp_path, monkeypatch):
    from femcheck import adapters

    case_file = _write_case(tmp_path)
    _run_case_file(tmp_path, case_file)
    real_version = adapters.base.distribution_version
    monkeypatch.setattr(adapters.base, "distribution_version",
                        lambda name: "99.0" if name == "scikit-fem" else real_version(name))
    after = _by_adapter(_run_case_file(tmp_path, case_file))
    assert not after["skfem"].cached
    assert after["reference"].cached  # the oracle does not declare scikit-fem


def test_adapters_report_the_versions_of_their_frameworks_before_solving():
    import importlib.metadata

    from femcheck.adapters import get_adapter

    version = importlib.metadata.version
    assert get_adapter("skfem").framework_versions()["scikit-fem"] == version("scikit-fem")
    assert (get_adapter("fenicsx").framework_versions()["fenics-dolfinx"]
            == version("fenics-dolfinx"))
    assert set(get_adapter("reference").framework_versions()) == {"numpy", "scipy", "pyamg"}


def test_tampered_error_norms_are_recomputed_not_used(tmp_path):
    run = dict(cases=["manufactured2d"], levels=[0], adapters=["reference"])
    true_l2 = _run(tmp_path, **run)[0].rows[0].errors["l2"].absolute
    [stored] = (tmp_path / "cache").glob("*.error_norms.json")
    record = json.loads(stored.read_text())
    values = record.get("values", record)  # whatever the layout, change the number only
    values["l2"] = 0.0
    stored.write_text(json.dumps(record))
    rerun = _run(tmp_path, **run)[0].rows[0]
    assert rerun.errors["l2"].absolute == pytest.approx(true_l2, rel=ROUNDOFF)
    assert true_l2 > 0


def test_a_tampered_cached_solution_is_solved_again(tmp_path):
    from femcheck.contracts.solution import load_solution, save_solution

    run = dict(cases=["square"], levels=[0], adapters=["reference", "skfem"])
    _run(tmp_path, **run)
    for path in (tmp_path / "cache").glob("*.npz"):
        entry = load_solution(path)
        entry.displacement = 1.01 * entry.displacement  # every other field left as stored
        save_solution(path, entry)
    rows = _by_adapter(_run(tmp_path, **run)[0])
    assert not any(row.cached for row in rows.values())
    assert rows["skfem"].oracle.max_relative < 1e-10


WRITER = """\
import sys
import numpy as np
from femcheck.contracts.solution import Solution, load_solution, save_solution

path, writer, n_writes = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
failures = 0
for i in range(n_writes):
    try:
        written = np.full((400, 2), float(writer))
        save_solution(path, Solution("reference", "square", 0, displacement=written))
        u = load_solution(path).displacement
        # complete and from one writer: the right shape, one value throughout
        failures += int(u.shape != (400, 2) or not np.all(u == u[0, 0]))
    except Exception as error:
        failures += 1
        print(type(error).__name__, error, file=sys.stderr)
print(failures)
"""


def test_concurrent_writers_of_one_key_never_fail(tmp_path):
    path = tmp_path / "cache" / "one-key.npz"
    n_writes = 300
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(writer),
                                 str(n_writes)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True) for writer in (1, 2, 3)]
    outputs = [writer.communicate(timeout=300) for writer in writers]
    assert [int(out) for out, _ in outputs] == [0, 0, 0], [err[-500:] for _, err in outputs]
    assert sorted(p.name for p in path.parent.iterdir()) == ["one-key.npz"]  # no temporary left


def test_an_unwritable_cache_dir_is_one_warning_and_results_are_kept(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")  # a folder below a regular file cannot exist, even for root
    cache_dir = blocker / "cache"
    # patch2d: error norms and plots without an order check (levels 0-1 of manufactured2d
    # are pre-asymptotic, so its order checks now fail over those two levels, as they should)
    result, index = _run(tmp_path, cases=["patch2d"], levels=[0, 1],
                         adapters=["reference", "skfem"], cache_dir=cache_dir)
    assert {row.status for row in result.rows} == {"ok"}
    assert result.failures == [] and index.is_file()
    warned = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warned) == 1  # once per run, not once per solve, norm or plot
    assert str(cache_dir) in warned[0] and "NotADirectoryError" in warned[0]


def test_plots_are_cached_in_the_chosen_cache_dir_and_not_without_a_cache(tmp_path, monkeypatch):
    run = dict(cases=["manufactured2d"], levels=[0, 1], adapters=["reference", "skfem"])
    _run(tmp_path, cache_dir=tmp_path / "cache", **run)
    assert len(list((tmp_path / "cache" / "plots").glob("*.png"))) >= 2  # convergence, timings
    _, index = _run(tmp_path / "uncached", cache_dir=tmp_path / "uncached-cache", use_cache=False,
                    **run)
    assert not (tmp_path / "uncached-cache").exists()
    assert list(index.parent.glob("*.png"))  # the report still has its plots


def test_the_child_lists_project_and_user_modules_but_no_installed_package(tmp_path):
    from femcheck.contracts.sources import imported_sources

    user = tmp_path / "user_case_factory.py"
    user.write_text("VALUE = 1\n")
    child = subprocess.run([sys.executable, "-c", textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(tmp_path)!r})
        import numpy, scipy.sparse, user_case_factory
        from femcheck.contracts.sources import imported_sources
        print(json.dumps(imported_sources()))""")], capture_output=True, text=True, check=True)
    manifest = json.loads(child.stdout)
    assert str(user.resolve()) in manifest
    cache_source = Path(imported_sources.__code__.co_filename).resolve()  # femcheck/cache.py
    assert str(cache_source) in manifest
    assert not [path for path in manifest if "site-packages" in path or "/numpy/" in path]


def test_the_norms_key_covers_the_oracles_displacement():
    """A framework's norms may be derived from its difference to the oracle
    (femcheck.norms_by_difference): another oracle displacement is another key."""
    from femcheck import cases
    from femcheck.cache import norms_key

    problem = cases.build("manufactured2d", 0)
    u = np.zeros((problem.mesh.n_nodes, problem.dim))
    oracle = np.ones_like(u)
    assert norms_key("k", problem, u, oracle) == norms_key("k", problem, u, oracle.copy())
    assert norms_key("k", problem, u, oracle) != norms_key("k", problem, u, 2.0 * oracle)
    assert norms_key("k", problem, u, oracle) != norms_key("k", problem, u)


def test_framework_versions_are_read_once_per_run_and_anew_by_the_next(tmp_path, monkeypatch):
    """Part of every cache key, but one dpkg-query per Debian package: read once per run
    (a run is one snapshot of what is installed), and again by the next run."""
    from femcheck.adapters.skfem_adapter import SkfemAdapter

    calls = []
    real = SkfemAdapter.framework_versions

    def counted(self):
        calls.append(1)
        return real(self)

    monkeypatch.setattr(SkfemAdapter, "framework_versions", counted)
    run = dict(cases=["square"], levels=[0, 1, 2], adapters=["reference", "skfem"])
    _run(tmp_path, **run)
    assert len(calls) == 1  # three case levels, one reading
    _run(tmp_path, **run)
    assert len(calls) == 2
