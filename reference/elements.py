"""Per-dimension dispatch: shape-function gradients and element measures for dim 1, 2, 3."""

from __future__ import annotations

import numpy as np

from femcheck.contracts.geometry import signed_measures
from femcheck.reference import rod, tetrahedron, triangle

_MODULES = {1: rod, 2: triangle, 3: tetrahedron}


def _module(points: np.ndarray):
    dim = points.shape[1]
    if dim not in _MODULES:
        raise ValueError(f"the reference handles dim 1, 2 or 3, got points of dim {dim}")
    return _MODULES[dim]


def gradients(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """G[p, i, e] = ∂N_i/∂x_p per element, (dim, dim+1, n_cells)."""
    return _module(points).gradients(points, cells)


def measures(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Unsigned element length/area/volume, (n_cells,)."""
    _module(points)
    return np.abs(signed_measures(points, cells))


def gradients_and_measures(points: np.ndarray, cells: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """(G, unsigned measures) with the signed measures computed once for both."""
    signed = signed_measures(points, cells)
    return _module(points).gradients(points, cells, signed), np.abs(signed)
