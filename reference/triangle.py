"""Linear triangles in the slides' notation (Hirai slides 10-22; FORMULATION §2).

For a triangle P_i P_j P_k (counter-clockwise) with coordinates (ξ, η) and signed area Δ
(slide 12; contracts.geometry.signed_measures):
    a = (1/2Δ)[η_j−η_k, η_k−η_i, η_i−η_j]ᵀ,  b = (1/2Δ)[ξ_k−ξ_j, ξ_i−ξ_k, ξ_j−ξ_i]ᵀ
(a = ∂N/∂ξ and b = ∂N/∂η of N_{i,j,k}, N_{j,k,i}, N_{k,i,j}). L, M, J^λ, J^μ follow from
a, b and h|Δ| in reference.simplex. The formulas hold for either orientation: Δ changes
sign with it, so the gradients do not.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.geometry import signed_measures


def gradient_vectors(points: np.ndarray, cells: np.ndarray, delta: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The slides' a and b (slides 14, 16), each (3, n_cells): column e is element e's.

    delta: the signed areas Δ if already computed (contracts.geometry.signed_measures).
    """
    xi, eta = points[cells.T, 0], points[cells.T, 1]  # (3, n_cells): rows i, j, k
    two_delta = 2.0 * (signed_measures(points, cells) if delta is None else delta)
    i, j, k = 0, 1, 2
    a = np.stack([eta[j] - eta[k], eta[k] - eta[i], eta[i] - eta[j]])
    b = np.stack([xi[k] - xi[j], xi[i] - xi[k], xi[j] - xi[i]])
    a /= two_delta
    b /= two_delta
    return a, b


def gradients(points: np.ndarray, cells: np.ndarray, delta: np.ndarray | None = None
              ) -> np.ndarray:
    """G[p, i, e] = ∂N_i/∂x_p, (2, 3, n_cells): [a, b]."""
    return np.stack(gradient_vectors(points, cells, delta))
