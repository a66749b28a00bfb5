"""The 1D rod (ETH elastic rod, FEM-overview tapered bar): element stiffness (EA/L)[[1,−1],[−1,1]].

Nodal values of 1D P1 solutions are exact for these loads (the Green's function is in the
P1 space), so every check is to direct-solve rounding, 1e-12 relative.
"""

import numpy as np
import pytest

from femcheck.contracts.problem import BodyForce, Dirichlet, Material, PointLoad, Problem, Traction
from femcheck.reference import solve, stiffness_matrix
from femcheck.reference.assembly import assemble, element_dofs
from femcheck.reference.constraints import elimination_system
from femcheck.reference.linear_solvers import direct_solve
from femcheck.reference.rod import element_stiffness
from femcheck.reference.samples import interval_mesh

E, AREA, LENGTH, LOAD = 3.0, 0.4, 2.0, 0.9


def bar(n: int = 5, **loads) -> Problem:
    return Problem("bar", 0, interval_mesh(n, LENGTH), Material(E=E, nu=0.0, thickness=AREA),
                   dirichlet=(Dirichlet("left", (0,)),), **loads)


def test_uniform_bar_elongation_is_PL_over_EA():
    end = bar(point_loads=(PointLoad(5, np.array([LOAD])),))
    u = solve(end).displacement[:, 0]
    x = end.mesh.points[:, 0]
    np.testing.assert_allclose(u, LOAD * x / (E * AREA), rtol=1e-12, atol=1e-15)
    assert u[-1] == pytest.approx(LOAD * LENGTH / (E * AREA), rel=1e-12)


def test_end_traction_is_a_point_force_times_area():
    traction = bar(tractions=(Traction("right", np.array([LOAD / AREA])),))
    u = solve(traction).displacement[:, 0]
    assert u[-1] == pytest.approx(LOAD * LENGTH / (E * AREA), rel=1e-12)


def test_self_weight_nodal_values_are_exact():
    """f per unit volume: u(x) = f(Lx − x²/2)/E, independent of A; reaction −f·A·L."""
    f = 0.7
    solution = solve(bar(7, body_forces=(BodyForce(np.array([f])),)))
    points = interval_mesh(7, LENGTH).points[:, 0]
    exact = f * (LENGTH * points - points**2 / 2) / E
    np.testing.assert_allclose(solution.displacement[:, 0], exact, rtol=1e-12, atol=1e-15)
    assert solution.reactions[0, 0] == pytest.approx(-f * AREA * LENGTH, rel=1e-12)


def test_stepped_bar_elongation_is_the_sum_over_steps():
    """A tapered bar A(x) = A0(1 − x/2L) approximated by steps with midpoint areas: exact
    elongation Σ P L_i/(E A_i), converging to ∫ P/(E A(x)) dx = (2PL/(EA0)) ln 2 at rate 2."""
    errors = []
    for n in (4, 8, 16):
        mesh = interval_mesh(n, LENGTH)
        midpoints = mesh.points[:-1, 0] + LENGTH / (2 * n)
        areas = AREA * (1 - midpoints / (2 * LENGTH))
        K = assemble(element_stiffness(mesh.points, mesh.cells, E, areas),
                     element_dofs(mesh.cells, 1), n + 1)
        f = np.zeros(n + 1)
        f[-1] = LOAD
        K_mod, rhs = elimination_system(K, f, np.array([0]), np.array([0.0]))
        u, _ = direct_solve(K_mod, rhs)
        stepped = np.sum(LOAD * (LENGTH / n) / (E * areas))
        assert u[-1] == pytest.approx(stepped, rel=1e-12)
        errors.append(abs(u[-1] - 2 * LOAD * LENGTH / (E * AREA) * np.log(2)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((rates > 1.9) & (rates < 2.1))  # midpoint rule: second order


def test_free_rod_has_exactly_one_zero_eigenvalue():
    K = stiffness_matrix(bar(6)).toarray()
    eigenvalues = np.linalg.eigvalsh(K)
    assert abs(eigenvalues[0]) < 1e-12 * eigenvalues[-1]  # rounding of eigvalsh
    assert eigenvalues[1] > 1e-3 * eigenvalues[-1]
    np.testing.assert_allclose(K @ np.ones(7), 0.0, atol=1e-14 * eigenvalues[-1])
