"""The result cache: a stored Solution comes back identical, and any change of what
determines it changes the key (so a stale result is never reused). The end-to-end
staleness regressions are in tests/test_cache_trust.py."""

import dataclasses

import numpy as np

from femcheck import cases
from femcheck.cache import ResultCache, solve_key
from femcheck.contracts.solution import Solution, SolverInfo, load_solution, save_solution

VERSIONS = {"scikit-fem": "12.0.2", "numpy": "1.24.2"}


def _solution() -> Solution:
    rng = np.random.default_rng(0)
    return Solution(
        adapter="skfem", case="square", level=1, displacement=rng.normal(size=(6, 2)),
        strain_energy=0.125, external_work=0.25, reactions=rng.normal(size=(6, 2)),
        solver=SolverInfo(name="cg+pyamg-sa", iterations=12, residual=3e-11, rtol=1e-10),
        timings={"assembly": 0.1, "solve": 0.2}, peak_memory_mb=100.0, versions={"numpy": "1.24.2"},
        n_dofs=12,
    )


def test_saved_solution_round_trips_exactly(tmp_path):
    original = _solution()
    save_solution(tmp_path / "s.npz", original)
    loaded = load_solution(tmp_path / "s.npz")
    # bit-for-bit: the cache must not perturb results (npz stores float64 exactly)
    np.testing.assert_array_equal(loaded.displacement, original.displacement)
    np.testing.assert_array_equal(loaded.reactions, original.reactions)
    assert loaded.summary() == original.summary()


def test_key_changes_with_everything_that_determines_the_result():
    problem = cases.build("square", 1)
    base = solve_key("skfem", problem, {}, 1, VERSIONS)
    # an identical Problem built again (a new object) has the identical key
    assert base == solve_key("skfem", cases.build("square", 1), {}, 1, dict(VERSIONS))
    assert base != solve_key("fenicsx", problem, {}, 1, VERSIONS)
    assert base != solve_key("skfem", cases.build("square", 2), {}, 1, VERSIONS)
    assert base != solve_key("skfem", problem, {"solver": "cg-amg"}, 1, VERSIONS)
    assert base != solve_key("skfem", problem, {}, 2, VERSIONS)
    assert base != solve_key("skfem", problem, {}, 1, VERSIONS | {"scikit-fem": "12.0.3"})


def test_key_changes_with_any_value_of_the_built_problem():
    problem = cases.build("square", 1)
    base = solve_key("skfem", problem, {}, 1, VERSIONS)
    stiffer_material = dataclasses.replace(problem.material, E=2 * problem.material.E)
    stiffer = dataclasses.replace(problem, material=stiffer_material)
    moved = problem.mesh.points.copy()
    moved[4] += 1e-12  # one interior coordinate, by far less than any tolerance
    assert base != solve_key("skfem", stiffer, {}, 1, VERSIONS)
    moved_problem = dataclasses.replace(problem,
                                        mesh=dataclasses.replace(problem.mesh, points=moved))
    assert base != solve_key("skfem", moved_problem, {}, 1, VERSIONS)


def _square_solution(problem) -> Solution:
    return dataclasses.replace(_solution(), displacement=np.ones((problem.mesh.n_nodes, 2)),
                               reactions=None, extra={"code_manifest": {__file__: "x"}})


def test_only_successful_results_are_cached(tmp_path, monkeypatch):
    # code is not the subject here
    monkeypatch.setattr("femcheck.cache.changed_source", lambda manifest: None)
    problem = cases.build("square", 1)
    cache = ResultCache(tmp_path)
    cache.put("good", _square_solution(problem), problem)
    failure = Solution(adapter="skfem", case="square", level=1, status="failed", reason="boom")
    cache.put("bad", failure, problem)
    assert cache.get("good", problem) is not None
    assert cache.get("bad", problem) is None
    assert ResultCache(tmp_path, enabled=False).get("good", problem) is None


