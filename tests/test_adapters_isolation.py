"""Isolated runs: crashes, hangs, errors and missing frameworks become Solutions with a
status and a reason, other adapters' results survive, and FEniCSx under mpirun matches serial."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from femcheck.adapters import get_adapter
from femcheck.adapters.isolation import run_isolated
from femcheck.adapters.skfem_adapter import SkfemAdapter

# This module is imported by isolated children (for its broken adapters), where tests/ is
# not on sys.path: the Problem factory is imported through the repository root instead.
HERE = "tests.test_adapters_isolation"
PLATE = {"factory": "tests.adapter_problems:build", "args": ["plate", 0],
         "kwargs": {"plane": "strain"}}
BOX = {"factory": "tests.adapter_problems:build", "args": ["box", 0],
       "kwargs": {"n": 3, "prescribed_shift": 0.02, "permute": 5}}
ROUND_OFF = 1e-10  # same mesh, same forms, direct solves: only round-off differs


class CrashingAdapter(SkfemAdapter):
    """Dies of a segmentation fault in the middle of a solve."""

    name = "crashing"

    def solve(self, problem, options):
        os.kill(os.getpid(), signal.SIGSEGV)


class HangingAdapter(SkfemAdapter):
    name = "hanging"

    def solve(self, problem, options):
        time.sleep(600)


class RaisingAdapter(SkfemAdapter):
    name = "raising"

    def solve(self, problem, options):
        raise RuntimeError("matrix is not positive definite at node 7")


class MissingFrameworkAdapter(SkfemAdapter):
    name = "missing"

    def available(self):
        return False, "frameworkx not importable: ModuleNotFoundError: No module named 'frameworkx'"


def max_relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_bad_adapters_are_reported_and_good_results_survive():
    good_before = run_isolated("skfem", PLATE, {"solver": "direct"}, timeout=60)
    crashed = run_isolated(f"{HERE}:CrashingAdapter", PLATE, {}, timeout=60)
    hung = run_isolated(f"{HERE}:HangingAdapter", PLATE, {}, timeout=2)
    raised = run_isolated(f"{HERE}:RaisingAdapter", PLATE, {}, timeout=60)
    missing = run_isolated(f"{HERE}:MissingFrameworkAdapter", PLATE, {}, timeout=60)
    good_after = run_isolated("reference", PLATE, {"solver": "direct"}, timeout=60)

    assert crashed.status == "failed" and "killed by SIGSEGV" in crashed.reason
    assert "Fatal Python error" in crashed.reason  # the child's stderr tail is kept
    assert hung.status == "timeout" and "timed out after 2 s" in hung.reason
    assert 2 <= hung.timings["wall"] < 2 + 5  # killed promptly (SIGTERM, then SIGKILL)
    assert raised.status == "failed"
    assert raised.reason == "RuntimeError: matrix is not positive definite at node 7"
    assert missing.status == "skipped" and "No module named 'frameworkx'" in missing.reason
    for bad in (crashed, hung, raised, missing):
        assert bad.displacement is None and bad.case == "plate" and bad.level == 0

    in_process = SkfemAdapter().solve(build_from_spec(PLATE), {"solver": "direct"})
    for good in (good_before, good_after):
        assert good.status == "ok" and good.timings["wall"] > 0
        # the same numbers as in-process: the file round trip is lossless, the solve identical
        assert max_relative(good.displacement, in_process.displacement) <= ROUND_OFF
    assert np.array_equal(good_before.displacement, in_process.displacement)


def test_a_missing_capability_is_a_skip_with_the_capability_named():
    class_spec = {"factory": "tests.adapter_problems:build", "args": ["box", 0], "kwargs": {"n": 1}}
    solution = run_isolated(f"{HERE}:Plane2DOnly", class_spec, {}, timeout=60)
    assert solution.status == "skipped"
    assert solution.reason.startswith("plane2d-only lacks body_force, dim3")


class Plane2DOnly(SkfemAdapter):
    name = "plane2d-only"
    capabilities = frozenset({"dim2", "plane_stress", "plane_strain"})


def test_a_bad_spec_is_a_failed_solution_not_an_exception():
    spec = {"factory": "tests.adapter_problems:no_such", "args": ["plate", 0]}
    solution = run_isolated("skfem", spec, {}, 60)
    assert solution.status == "failed" and "no_such" in solution.reason


@pytest.mark.fenicsx
def test_a_diverged_ksp_is_a_failed_solution_with_the_reason():
    solution = get_adapter("fenicsx").solve(build_from_spec(PLATE),
                                            {"solver": "cg+gamg", "maxiter": 2})
    assert solution.status == "failed" and not solution.solver.converged
    assert "KSP diverged: DIVERGED_MAX_IT" in solution.reason
    assert solution.solver.iterations == 2


def build_from_spec(spec: dict):
    from femcheck.contracts.problem import build_problem

    return build_problem(spec)


CANTILEVER3D = {"factory": "femcheck.cases:build", "args": ["cantilever3d", 0], "kwargs": {}}


@pytest.mark.fenicsx
@pytest.mark.mpi
@pytest.mark.parametrize("spec", [BOX, CANTILEVER3D], ids=["box-renumbered", "cantilever3d"])
def test_fenicsx_on_two_ranks_gives_the_serial_result(spec):
    serial = get_adapter("fenicsx").solve(build_from_spec(spec), {"solver": "direct"})
    parallel = run_isolated("fenicsx", spec, {"solver": "direct"}, timeout=120, n_ranks=2)
    assert parallel.status == "ok", parallel.reason
    assert parallel.n_ranks == 2 and parallel.solver.name == "mumps"
    assert max_relative(parallel.displacement, serial.displacement) <= ROUND_OFF
    assert max_relative(parallel.reactions, serial.reactions) <= ROUND_OFF
    assert abs(parallel.strain_energy - serial.strain_energy) <= ROUND_OFF * serial.strain_energy
    iterative = run_isolated("fenicsx", spec, {"solver": "cg+gamg", "rtol": 1e-10}, timeout=120,
                             n_ranks=2)
    assert iterative.status == "ok" and iterative.solver.residual <= 1e-10
    # a loose check only: the rtol-derived bound is tested serially in test_adapters_crosscheck
    assert max_relative(iterative.displacement, serial.displacement) <= 1e-6


@pytest.mark.fenicsx
@pytest.mark.mpi
def test_a_hang_under_mpirun_is_killed_with_all_its_ranks():
    start = time.perf_counter()
    hung = run_isolated(f"{HERE}:HangingAdapter", PLATE, {}, timeout=3, n_ranks=2)
    assert hung.status == "timeout"
    assert time.perf_counter() - start < 3 + 8


def test_children_do_not_inherit_the_parents_mpi_job():
    from femcheck.adapters.isolation import child_environment

    parent = {"PATH": "/usr/bin", "OMPI_COMM_WORLD_RANK": "0", "PMIX_RANK": "0",
              "OMPI_MCA_ess": "singleton", "OMPI_MCA_btl": "self,vader",
              "OMPI_ALLOW_RUN_AS_ROOT": "1"}
    child = child_environment(parent)
    assert child == {"PATH": "/usr/bin", "OMPI_MCA_btl": "self,vader"}
