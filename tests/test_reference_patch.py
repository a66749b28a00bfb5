"""Patch tests: a linear displacement prescribed on the whole boundary of an irregular mesh
is reproduced exactly at the interior nodes, and every element has the same strain.

P1 contains linear fields, so the discrete solution equals the field up to rounding of a
direct solve on a well-conditioned small system: 1e-12 relative to the field's magnitude.
"""

import numpy as np
import pytest

from femcheck.contracts.problem import Dirichlet, Material, Problem
from femcheck.reference import solve
from femcheck.reference.postprocess import element_strains, voigt_strain
from femcheck.reference.samples import box_mesh, rectangle_mesh

GRADIENTS = {2: np.array([[1.0e-3, -2.0e-3], [0.5e-3, 3.0e-3]]),
             3: np.array([[1.0e-3, -2.0e-3, 0.7e-3], [0.5e-3, 3.0e-3, -1.1e-3],
                          [0.2e-3, 0.4e-3, -0.9e-3]])}
OFFSET = {2: np.array([0.01, -0.02]), 3: np.array([0.01, -0.02, 0.005])}


def patch_problem(dim: int) -> Problem:
    if dim == 2:
        mesh = rectangle_mesh(4, 3, lengths=(2.0, 1.0), jitter=0.3, seed=1)
        material = Material(E=200.0, nu=0.3, plane="stress", thickness=0.1)
    else:
        mesh = box_mesh(3, 3, 3, jitter=0.25, seed=2)
        material = Material(E=200.0, nu=0.3)
    field = OFFSET[dim] + mesh.points @ GRADIENTS[dim].T
    return Problem("patch", 0, mesh, material,
                   dirichlet=(Dirichlet("boundary", tuple(range(dim)), field),),
                   params={"field": field})


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("method", ["lagrange", "elimination"])
def test_linear_field_is_reproduced(dim, method):
    problem = patch_problem(dim)
    mesh = problem.mesh
    interior = np.setdiff1d(np.arange(mesh.n_nodes), mesh.boundary_nodes("boundary"))
    assert interior.size >= 2  # the test means something only with free interior nodes
    solution = solve(problem, dirichlet=method)
    field = problem.params["field"]
    scale = np.abs(field).max()
    assert np.abs(solution.displacement[interior] - field[interior]).max() <= 1e-12 * scale
    strains = element_strains(mesh.points, mesh.cells, solution.displacement)
    expected = voigt_strain(GRADIENTS[dim])
    strain_scale = np.abs(GRADIENTS[dim]).max()
    # strains are differences of O(1e-2) nodal values over O(0.3) edges: 1e-10 relative
    assert np.abs(strains - expected).max() <= 1e-10 * strain_scale


def test_patch_test_detects_a_perturbed_interior_node():
    """Negative: shifting one interior node's value breaks the constant-strain check."""
    problem = patch_problem(2)
    mesh = problem.mesh
    interior = np.setdiff1d(np.arange(mesh.n_nodes), mesh.boundary_nodes("boundary"))
    u = solve(problem).displacement.copy()
    u[interior[0], 0] += 1e-6
    strains = element_strains(mesh.points, mesh.cells, u)
    assert np.abs(strains - voigt_strain(GRADIENTS[2])).max() > 1e-10 * 3e-3
