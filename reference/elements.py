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


#: Cells per block of ``gradients_and_measures``: the formulas' temporaries (a dozen arrays
#: of this many values) stay in the cache and are reused, instead of ~200 MB of them
#: at 4e5 tetrahedra, which a fresh process pays to fault in (about half of the time there).
CHUNK_CELLS = 16_384


def gradients_and_measures(points: np.ndarray, cells: np.ndarray,
                           out: tuple[np.ndarray, np.ndarray] | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
    """(G, unsigned measures) with the signed measures computed once for both.

    Computed CHUNK_CELLS cells at a time: every element is computed on its own, so the
    values are those of one call on all cells, bit for bit. ``out``: arrays of those shapes
    to write them into (a caller filling its own arrays slice by slice, without copies).
    """
    module = _module(points)
    n_cells = cells.shape[0]
    G, measure = out if out is not None else (
        np.empty((points.shape[1], cells.shape[1], n_cells)), np.empty(n_cells))
    for start in range(0, max(n_cells, 1), CHUNK_CELLS):
        chunk = slice(start, start + CHUNK_CELLS)
        signed = signed_measures(points, cells[chunk])
        G[..., chunk] = module.gradients(points, cells[chunk], signed)
        np.abs(signed, out=measure[chunk])
    return G, measure
