"""The slides' worked example (FORMULATION §2, Hirai slides 23-37), built by hand.

Nodes P0..P5 on a 2×1 rectangle, triangles T0..T3, thickness h = 2, edge P0P3 on a wall,
a uniform pressure p on edge P2P5. All numbers here are exact in binary floating point
except where a tolerance is stated.
"""

import numpy as np
import pytest
from slide_element_matrices import connection_matrices

from femcheck.contracts.geometry import signed_measures
from femcheck.contracts.problem import Dirichlet, Material, Mesh, Problem, Traction
from femcheck.reference import external_force, partial_connection_matrices, solve, stiffness_matrix
from femcheck.reference.material import effective_lame
from femcheck.reference.triangle import gradient_vectors

POINTS = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 1.0]])
CELLS = np.array([[0, 1, 3], [1, 4, 3], [1, 2, 4], [2, 5, 4]])  # T0..T3
H = 2.0
PRESSURE = np.array([0.3, -0.7])


def worked_example(plane="stress") -> Problem:
    mesh = Mesh(POINTS, CELLS, {"wall": np.array([[0, 3]]), "loaded": np.array([[2, 5]])})
    return Problem("worked_example", 0, mesh, Material(E=10.0, nu=0.3, plane=plane, thickness=H),
                   dirichlet=(Dirichlet("wall", (0, 1)),),
                   tractions=(Traction("loaded", PRESSURE),))


def slide_P() -> np.ndarray:
    """γ = [u_i, u_j, u_k, v_i, v_j, v_k] = P [u_i, v_i, u_j, v_j, u_k, v_k], written out."""
    P = np.zeros((6, 6))
    for row, col in enumerate([0, 2, 4, 1, 3, 5]):
        P[row, col] = 1.0
    return P


def test_gradient_vectors_match_the_slides():
    a, b = (vector.T for vector in gradient_vectors(POINTS, CELLS))  # a[e]: element e's
    # exact small integers over 2Δ = 1: compare exactly (abs 1e-15 only for rounding safety)
    np.testing.assert_allclose(a[0], [-1, 1, 0], atol=1e-15)
    np.testing.assert_allclose(b[0], [-1, 0, 1], atol=1e-15)
    np.testing.assert_allclose(a[1], [0, 1, -1], atol=1e-15)
    np.testing.assert_allclose(b[1], [-1, 1, 0], atol=1e-15)
    np.testing.assert_allclose(a[2], a[0], atol=1e-15)
    np.testing.assert_allclose(b[3], b[1], atol=1e-15)
    np.testing.assert_allclose(a.sum(axis=1), 0.0, atol=1e-15)  # Σ∂N/∂ξ = 0 pins the signs
    np.testing.assert_allclose(b.sum(axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(signed_measures(POINTS, CELLS), 0.5, atol=1e-15)


def test_signed_area_is_negative_for_a_clockwise_loop():
    assert signed_measures(POINTS, CELLS[:, [0, 2, 1]])[0] == pytest.approx(-0.5, abs=1e-15)


def test_element_matrices_follow_the_slide_formulas():
    a, b = (vector.T for vector in gradient_vectors(POINTS, CELLS))
    J_lambda, J_mu = connection_matrices(POINTS, CELLS, thickness=H)
    P = slide_P()
    for e in range(4):  # four hand-written element checks, not assembly
        w = H * 0.5
        L_aa, L_ab = np.outer(a[e], a[e]) * w, np.outer(a[e], b[e]) * w
        L_ba, L_bb = np.outer(b[e], a[e]) * w, np.outer(b[e], b[e]) * w
        L = np.block([[L_aa, L_ab], [L_ba, L_bb]])
        M = np.block([[2 * L_aa + L_bb, L_ba], [L_ab, 2 * L_bb + L_aa]])
        # same arithmetic on dyadic numbers: agreement to rounding (1e-14 absolute, entries ~1)
        np.testing.assert_allclose(J_lambda[e], P.T @ L @ P, atol=1e-14)
        np.testing.assert_allclose(J_mu[e], P.T @ M @ P, atol=1e-14)
        np.testing.assert_allclose(J_lambda[e], J_lambda[e].T, atol=1e-15)
        np.testing.assert_allclose(J_mu[e], J_mu[e].T, atol=1e-15)
    np.testing.assert_allclose(J_lambda[2], J_lambda[0], atol=1e-15)  # T2 repeats T0
    np.testing.assert_allclose(J_mu[3], J_mu[1], atol=1e-15)  # T3 repeats T1


def test_global_stiffness_is_lambda_J_lambda_plus_mu_J_mu():
    problem = worked_example()
    J_lambda, J_mu = partial_connection_matrices(problem)
    lam, mu = effective_lame(problem.material)
    K = stiffness_matrix(problem)
    assert K.shape == (12, 12)
    # the same sums in a different order: rounding only (1e-13 relative to the largest entry)
    scale = abs(K).max()
    assert abs(K - (lam * J_lambda + mu * J_mu)).max() <= 1e-13 * scale
    assert abs(K - K.T).max() <= 1e-14 * scale


def test_pressure_on_P2P5_gives_half_edge_times_h_per_node():
    f = external_force(worked_example()).reshape(6, 2)
    edge = np.linalg.norm(POINTS[5] - POINTS[2])
    expected = np.zeros((6, 2))
    expected[[2, 5]] = edge * H / 2 * PRESSURE
    np.testing.assert_allclose(f, expected, atol=1e-15)  # exact: one product per entry


def test_worked_example_solves_and_reactions_hold_the_wall():
    solution = solve(worked_example())
    u = solution.displacement
    # Lagrange multipliers enforce u = 0 through the LU solve: zero up to rounding (1e-14 of |u|)
    assert np.abs(u[[0, 3]]).max() <= 1e-14 * np.abs(u).max()
    load = external_force(worked_example()).reshape(6, 2).sum(axis=0)
    # static equilibrium of a direct solve: rounding only (1e-12 relative to the load)
    np.testing.assert_allclose(solution.reactions.sum(axis=0), -load,
                               atol=1e-12 * np.abs(load).max())
    # the load is mostly downward (p_η < 0): the free end deflects down and, bending like a
    # cantilever, the top fibre (P5) stretches more than the bottom one (P2)
    assert u[2, 1] < 0 and u[5, 1] < 0
    assert u[5, 0] > u[2, 0]
    # Clapeyron with zero prescribed values: f·u = 2U (direct solve, 1e-12 relative)
    assert solution.external_work == pytest.approx(2 * solution.strain_energy, rel=1e-12)
