"""Per-dimension dispatch: element gradients, measures and stiffness for dim 1, 2, 3."""

from __future__ import annotations

import numpy as np

from contracts.problem import Material
from reference import rod, tetrahedron, triangle
from reference.material import cross_section, effective_lame


def gradients(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """∂N_i/∂x_p per element, (n_cells, dim+1, dim)."""
    dim = points.shape[1]
    if dim == 1:
        return rod.gradients(points, cells)
    if dim == 2:
        return triangle.gradients(points, cells)
    if dim == 3:
        return tetrahedron.gradients(points, cells)
    raise ValueError(f"the reference handles dim 1, 2 or 3, got points of dim {dim}")


def measures(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Unsigned element length/area/volume, (n_cells,)."""
    dim = points.shape[1]
    if dim == 1:
        return np.abs(rod.lengths(points, cells))
    if dim == 2:
        return np.abs(triangle.signed_area(points, cells))
    if dim == 3:
        return np.abs(tetrahedron.signed_volume(points, cells))
    raise ValueError(f"the reference handles dim 1, 2 or 3, got points of dim {dim}")


def connection_matrices(points: np.ndarray, cells: np.ndarray, thickness: float = 1.0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Element (J^λ, J^μ) in 2D (with thickness h) or 3D; undefined for the 1D rod."""
    dim = points.shape[1]
    if dim == 2:
        return triangle.connection_matrices(points, cells, thickness)
    if dim == 3:
        return tetrahedron.connection_matrices(points, cells)
    raise ValueError(f"J^λ and J^μ are defined in 2D and 3D only, got dim {dim}")


def element_stiffness(points: np.ndarray, cells: np.ndarray, material: Material) -> np.ndarray:
    """Element K: (EA/L)[[1,−1],[−1,1]] in 1D, λJ^λ + μJ^μ in 2D (effective λ) and 3D."""
    dim = points.shape[1]
    if dim == 1:
        return rod.element_stiffness(points, cells, material.E, cross_section(material, 1))
    lam, mu = effective_lame(material)
    J_lambda, J_mu = connection_matrices(points, cells, cross_section(material, dim))
    J_lambda *= lam  # in place: for 384k tets each batch is ~0.4 GB, avoid temporaries
    J_mu *= mu
    J_lambda += J_mu
    return J_lambda
