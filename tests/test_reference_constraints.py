"""Dirichlet conditions: Lagrange multipliers and elimination agree; reactions balance."""

import numpy as np
import pytest

from femcheck.contracts.problem import BodyForce, Dirichlet, Material, PointLoad, Problem, Traction
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference import external_force, solve
from femcheck.reference.samples import box_mesh, rectangle_mesh


def loaded_problem(dim: int) -> Problem:
    """Clamped left side, a prescribed non-zero vertical displacement on the right side,
    a traction on top, gravity and a point load: every load type at once."""
    if dim == 2:
        mesh = rectangle_mesh(5, 3, lengths=(3.0, 1.0), jitter=0.2, seed=5)
        material = Material(E=100.0, nu=0.25, plane="strain", thickness=0.5)
        traction, gravity, point = [0.0, -1.0], [0.0, -0.3], [0.4, 0.2]
    else:
        mesh = box_mesh(4, 2, 2, lengths=(3.0, 1.0, 1.0), jitter=0.2, seed=6)
        material = Material(E=100.0, nu=0.25)
        traction, gravity, point = [0.0, -1.0, 0.5], [0.0, -0.3, 0.0], [0.4, 0.2, -0.1]
    lifted = np.zeros((mesh.n_nodes, dim))
    lifted[:, 1] = 0.01 * mesh.points[:, 1] + 0.02  # non-zero, non-constant prescribed values
    return Problem("loaded", 0, mesh, material,
                   dirichlet=(Dirichlet("left", tuple(range(dim))),
                              Dirichlet("right", (1,), lifted)),
                   tractions=(Traction("top", np.array(traction)),),
                   body_forces=(BodyForce(np.array(gravity)),),
                   point_loads=(PointLoad(int(mesh.n_nodes // 2), np.array(point)),))


@pytest.mark.parametrize("dim", [2, 3])
def test_lagrange_and_elimination_agree(dim):
    problem = loaded_problem(dim)
    lagrange = solve(problem, dirichlet="lagrange")
    elimination = solve(problem, dirichlet="elimination")
    scale = np.abs(elimination.displacement).max()
    # two direct solves of equivalent well-conditioned systems: rounding only
    assert np.abs(lagrange.displacement - elimination.displacement).max() <= 1e-12 * scale
    reaction_scale = np.abs(elimination.reactions).max()
    assert np.abs(lagrange.reactions - elimination.reactions).max() <= 1e-10 * reaction_scale
    assert lagrange.strain_energy == pytest.approx(elimination.strain_energy, rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("method", ["lagrange", "elimination"])
def test_prescribed_values_hold_and_reactions_balance_the_load(dim, method):
    problem = loaded_problem(dim)
    solution = solve(problem, dirichlet=method)
    dofs, values = constrained_dofs(problem)
    u = solution.displacement.ravel()
    # elimination sets them exactly; Lagrange through the LU solve: rounding, 1e-12 of |u|
    np.testing.assert_allclose(u[dofs], values, rtol=0, atol=1e-12 * np.abs(u).max())
    load = external_force(problem).reshape(-1, dim).sum(axis=0)
    total_load = np.abs(external_force(problem)).sum()
    # Σ reactions + Σ f_ext = 0 per component (rigid translations are in K's kernel)
    np.testing.assert_allclose(solution.reactions.sum(axis=0) + load, 0.0, atol=1e-10 * total_load)
    free = np.setdiff1d(np.arange(problem.n_dofs), dofs)
    assert np.all(solution.reactions.ravel()[free] == 0.0)
    # non-zero prescribed values: uᵀKu = f·u + r·u (not 2U = W), to 1e-10 relative
    reaction_work = float(solution.reactions.ravel() @ u)
    assert 2 * solution.strain_energy == pytest.approx(solution.external_work + reaction_work,
                                                       rel=1e-10)


def test_conflicting_prescribed_values_name_the_node():
    problem = loaded_problem(2)
    corner = np.intersect1d(problem.mesh.boundary_nodes("left"), problem.mesh.boundary_nodes("top"))
    values = np.ones((problem.mesh.n_nodes, 2))
    bad = Problem("bad", 0, problem.mesh, problem.material,
                  dirichlet=(Dirichlet("left", (0, 1)), Dirichlet("top", (1,), values)))
    with pytest.raises(ValueError, match=f"node {corner[0]}, component 1"):
        constrained_dofs(bad)


def test_a_free_body_fails_with_a_clear_error():
    problem = loaded_problem(2)
    free = Problem("free", 0, problem.mesh, problem.material, tractions=problem.tractions)
    with pytest.raises(FloatingPointError, match="constrained"):
        solve(free, dirichlet="elimination")


def test_cg_with_lagrange_is_refused():
    with pytest.raises(ValueError, match="elimination"):
        solve(loaded_problem(2), dirichlet="lagrange", solver="cg+pyamg-sa")


@pytest.mark.parametrize("size", [1e-9, 1.0, 1e9])
def test_conflicting_prescribed_values_are_found_at_every_scale(size):
    # values 1 % apart conflict whether they are nanometres or kilometres
    problem = loaded_problem(2)
    shape = (problem.mesh.n_nodes, 2)
    low, high = np.full(shape, size), np.full(shape, 1.01 * size)
    bad = Problem("bad", 0, problem.mesh, problem.material,
                  dirichlet=(Dirichlet("left", (0, 1), low), Dirichlet("top", (1,), high)))
    with pytest.raises(ValueError, match="conflicting"):
        constrained_dofs(bad)
    same = Problem("same", 0, problem.mesh, problem.material,
                   dirichlet=(Dirichlet("left", (0, 1), low), Dirichlet("top", (1,), low)))
    constrained_dofs(same)  # equal values are no conflict
