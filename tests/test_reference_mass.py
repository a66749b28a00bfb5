"""Consistent and lumped mass: totals equal ρ·h·area (ρ·volume in 3D) and the consistent
matrix applied to a constant unit field gives the lumped diagonal."""

import numpy as np
import pytest

from femcheck.contracts.problem import Material, Problem
from femcheck.reference import mass_matrix
from femcheck.reference.samples import box_mesh, interval_mesh, rectangle_mesh

RHO, H = 2.5, 0.3


def problems():
    yield (Problem("rod", 0, interval_mesh(7, 2.0),
                   Material(E=1.0, nu=0.0, thickness=H, rho=RHO)), 2.0 * H)
    yield (Problem("rect", 0, rectangle_mesh(4, 3, (2.0, 1.5), jitter=0.3, seed=8),
                   Material(E=1.0, nu=0.3, plane="stress", thickness=H, rho=RHO)), 3.0 * H)
    yield (Problem("box", 0, box_mesh(2, 3, 2, (1.0, 1.5, 0.5), jitter=0.25, seed=9),
                   Material(E=1.0, nu=0.3, rho=RHO)), 0.75)


@pytest.mark.parametrize("problem, volume", list(problems()), ids=["1d", "2d", "3d"])
def test_total_mass_and_lumping(problem, volume):
    dim = problem.dim
    consistent = mass_matrix(problem)
    lumped = mass_matrix(problem, lumped=True)
    for component in range(dim):  # each displacement component carries the whole mass
        unit = np.zeros((problem.mesh.n_nodes, dim))
        unit[:, component] = 1.0
        unit = unit.ravel()
        # sums of O(1) positive terms: rounding only, 1e-13 relative
        assert unit @ consistent @ unit == pytest.approx(RHO * volume, rel=1e-13)
        assert unit @ lumped @ unit == pytest.approx(RHO * volume, rel=1e-13)
        np.testing.assert_allclose(consistent @ unit, lumped @ unit, rtol=1e-13, atol=0)
    # duplicate entries are summed in different orders for (i, j) and (j, i): rounding only
    assert abs(consistent - consistent.T).max() <= 1e-15 * abs(consistent).max()
    assert np.linalg.eigvalsh(consistent.toarray())[0] > 0  # consistent mass is SPD


def test_triangle_element_mass_matches_the_slides():
    """ρh|Δ|/12 [[2I, I, I], [I, 2I, I], [I, I, 2I]] for one triangle of area 1/2."""
    from femcheck.contracts.problem import Mesh

    mesh = Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([[0, 1, 2]]))
    problem = Problem("one", 0, mesh, Material(E=1.0, nu=0.3, plane="strain", thickness=H, rho=RHO))
    expected = RHO * H * 0.5 / 12 * np.kron(np.ones((3, 3)) + np.eye(3), np.eye(2))
    np.testing.assert_allclose(mass_matrix(problem).toarray(), expected, rtol=1e-15, atol=0)
