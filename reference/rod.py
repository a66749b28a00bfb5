"""The 1D elastic rod (ETH "elastic rod"; FEM overview tapered bar; FORMULATION §7).

A Problem of dim 1 has points (n, 1) and cells (n−1, 2). Element i of length L_i has
strain ε_i = (u_{i+1} − u_i)/L_i, energy ½ E ε_i² A L_i and stiffness
(EA/L_i)[[1, −1], [−1, 1]]. A may vary per element (a stepped approximation of a
tapered bar, whose exact elongation is then Σ P L_i/(E A_i)).
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.geometry import signed_measures


def gradients(points: np.ndarray, cells: np.ndarray, length: np.ndarray | None = None
              ) -> np.ndarray:
    """G[0, i, e] = dN_i/dx = [−1/L_e, 1/L_e], (1, 2, n_cells), L_e the signed length."""
    inverse = 1.0 / (signed_measures(points, cells) if length is None else length)
    return np.stack([-inverse, inverse])[None]


def axial_stiffness(points: np.ndarray, cells: np.ndarray, E: float,
                    area: float | np.ndarray) -> np.ndarray:
    """EA/L_i per element, (n_cells,): the factor of (EA/L_i)[[1, −1], [−1, 1]]."""
    area = np.broadcast_to(np.asarray(area, dtype=float), (cells.shape[0],))
    return E * area / np.abs(signed_measures(points, cells))


def element_stiffness(points: np.ndarray, cells: np.ndarray, E: float,
                      area: float | np.ndarray) -> np.ndarray:
    """(E A / L_i)[[1, −1], [−1, 1]] per element, (n_cells, 2, 2)."""
    factor = axial_stiffness(points, cells, E, area)
    return factor[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])
