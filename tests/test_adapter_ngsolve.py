"""The NGSolve adapter against the oracle: hand-built Problems, every case, patch tests,
node order, iterative solver, isolated path (see tests/framework_checks.py)."""

from __future__ import annotations

import pytest

import framework_checks as checks

checks.skip_unless_available("ngsolve")

from adapters import ngsolve_adapter  # noqa: E402 (after the skip: nothing to test without NGSolve)


@pytest.mark.parametrize("key", checks.KEYS)
def test_direct_solve_equals_reference(key):
    checks.direct_equals_reference("ngsolve", key)


@pytest.mark.parametrize("key", checks.KEYS)
def test_iterative_solve_within_rtol_bound(key):
    checks.iterative_within_bound("ngsolve", key)


@pytest.mark.parametrize("key", checks.PATCH_CASES)
def test_patch_test_is_exact(key):
    checks.patch_exact("ngsolve", key)


@pytest.mark.parametrize("key", ["plate-prescribed", "box-prescribed"])
def test_renumbered_nodes_keep_their_displacements(key):
    checks.renumbered_keeps_displacements("ngsolve", key)


def test_swapped_mesh_nodes_are_an_error_naming_the_node(monkeypatch):
    checks.node_mismatch_rejected("ngsolve", monkeypatch, ngsolve_adapter, "netgen_mesh")


def test_isolated_run_equals_reference():
    checks.isolated_equals_reference("ngsolve")


def test_dirichlet_regions_must_match_the_problem():
    """Negative test: a space whose Dirichlet regions miss a component is rejected."""
    import numpy as np

    from adapters.assembled import Constraints

    problem = checks.problem_named("plate-strain")
    regions = ngsolve_adapter.region_names(problem)
    space = ngsolve_adapter.vector_space(problem, ngsolve_adapter.netgen_mesh(problem, regions), regions)
    dofs = np.flatnonzero(~np.array(list(space.FreeDofs()), dtype=bool))
    with pytest.raises(ValueError, match="Dirichlet dofs differ from the Problem's, first at dof"):
        ngsolve_adapter.check_free_dofs(space, Constraints(dofs[1:], np.zeros(space.ndof)))
