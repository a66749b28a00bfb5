"""Simplex quadrature of any degree by collapsed (Duffy) Gauss-Jacobi products.

The unit simplex {x_i ≥ 0, Σx_i ≤ 1} is the image of the unit cube under
x = s, y = t(1−s), z = w(1−s)(1−t), with Jacobian (1−s)^{d−1}(1−t)^{d−2}. Gauss-Jacobi
rules with those weights in s and t and Gauss-Legendre in the last variable integrate
every polynomial of degree ≤ 2n−1 exactly with n points per direction, with positive
weights (Stroud's conical product rules). Rules are returned as barycentric coordinates
and weights that sum to 1 (multiply by the element measure).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.special import roots_jacobi


def _gauss_jacobi_01(n: int, alpha: int) -> tuple[np.ndarray, np.ndarray]:
    """Points/weights on [0, 1] for ∫ g(s)(1−s)^alpha ds."""
    x, w = roots_jacobi(n, alpha, 0.0)
    return (1.0 + x) / 2.0, w / 2.0 ** (alpha + 1)


@lru_cache(maxsize=None)
def simplex_rule(dim: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """(barycentric (q, dim+1), weights (q,)) exact for polynomials of ``degree`` on a
    dim-simplex."""
    n = max(1, (degree + 2) // 2)  # 2n − 1 ≥ degree
    rules = [_gauss_jacobi_01(n, dim - 1 - axis) for axis in range(dim)]
    grids = np.meshgrid(*[r[0] for r in rules], indexing="ij")
    weights = np.prod(np.meshgrid(*[r[1] for r in rules], indexing="ij"), axis=0).ravel()
    collapsed = [g.ravel() for g in grids]
    coords, remaining = [], np.ones_like(collapsed[0])
    for c in collapsed:  # x = s, y = t(1−s), z = w(1−s)(1−t)
        coords.append(c * remaining)
        remaining = remaining * (1.0 - c)
    x = np.stack(coords, axis=1)
    barycentric = np.column_stack([1.0 - x.sum(axis=1), x])
    weights = weights / weights.sum()  # the raw sum is the unit simplex volume 1/d!
    return barycentric, weights
