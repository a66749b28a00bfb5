"""Linear tetrahedra in the slides' notation (Hirai slides 44-58; FORMULATION §4).

Signed volume: slide 49 (contracts.geometry.signed_measures); shape functions and their
cofactor gradients: slides 50-51, 53. For a tetrahedron P_i P_j P_k P_l with signed volume
    V = (1/6) det[[ξ_j−ξ_i, ξ_k−ξ_i, ξ_l−ξ_i], [η…], [ζ…]],
the gradient of each shape function is the cofactor (cross-product) vector of the face
opposite its node, divided by 6V:
    ∇N_j = (x_k−x_i)×(x_l−x_i)/6V,  ∇N_k = (x_l−x_i)×(x_j−x_i)/6V,
    ∇N_l = (x_j−x_i)×(x_k−x_i)/6V,  ∇N_i = (x_l−x_j)×(x_k−x_j)/6V,
each built independently (so a test of Σ∇N = 0 means something). a, b, c are their ξ, η,
ζ components; L (slide 56), M, the 12×12 P (slide 57), J^λ and J^μ (slide 58) follow in
reference.simplex exactly as for triangles. Either orientation: V and the cofactors flip
sign together.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.geometry import signed_measures


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u × v for component-major vectors (3, n)."""
    return np.stack([u[1] * v[2] - u[2] * v[1],
                     u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])


def gradients(points: np.ndarray, cells: np.ndarray, volume: np.ndarray | None = None
              ) -> np.ndarray:
    """G[p, i, e] = ∂N_i/∂x_p, (3, 4, n_cells): G[0], G[1], G[2] are the slides' a, b, c.

    volume: the signed volumes V if already computed (contracts.geometry.signed_measures).
    """
    X = np.ascontiguousarray(points.T)[:, cells.T]  # X[p, m, e]: coordinate p of node m
    xi, xj, xk, xl = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    G = np.empty((3, 4, cells.shape[0]))
    G[:, 0] = _cross(xl - xj, xk - xj)
    G[:, 1] = _cross(xk - xi, xl - xi)
    G[:, 2] = _cross(xl - xi, xj - xi)
    G[:, 3] = _cross(xj - xi, xk - xi)
    G /= 6.0 * (signed_measures(points, cells) if volume is None else volume)
    return G


def gradient_vectors(points: np.ndarray, cells: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slides' a, b, c, each (4, n_cells): column e is element e's."""
    a, b, c = gradients(points, cells)
    return a, b, c
