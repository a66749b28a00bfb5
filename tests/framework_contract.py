"""The tests every optional-framework adapter (NGSolve, FElupe, Nutils, MFEM, GetFEM, Kratos)
is held to: each test_adapter_<framework>.py subclasses ``FrameworkContract`` with its
adapter's name and framework module, and pytest collects the inherited tests.

They reuse the cross-check of tests/test_adapters_crosscheck.py (the same Problems, the
oracle solved by elimination; identical P1 discretisations solved directly leave only
round-off: 1e-10, or ε·κ where the system is worse conditioned; the rtol-derived bound for
iterative solves) and add the patch tests against their exact linear field, a renumbered
Problem, one run through the real isolated path, the negative tests (a wrong plane mode,
an unconverged solve, swapped mesh nodes) and the import check.
"""

from __future__ import annotations

import importlib
import subprocess
import sys

import numpy as np
import pytest
from test_adapters_crosscheck import (
    assert_agrees,
    check_direct,
    check_iterative,
    check_patch_exact,
    check_renumbered,
    problem_keys,
    problem_named,
)
from test_adapters_crosscheck import (
    test_cross_check_catches_plane_mode_confusion as plane_mode_caught,
)

from femcheck.adapters import get_adapter
from femcheck.adapters.isolation import run_isolated
from femcheck.contracts.problem import Problem

#: an adapter may restart its CG a few times (NGSolve's does, see its CG_RESTARTS)
CG_ATTEMPTS = 5


def moved_node(problem: Problem, node: int) -> Problem:
    """The same Problem with one node's coordinates shifted: a stand-in for a mesh whose
    vertex ``node`` is not the Problem's node ``node``."""
    from dataclasses import replace

    points = problem.mesh.points.copy()
    points[node] += 0.01
    return replace(problem, mesh=replace(problem.mesh, points=points))


def with_nodes_swapped(problem: Problem, first: int = 1, second: int = 2) -> Problem:
    """The same mesh with nodes ``first`` and ``second`` renumbered into each other: what a
    framework that silently renumbered nodes would hold (for the node-check negative tests)."""
    from dataclasses import replace

    from femcheck.contracts.problem import Mesh

    new_of_old = np.arange(problem.mesh.n_nodes)
    new_of_old[[first, second]] = [second, first]
    mesh = problem.mesh
    boundaries = {k: new_of_old[f] for k, f in mesh.boundaries.items()}
    return replace(problem, mesh=Mesh(mesh.points[new_of_old], new_of_old[mesh.cells],
                                      boundaries, mesh.diagonal))


def check_import_free(module: str) -> None:
    """Importing ``adapters`` must not import the framework (each adapter imports it lazily)."""
    code = f"import sys, adapters; sys.exit(1 if {module!r} in sys.modules else 0)"
    child = subprocess.run([sys.executable, "-c", code])
    assert child.returncode == 0, f"importing adapters imported {module}"


def isolated_equals_reference(adapter: str) -> None:
    """Through the harness's own path: a child process rebuilds and solves the Problem."""
    spec = {"factory": "tests.adapter_problems:build", "args": ["box", 0],
            "kwargs": {"n": 3, "prescribed_shift": 0.02, "permute": 5}}
    solution = run_isolated(adapter, spec, {"solver": "direct"}, timeout=300)
    assert solution.status == "ok", solution.reason
    from tests.adapter_problems import build

    problem = build("box", 0, n=3, prescribed_shift=0.02, permute=5)
    reference = get_adapter("reference").solve(problem,
                                                {"solver": "direct", "dirichlet": "elimination"})
    assert_agrees(solution, reference)


class FrameworkContract:
    """The checks above as pytest methods, for one adapter."""

    adapter: str = ""  # the adapter's name
    module: str = ""  # its framework's module, which ``import adapters`` must not import
    #: "module:function" of the adapter's function that hands the Problem's mesh to the
    #: framework (the Problem its first argument), patched by the swapped-nodes test to hand
    #: over a renumbered mesh; empty when there is none (GetFEM builds its mesh inline,
    #: Kratos' model_part takes the Model first): its own test module checks its node map
    mesh_builder: str = ""
    #: key -> the finding that makes this framework's iterative solve fail there: the test
    #: then asserts it still fails (so a fixed framework shows up, instead of a skip)
    iterative_failures: dict[str, str] = {}

    @pytest.mark.parametrize("key", problem_keys())
    def test_direct_solve_equals_reference(self, key):
        check_direct(self.adapter, key)

    @pytest.mark.parametrize("key", problem_keys())
    def test_iterative_solve_within_rtol_bound(self, key):
        if key in self.iterative_failures:
            with pytest.raises(AssertionError):
                check_iterative(self.adapter, key)
            return
        check_iterative(self.adapter, key)

    @pytest.mark.parametrize("key", ["patch2d@0", "patch3d@0"])
    def test_patch_tests_are_exact(self, key):
        check_patch_exact(self.adapter, key)

    @pytest.mark.parametrize("key", ["plate-prescribed", "box-prescribed"])
    def test_renumbered_nodes_keep_their_displacements(self, key):
        check_renumbered(self.adapter, key)

    def test_isolated_run_equals_reference(self):
        isolated_equals_reference(self.adapter)

    def test_importing_adapters_imports_no_framework(self):
        check_import_free(self.module)

    @pytest.mark.parametrize("key,wrong", [("plate-stress", "strain"), ("plate-strain", "stress")])
    def test_cross_check_catches_plane_mode_confusion(self, key, wrong):
        """Negative test: the adapter forced into the wrong 2D mode is caught (> 1e-3 off)."""
        plane_mode_caught(self.adapter, key, wrong)

    def test_an_unconverged_iterative_solve_is_a_failed_solution(self):
        """Negative test: 3 iterations cannot reach 1e-10: status failed, the reason says so."""
        solution = get_adapter(self.adapter).solve(
            problem_named("plate-strain"), {"solver": "iterative", "rtol": 1e-10, "maxiter": 3})
        assert solution.status == "failed" and "did not reach rtol 1e-10" in solution.reason
        assert not solution.solver.converged and solution.solver.iterations <= 3 * CG_ATTEMPTS

    def test_swapped_mesh_nodes_are_an_error_naming_the_node(self, monkeypatch):
        """Negative test: a framework mesh with nodes 1 and 2 swapped is refused, naming one."""
        if not self.mesh_builder:
            pytest.skip(f"{self.adapter} has no mesh builder taking the Problem first; its own "
                        "test module checks its node map with moved_node")
        module_name, _, builder = self.mesh_builder.partition(":")
        module = importlib.import_module(module_name)
        original = getattr(module, builder)
        monkeypatch.setattr(module, builder, lambda problem, *args, **kwargs: original(
            with_nodes_swapped(problem), *args, **kwargs))
        with pytest.raises(ValueError, match=rf"^{self.adapter}: .*node [12]\b"):
            get_adapter(self.adapter).solve(problem_named("plate-stress"), {"solver": "direct"})
