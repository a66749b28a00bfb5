"""Checks every optional-framework adapter (NGSolve, FElupe, Nutils) passes, by adapter name.

They reuse the cross-check of tests/test_adapters_crosscheck.py (the same Problems, the
oracle solved by elimination, 1e-10 or ε·κ relative for direct solves, the rtol-derived
bound for iterative ones) and add the patch tests against their exact linear field, a
renumbered Problem, and one run through the real isolated path.
"""

from __future__ import annotations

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

from adapters import get_adapter
from adapters.isolation import run_isolated

KEYS = problem_keys()
PATCH_CASES = ["patch2d@0", "patch3d@0"]
#: an adapter may restart its CG a few times (NGSolve's does, see its CG_RESTARTS)
CG_ATTEMPTS = 5


def direct_equals_reference(adapter_name: str, key: str) -> None:
    check_direct(adapter_name, key)


def iterative_within_bound(adapter_name: str, key: str) -> None:
    check_iterative(adapter_name, key)


def isolated_equals_reference(adapter_name: str) -> None:
    """Through the harness's own path: a child process rebuilds and solves the Problem."""
    spec = {"factory": "tests.adapter_problems:build", "args": ["box", 0],
            "kwargs": {"n": 3, "prescribed_shift": 0.02, "permute": 5}}
    solution = run_isolated(adapter_name, spec, {"solver": "direct"}, timeout=300)
    assert solution.status == "ok", solution.reason
    from tests.adapter_problems import build

    problem = build("box", 0, n=3, prescribed_shift=0.02, permute=5)
    reference = get_adapter("reference").solve(problem,
                                                {"solver": "direct", "dirichlet": "elimination"})
    assert_agrees(solution, reference)


def with_nodes_swapped(problem, first: int = 1, second: int = 2):
    """The same mesh with nodes ``first`` and ``second`` renumbered into each other: what a
    framework that silently renumbered nodes would hold (for the node-check negative tests)."""
    from dataclasses import replace

    from contracts.problem import Mesh

    new_of_old = np.arange(problem.mesh.n_nodes)
    new_of_old[[first, second]] = [second, first]
    mesh = problem.mesh
    boundaries = {k: new_of_old[f] for k, f in mesh.boundaries.items()}
    return replace(problem, mesh=Mesh(mesh.points[new_of_old], new_of_old[mesh.cells],
                                      boundaries, mesh.diagonal))


def node_mismatch_rejected(adapter_name: str, monkeypatch, module, builder: str) -> None:
    """An adapter whose framework mesh has two nodes swapped raises naming one of them.

    ``module.builder(problem, ...)`` is the adapter's function that hands the Problem's
    mesh to the framework; it is patched to hand over the renumbered mesh instead.
    """
    original = getattr(module, builder)
    monkeypatch.setattr(module, builder, lambda problem, *args, **kwargs: original(
        with_nodes_swapped(problem), *args, **kwargs))
    with pytest.raises(ValueError, match=r"node order mismatch: .*Problem node [12] "):
        get_adapter(adapter_name).solve(problem_named("plate-stress"), {"solver": "direct"})


class FrameworkAdapterChecks:
    """The checks above as pytest methods: a test module subclasses this as ``Test<Name>``
    with ``adapter_name`` and the adapter's mesh builder (module, function name)."""

    adapter_name: str = ""
    mesh_module: str = ""
    mesh_builder: str = ""

    @pytest.mark.parametrize("key", KEYS)
    def test_direct_solve_equals_reference(self, key):
        direct_equals_reference(self.adapter_name, key)

    @pytest.mark.parametrize("key", KEYS)
    def test_iterative_solve_within_rtol_bound(self, key):
        iterative_within_bound(self.adapter_name, key)

    @pytest.mark.parametrize("key", PATCH_CASES)
    def test_patch_test_is_exact(self, key):
        check_patch_exact(self.adapter_name, key)

    @pytest.mark.parametrize("key", ["plate-prescribed", "box-prescribed"])
    def test_renumbered_nodes_keep_their_displacements(self, key):
        check_renumbered(self.adapter_name, key)

    def test_swapped_mesh_nodes_are_an_error_naming_the_node(self, monkeypatch):
        import importlib

        node_mismatch_rejected(self.adapter_name, monkeypatch,
                               importlib.import_module(self.mesh_module), self.mesh_builder)

    def test_isolated_run_equals_reference(self):
        isolated_equals_reference(self.adapter_name)

    @pytest.mark.parametrize("key,wrong", [("plate-stress", "strain"), ("plate-strain", "stress")])
    def test_cross_check_catches_plane_mode_confusion(self, key, wrong):
        """Negative test: the adapter forced into the wrong 2D mode is caught (> 1e-3 off)."""
        plane_mode_caught(self.adapter_name, key, wrong)

    def test_an_unconverged_iterative_solve_is_a_failed_solution(self):
        """Negative test: 3 iterations cannot reach 1e-10: status failed, the reason says so."""
        solution = get_adapter(self.adapter_name).solve(
            problem_named("plate-strain"), {"solver": "iterative", "rtol": 1e-10, "maxiter": 3})
        assert solution.status == "failed" and "did not reach rtol 1e-10" in solution.reason
        assert not solution.solver.converged and solution.solver.iterations <= 3 * CG_ATTEMPTS
