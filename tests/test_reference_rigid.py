"""A free body's K: symmetric positive semi-definite with exactly the rigid-body kernel."""

import numpy as np
import pytest

from femcheck.contracts.problem import Material, Problem
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.reference import stiffness_matrix
from femcheck.reference.samples import box_mesh, rectangle_mesh


def free_problem(dim: int) -> Problem:
    if dim == 2:
        mesh = rectangle_mesh(3, 2, lengths=(1.5, 1.0), jitter=0.25, seed=3)
        material = Material(E=7.0, nu=0.3, plane="strain", thickness=0.4)
    else:
        mesh = box_mesh(2, 2, 1, lengths=(1.0, 1.3, 0.7), jitter=0.25, seed=4)
        material = Material(E=7.0, nu=0.3)
    return Problem("free", 0, mesh, material)


@pytest.mark.parametrize("dim, n_rigid", [(2, 3), (3, 6)])
def test_free_body_kernel_is_exactly_the_rigid_body_modes(dim, n_rigid):
    problem = free_problem(dim)
    K = stiffness_matrix(problem).toarray()
    scale = np.abs(K).max()
    assert np.abs(K - K.T).max() <= 1e-14 * scale  # assembled sums of symmetric blocks
    eigenvalues = np.linalg.eigvalsh(K)
    largest = eigenvalues[-1]
    # zero modes: rounding of a dense eigensolver is ~1e-15·λ_max, so 1e-12·λ_max is zero
    assert eigenvalues[0] > -1e-12 * largest  # positive semi-definite
    assert np.all(np.abs(eigenvalues[:n_rigid]) < 1e-12 * largest)
    # the next one is a real deformation mode: many orders of magnitude above rounding
    assert eigenvalues[n_rigid] > 1e-4 * largest
    modes = rigid_body_modes(problem.mesh.points)
    assert modes.shape == (problem.n_dofs, n_rigid)
    assert np.linalg.matrix_rank(modes) == n_rigid
    assert np.abs(K @ modes).max() <= 1e-12 * scale * np.abs(modes).max()


def test_a_non_rigid_field_is_not_in_the_kernel():
    problem = free_problem(2)
    K = stiffness_matrix(problem)
    stretch = np.column_stack([problem.mesh.points[:, 0], np.zeros(problem.mesh.n_nodes)]).ravel()
    assert np.abs(K @ stretch).max() > 1e-3 * abs(K).max()