def test_peak_memory_of_a_child_is_its_own_not_its_parents():
    import subprocess
    import sys

    ballast = np.ones(80 * 2**20 // 8)  # the parent holds 80 MiB more than a fresh interpreter
    ballast[::4096] += 1.0  # touch every page
    child = subprocess.run([sys.executable, "-c", "from contracts.solution import peak_memory_mb; "
                            "print(peak_memory_mb())"], capture_output=True, text=True, check=True)
    from femcheck.contracts.solution import peak_memory_mb

    assert peak_memory_mb() > 80
    # a bare interpreter with numpy needs ~30-60 MiB: far below the parent's peak
    assert float(child.stdout) < peak_memory_mb() - 40
    del ballast


def test_an_entry_copied_under_another_key_is_not_served(tmp_path, monkeypatch):
    import shutil

    # code is not the subject here
    monkeypatch.setattr("femcheck.cache.changed_source", lambda manifest: None)
    problem = cases.build("square", 1)
    cache = ResultCache(tmp_path)
    cache.put("key-a", _square_solution(problem), problem)
    shutil.copyfile(tmp_path / "key-a.npz", tmp_path / "key-b.npz")
    assert cache.get("key-a", problem) is not None
    assert cache.get("key-b", problem) is None  # it names key-a inside
    assert cache.get("key-a", cases.build("square", 2)) is None  # another Problem's entry


def test_a_displacement_of_the_wrong_shape_or_not_finite_is_never_cached(tmp_path):
    problem = cases.build("square", 1)
    cache = ResultCache(tmp_path)
    good, n_nodes = _square_solution(problem), problem.mesh.n_nodes
    flat = dataclasses.replace(good, displacement=np.ones(2 * n_nodes))
    overflowed = dataclasses.replace(good, displacement=np.full((n_nodes, 2), np.inf))
    unlisted = dataclasses.replace(good, extra={})  # no code manifest from the child
    for key, solution in (("flat", flat), ("overflowed", overflowed), ("unlisted", unlisted)):
        cache.put(key, solution, problem)
    assert list(tmp_path.iterdir()) == []


def test_a_value_the_key_cannot_hash_is_an_error_naming_its_type():
    import pytest

    from femcheck.cache import content_digest

    with pytest.raises(TypeError, match="cannot hash a object into a cache key"):
        content_digest({"E": 1.0, "callback": object()})


def test_numbers_hash_exactly_and_by_type():
    from femcheck.cache import content_digest

    assert content_digest(0.1 + 0.2) != content_digest(0.3)  # no rounding to a printed form
    assert content_digest(1) != content_digest(1.0) != content_digest("1")
    assert content_digest(np.zeros(3)) != content_digest(np.zeros(3, dtype=np.float32))
    assert content_digest(np.zeros((2, 3))) != content_digest(np.zeros((3, 2)))


def test_error_norm_records_are_verified_on_read(tmp_path):
    import json

    cache = ResultCache(tmp_path)
    cache.put_derived("k", "error_norms", {"l2": 0.5})
    assert cache.get_derived("k", "error_norms") == {"l2": 0.5}
    record = json.loads((tmp_path / "k.error_norms.json").read_text())
    (tmp_path / "k2.error_norms.json").write_text(json.dumps(record))  # moved to another key
    record["values"]["l2"] = 0.25
    (tmp_path / "k.error_norms.json").write_text(json.dumps(record))  # edited value
    assert cache.get_derived("k", "error_norms") is None
    assert cache.get_derived("k2", "error_norms") is None


def test_the_error_norm_key_follows_the_displacement_and_the_exact_solution():
    from femcheck.cache import norms_key

    problem = cases.build("manufactured2d", 0)
    u = np.zeros((problem.mesh.n_nodes, 2))
    base = norms_key("solve-key", problem, u)
    assert base == norms_key("solve-key", problem, u.copy())
    assert base != norms_key("other-solve-key", problem, u)
    assert base != norms_key("solve-key", problem, u + 1e-15)
    halved = dataclasses.replace(problem.exact,
                                 displacement=lambda x: 0.5 * problem.exact.displacement(x))
    assert base != norms_key("solve-key", dataclasses.replace(problem, exact=halved), u)
