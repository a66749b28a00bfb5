"""Small structured (optionally jittered) simplex meshes for testing and timing the oracle.

Not the project's case library (that is cases/): just enough geometry to build Problems
by hand in tests. Boundary groups: "left"/"right" in 1D; "left", "right", "bottom", "top"
in 2D (x = 0, x = Lx, y = 0, y = Ly); in 3D also "front"/"back" (z = 0, z = Lz); and
"boundary" (all boundary facets) in 2D/3D.
"""

from __future__ import annotations

from itertools import permutations

import numpy as np

from femcheck.contracts.geometry import boundary_facets, signed_measures
from femcheck.contracts.problem import Mesh


def _grid(shape: tuple[int, ...], lengths: tuple[float, ...]) -> np.ndarray:
    axes = [np.linspace(0.0, length, n + 1) for n, length in zip(shape, lengths)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(shape))


def _jitter(points: np.ndarray, spacing: np.ndarray, lengths: tuple[float, ...],
            amount: float, seed: int) -> np.ndarray:
    """Move interior nodes by up to amount·spacing per axis (boundary nodes stay put)."""
    if amount == 0.0:
        return points
    rng = np.random.default_rng(seed)
    interior = np.all((points > 1e-12) & (points < np.array(lengths) - 1e-12), axis=1)
    shift = rng.uniform(-amount, amount, size=points.shape) * spacing
    points = points.copy()
    points[interior] += shift[interior]
    return points


def _groups(points: np.ndarray, facets: np.ndarray, lengths: tuple[float, ...],
            names: list[tuple[str, str]]) -> dict[str, np.ndarray]:
    groups = {"boundary": facets}
    coords = points[facets]  # (n_facets, dim, dim)
    for axis, (low, high) in enumerate(names):
        groups[low] = facets[np.all(np.abs(coords[:, :, axis]) < 1e-12, axis=1)]
        groups[high] = facets[np.all(np.abs(coords[:, :, axis] - lengths[axis]) < 1e-12, axis=1)]
    return groups


def interval_mesh(n: int, length: float = 1.0) -> Mesh:
    """n equal rod elements on [0, length]; groups "left" and "right" (single nodes)."""
    points = np.linspace(0.0, length, n + 1)[:, None]
    cells = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return Mesh(points, cells, {"left": np.array([[0]]), "right": np.array([[n]])})


def rectangle_mesh(nx: int, ny: int, lengths: tuple[float, float] = (1.0, 1.0),
                   jitter: float = 0.0, seed: int = 0) -> Mesh:
    """nx×ny squares, each cut by its "right" diagonal into two counter-clockwise triangles."""
    points = _grid((nx, ny), lengths)
    node = np.arange(points.shape[0]).reshape(nx + 1, ny + 1)
    p00, p10 = node[:-1, :-1].ravel(), node[1:, :-1].ravel()
    p01, p11 = node[:-1, 1:].ravel(), node[1:, 1:].ravel()
    cells = np.concatenate([np.column_stack([p00, p10, p11]), np.column_stack([p00, p11, p01])])
    spacing = np.array(lengths) / np.array([nx, ny])
    points = _jitter(points, spacing, lengths, jitter, seed)
    groups = _groups(points, boundary_facets(cells), lengths,
                     [("left", "right"), ("bottom", "top")])
    return Mesh(points, cells, groups, diagonal="right")


def box_mesh(nx: int, ny: int, nz: int, lengths: tuple[float, float, float] = (1.0, 1.0, 1.0),
             jitter: float = 0.0, seed: int = 0) -> Mesh:
    """nx×ny×nz cubes, each cut into 6 tetrahedra around its main diagonal (Kuhn), positive
    volume."""
    points = _grid((nx, ny, nz), lengths)
    node = np.arange(points.shape[0]).reshape(nx + 1, ny + 1, nz + 1)
    origin = node[:-1, :-1, :-1].ravel()
    stride = np.array([(ny + 1) * (nz + 1), nz + 1, 1])
    tets = []
    for order in permutations(range(3)):  # the 6 monotone paths from corner 000 to 111
        path = [origin]
        for axis in order:
            path.append(path[-1] + stride[axis])
        tets.append(np.column_stack(path))
    cells = np.concatenate(tets)
    volume = signed_measures(points, cells)
    cells[volume < 0] = cells[volume < 0][:, [0, 2, 1, 3]]  # swap two nodes: positive volume
    spacing = np.array(lengths) / np.array([nx, ny, nz])
    points = _jitter(points, spacing, lengths, jitter, seed)
    volume = signed_measures(points, cells)
    if np.any(volume <= 0):
        raise ValueError(f"jitter={jitter} inverted tetrahedron {int(np.argmin(volume))}; use less")
    groups = _groups(points, boundary_facets(cells), lengths,
                     [("left", "right"), ("bottom", "top"), ("front", "back")])
    return Mesh(points, cells, groups, diagonal="kuhn")
