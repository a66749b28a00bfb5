"""The harness hands its built Problem to the isolated children as a file.

contracts.problem_file writes the Problem once into the child's temporary folder; every
rank maps it instead of running the factory again (at 1e6 dofs, 7-8 s of mesh generation
per rank). What must hold: the child solves the harness's very Problem, never calls the
factory, validates what it reads unless the spec is marked "validated", and the file is
gone after the solve.
"""

import os
import tempfile
import textwrap
from dataclasses import replace

import numpy as np
import pytest

from femcheck import cases
from femcheck.adapters.isolation import run_isolated
from femcheck.adapters.worker_pool import WorkerPool
from femcheck.contracts.problem import ExactSolution
from femcheck.contracts.problem_file import load_problem, save_problem
from femcheck.runner import child_spec, problem_spec


def test_the_file_gives_back_the_same_problem_without_its_exact_solution(tmp_path):
    problem = cases.build("cantilever3d", 0, n0=2)
    problem = replace(problem, exact=ExactSolution(lambda x: x, lambda x: x))  # unpicklable
    save_problem(tmp_path / "problem.bin", problem)
    loaded = load_problem(tmp_path / "problem.bin")
    assert loaded.exact is None  # no solver receives it
    assert (loaded.name, loaded.level, loaded.material, loaded.dirichlet, loaded.probes) == \
        (problem.name, problem.level, problem.material, problem.dirichlet, problem.probes)
    for name in ("points", "cells"):
        np.testing.assert_array_equal(getattr(loaded.mesh, name), getattr(problem.mesh, name))
        assert getattr(loaded.mesh, name).dtype == getattr(problem.mesh, name).dtype
    for group, facets in problem.mesh.boundaries.items():
        np.testing.assert_array_equal(loaded.mesh.boundaries[group], facets)
    np.testing.assert_array_equal(loaded.tractions[0].values, problem.tractions[0].values)
    assert loaded.mesh.recipe == problem.mesh.recipe  # the native dolfinx path still works


def test_writing_into_a_mapped_array_leaves_the_file_as_it_was(tmp_path):
    problem = cases.build("cantilever", 0)
    save_problem(tmp_path / "problem.bin", problem)
    first = load_problem(tmp_path / "problem.bin")
    first.mesh.points[:] = 0.0  # copy-on-write: this child's own pages only
    np.testing.assert_array_equal(load_problem(tmp_path / "problem.bin").mesh.points,
                                  problem.mesh.points)


def test_a_file_that_is_not_a_problem_is_refused(tmp_path):
    (tmp_path / "other.bin").write_bytes(b"PK\x03\x04 a zip, say")
    with pytest.raises(ValueError, match="not a femcheck Problem file"):
        load_problem(tmp_path / "other.bin")


FACTORY = textwrap.dedent("""
    import os

    from femcheck import cases


    def transported_beam(level):
        if os.environ.get("FEMCHECK_WORKER"):  # set in every isolated child
            raise RuntimeError("the factory ran in the child")
        return cases.build("cantilever", level)


    def unconstrained(level):
        from dataclasses import replace

        return replace(cases.build("cantilever", level), dirichlet=())
""")


@pytest.fixture
def factory_module(tmp_path, monkeypatch):
    (tmp_path / "transported_factory.py").write_text(FACTORY)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))  # a child could import it (and must not)
    import transported_factory

    return transported_factory


def test_no_child_runs_the_factory_and_the_run_passes(factory_module, tmp_path):
    from femcheck import api

    result = api.run("transported_factory:transported_beam", adapters=("reference", "fenicsx"),
                     n_ranks=2, use_cache=False, report_dir=tmp_path / "report")
    rows = result.rows.set_index("adapter")
    assert list(rows.loc[["reference", "fenicsx"], "status"]) == ["ok", "ok"], \
        list(rows["reason"])
    # the same discrete system solved directly by both: they agree to round-off
    assert rows.loc["fenicsx", "max_diff_vs_oracle"] < 1e-10
    assert result.passed, result.failures


def _leftover_problem_files(folder) -> list[str]:
    return [os.path.join(root, name) for root, _, names in os.walk(folder) for name in names
            if name.startswith("problem")]


def test_the_file_is_gone_after_a_fresh_child(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # run_isolated's folder in here
    spec = problem_spec("cantilever3d", 0, {"n0": 2})
    solution = run_isolated("reference", child_spec(spec), {}, timeout=120,
                            problem=cases.build("cantilever3d", 0, n0=2))
    assert solution.ok, solution.reason
    assert solution.extra["problem_source"] == "file"
    assert _leftover_problem_files(tmp_path) == []


def test_the_file_is_gone_after_a_warm_worker_answered(factory_module):
    problem = cases.build("cantilever", 0)
    spec = {"factory": "transported_factory:transported_beam", "args": [0]}
    with WorkerPool() as pool:
        for n_ranks in (1, 2):
            solution = pool.solve("fenicsx", spec, {}, timeout=120, n_ranks=n_ranks,
                                  problem=problem)
            assert solution.ok, solution.reason
            assert solution.extra["problem_source"] == "file"
            (worker,) = pool._idle[("fenicsx", n_ranks)]  # kept warm: its folder still there
            assert worker.folder.is_dir() and _leftover_problem_files(worker.folder) == []


def test_without_a_file_the_child_builds_from_the_spec(factory_module):
    spec = {"factory": "transported_factory:transported_beam", "args": [0]}
    solution = run_isolated("reference", spec, {}, timeout=120)  # no problem: the factory
    assert solution.status == "failed" and "the factory ran in the child" in solution.reason


def test_a_child_validates_the_file_of_an_unmarked_spec(factory_module):
    # a case file's or a user's factory's Problem is validated by the child as it was
    problem = factory_module.unconstrained(0)
    spec = {"factory": "transported_factory:unconstrained", "args": [0]}
    solution = run_isolated("reference", spec, {}, timeout=120, problem=problem)
    assert solution.status == "failed" and "RigidBodyMotion" in solution.reason


def test_a_file_the_child_cannot_read_falls_back_to_the_spec(tmp_path, monkeypatch):
    # a parameter whose class only the harness can import (say, one of the user's script)
    (tmp_path / "harness_only.py").write_text("class Marker:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))  # not on the children's PYTHONPATH
    import harness_only

    problem = cases.build("cantilever", 0)
    problem = replace(problem, params={**problem.params, "marker": harness_only.Marker()})
    spec = problem_spec("cantilever", 0, {})
    solution = run_isolated("reference", child_spec(spec), {}, timeout=120, problem=problem)
    assert solution.ok, solution.reason
    source = solution.extra["problem_source"]
    assert source.startswith("spec (the harness's file: ModuleNotFoundError"), source
