"""SfePy adapter against the oracle: every hand-built Problem and registered case, direct to
round-off and CG + smoothed aggregation within its rtol bound, the patch tests exact, node
and dof order checked, boundary regions checked to be the groups' facets."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from framework_contract import FrameworkContract, moved_node
from hyperelastic_contract import HyperelasticContract
from test_adapters_crosscheck import problem_named, skip_unless_available

from femcheck.adapters import get_adapter

ADAPTER = "sfepy"
skip_unless_available(ADAPTER)


class TestSfepyHyperelastic(HyperelasticContract):
    adapter = ADAPTER


class TestSfepyContract(FrameworkContract):
    adapter, module = ADAPTER, "sfepy"

    def test_an_unconverged_iterative_solve_is_a_failed_solution(self):
        """Negative test, one CG iteration per attempt: smoothed aggregation is strong
        enough that 5 restarts of 3 iterations each do reach 1e-10 on this plate (12
        iterations, 4.7e-11), so the contract's 3 is no failure here; 5 iterations are."""
        solution = get_adapter(self.adapter).solve(
            problem_named("plate-strain"), {"solver": "iterative", "rtol": 1e-10, "maxiter": 1})
        assert solution.status == "failed" and "did not reach rtol 1e-10" in solution.reason
        assert not solution.solver.converged and solution.solver.iterations <= 5


@pytest.mark.parametrize("key", ["plate-strain", "box"])
def test_node_order_mismatch_is_an_error_naming_the_node(key):
    from femcheck.adapters.sfepy_adapter import SfepyModel, dof_map

    problem = problem_named(key)
    field = SfepyModel(problem).field
    assert dof_map(field, problem).shape == (problem.mesh.n_nodes, problem.dim)
    with pytest.raises(ValueError, match=r"sfepy: node 5 is at .* expected"):
        dof_map(field, moved_node(problem, 5))


def test_a_stiffness_in_another_dof_order_is_refused():
    """Negative: K with two nodes' dofs swapped no longer annihilates a rigid rotation."""
    from femcheck.adapters.sfepy_adapter import SfepyModel, check_dof_order

    problem = problem_named("box")
    K = SfepyModel(problem).stiffness()
    check_dof_order(K, problem)  # the real K passes
    order = np.arange(problem.n_dofs)
    order[[3, 4, 5, 6, 7, 8]] = [6, 7, 8, 3, 4, 5]  # nodes 1 and 2 swapped
    with pytest.raises(ValueError, match="not the Problem's nodes"):
        check_dof_order(K[order][:, order], problem)


def test_a_group_whose_vertices_span_more_facets_is_refused():
    """Negative: a group of all but one facet of a side selects, by its vertices, the side's
    every facet: the region check must refuse it rather than load the extra facet."""
    problem = problem_named("box")
    group = next(g for g, facets in problem.mesh.boundaries.items() if len(facets) > 4)
    facets = problem.mesh.boundaries[group]
    trimmed = {**problem.mesh.boundaries, group: facets[1:]}
    traction = [replace(t, boundary=group) for t in problem.tractions] or None
    broken = replace(problem, mesh=replace(problem.mesh, boundaries=trimmed))
    if traction:
        broken = replace(broken, tractions=traction)
    from femcheck.adapters.sfepy_adapter import SfepyModel

    with pytest.raises(ValueError, match=f"boundary group {group!r} holds"):
        SfepyModel(broken).region(group)


def test_iterative_solver_reports_failure_when_it_cannot_converge():
    """Negative: CG capped at 1 iteration must say it failed, not return a wrong answer."""
    solution = get_adapter(ADAPTER).solve(problem_named("box"),
                                          {"solver": "iterative", "maxiter": 1})
    assert solution.status == "failed" and not solution.solver.converged
    assert "did not reach rtol" in solution.reason


def test_framework_versions_name_the_debian_package():
    """The cache key holds SfePy's Debian version (no pip metadata exists for it)."""
    assert get_adapter(ADAPTER).framework_versions()["python3-sfepy"].startswith("2021.4")


@pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
@pytest.mark.parametrize("dim", [2, 3])
def test_tl_stress_and_modulus_are_the_oracles_first_piola_and_tangent(law, dim):
    """The S and ℂ = 2∂S/∂C our SfePy terms hand over, pushed to the oracle's form: P = F S
    and A_iJkL = δ_ik S_JL + F_iI ℂ_IJKL F_kK (the geometric and material parts SfePy's
    dw_he_rtm assembles), at random large deformations. Independent derivations of one
    formula in double precision: 1e-12 relative to the largest entry (entries of order
    one)."""
    from femcheck.adapters.sfepy_nonlinear import stress_and_modulus
    from femcheck.reference.nonlinear import energies

    lam, mu = 1.7, 0.6
    H = 0.3 * np.random.default_rng(11).uniform(-1.0, 1.0, (7, dim, dim))
    F = np.eye(dim) + H
    S, modulus = stress_and_modulus(law, F, np.full(len(H), lam), np.full(len(H), mu))
    oracle = {"stvk": (energies.stvk_stress, energies.stvk_tangent),
              "neo_hookean": (energies.neo_hookean_stress, energies.neo_hookean_tangent)}[law]
    P = F @ S
    A = (np.einsum("ik,nJL->niJkL", np.eye(dim), S)
         + np.einsum("niI,nIJKL,nkK->niJkL", F, modulus, F))
    for obtained, expected in ((P, oracle[0](H, lam, mu)), (A, oracle[1](H, lam, mu))):
        assert np.abs(obtained - expected).max() <= 1e-12 * np.abs(expected).max()
