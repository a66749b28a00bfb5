"""Rigid-body modes on the ground floor: the motions that cost no strain energy.

One home for the translations and infinitesimal rotations used by the validator (are any
left free by the Dirichlet conditions?), the oracle and the adapters (AMG near-null
spaces) and the diagnosis (is a difference a rigid motion?).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

AXES = "xyz"


def rigid_body_mode_names(dim: int) -> list[str]:
    """Names of the rigid-body modes, in the column order of ``rigid_body_modes``."""
    translations = [f"translation in {AXES[i]}" for i in range(dim)]
    rotations = {1: [], 2: ["rotation about z"],
                 3: ["rotation about x", "rotation about y", "rotation about z"]}[dim]
    return translations + rotations


def rigid_body_modes(points: np.ndarray, centre: np.ndarray | None = None) -> np.ndarray:
    """Node-major rigid-body modes (n_nodes·dim, 1 | 3 | 6), dofs [u0, v0, (w0), u1, …].

    Columns: translations along each axis, then infinitesimal rotations ω × (x − centre)
    about z (2D) or about x, y, z (3D). They span the kernel of a free body's stiffness
    and its near-null space for smoothed aggregation (pyamg, PETSc's GAMG). Rotations
    are about ``centre`` (default: the points' mean, which keeps the columns well
    conditioned); under MPI every rank must pass the same one.
    """
    n, dim = points.shape
    if dim not in (1, 2, 3):
        raise ValueError(f"rigid-body modes need dim 1, 2 or 3, got {dim}")
    x = points - (points.mean(axis=0) if centre is None else np.asarray(centre, dtype=float))
    modes = np.zeros((n, dim, {1: 1, 2: 3, 3: 6}[dim]))
    modes[:, np.arange(dim), np.arange(dim)] = 1.0
    if dim == 2:
        modes[:, 0, 2], modes[:, 1, 2] = -x[:, 1], x[:, 0]
    elif dim == 3:
        for axis in range(3):  # ω = e_axis: (e_axis × x)_b = x_a for the cyclic (axis, a, b)
            a, b = (axis + 1) % 3, (axis + 2) % 3
            modes[:, b, 3 + axis], modes[:, a, 3 + axis] = x[:, a], -x[:, b]
    return modes.reshape(n * dim, modes.shape[2])


def node_components(cells: np.ndarray, n_nodes: int) -> np.ndarray:
    """The connected-component label of every node (0, 1, …, numbered by lowest node).

    The graph has the nodes and the cells as its vertices, each cell joined to its nodes:
    its rows are the cells' node lists as they stand (a CSR matrix without any sort), ~1.6x
    faster than a node-to-node graph at two million tetrahedra; the labels are the same,
    every component holding a node (the lowest-numbered vertex of each) as it did there.
    """
    n_cells, n_vertices = cells.shape
    indptr = np.concatenate([np.zeros(n_nodes, dtype=np.int64),
                             np.arange(0, n_cells * n_vertices + 1, n_vertices)])
    graph = sp.csr_matrix((np.ones(n_cells * n_vertices, dtype=np.int8),
                           np.asarray(cells, dtype=np.int64).ravel(), indptr),
                          shape=(n_nodes + n_cells, n_nodes + n_cells))
    return connected_components(graph, directed=False)[1][:n_nodes]


def free_rigid_body_motions(points: np.ndarray, cells: np.ndarray, nodes: np.ndarray,
                            components: np.ndarray, rtol: float = 1e-10
                            ) -> tuple[np.ndarray, dict[int, list[str]]]:
    """Rigid-body motions left free by constraining ``components`` at ``nodes``.

    Returns the connected-component label of every node and, for each mesh component with
    a free motion, words naming the free motions ("translation in y", "rotation about z").
    For each component, the rigid-body modes (centred on its constrained nodes and scaled
    by its size, so that every column is O(1) and a free rotation is a pure rotation about
    that centre) restricted to the constrained dofs must have full column rank. The rank
    test uses the eigenvalues of the small Gram matrix RᵀR (n_modes × n_modes per
    component, accumulated with bincount, so it is linear in the number of constrained
    dofs): an eigenvalue below rtol × the largest (a singular value below √rtol × the
    largest) is a free motion.
    """
    n_nodes, dim = points.shape
    component = node_components(cells, n_nodes)
    n_components = int(component.max()) + 1
    nodes = np.asarray(nodes, dtype=np.int64)
    row_component = component[nodes]

    def per_component_sum(labels: np.ndarray, values: np.ndarray) -> np.ndarray:
        return np.stack([np.bincount(labels, weights=values[:, i], minlength=n_components)
                         for i in range(values.shape[1])], axis=1)

    counts = np.bincount(row_component, minlength=n_components).astype(float)
    centre = per_component_sum(component, points) / np.bincount(component)[:, None]
    has = counts > 0
    if has.any():
        centre[has] = per_component_sum(row_component, points[nodes])[has] / counts[has, None]
    low = np.full((n_components, dim), np.inf)
    high = np.full((n_components, dim), -np.inf)
    np.minimum.at(low, component, points)
    np.maximum.at(high, component, points)
    size = np.maximum(np.linalg.norm(high - low, axis=1), np.finfo(float).tiny)

    relative = (points[nodes] - centre[row_component]) / size[row_component, None]
    n_modes = len(rigid_body_mode_names(dim))  # explicit: no constrained dof leaves 0 rows
    modes = rigid_body_modes(relative, centre=np.zeros(dim)).reshape(len(nodes), dim, n_modes)
    rows = modes[np.arange(len(nodes)), components, :]  # (n_rows, n_modes)
    gram = np.zeros((n_components, n_modes, n_modes))
    for a in range(n_modes):
        for b in range(a, n_modes):
            gram[:, a, b] = gram[:, b, a] = np.bincount(
                row_component, weights=rows[:, a] * rows[:, b], minlength=n_components)
    eigenvalues, eigenvectors = np.linalg.eigh(gram)
    largest = eigenvalues[:, -1:]
    # With no constrained dof in a component its largest eigenvalue is 0: all modes free.
    free = (eigenvalues <= rtol * np.maximum(largest, 0.0)) | (largest <= 0.0)
    names = rigid_body_mode_names(dim)
    motions = {int(c): describe_motions(eigenvectors[c][:, free[c]], names)
               for c in np.flatnonzero(free.any(axis=1))}
    return component, motions



def describe_motions(null_space: np.ndarray, names: list[str], tol: float = 1e-6) -> list[str]:
    """Words for the motions spanned by ``null_space`` (n_modes, k orthonormal columns).

    Modes lying entirely in the null space are named ("translation in y"); the rest of the
    null space is described per basis vector: a translation along or rotation about a
    direction, or a combination of modes with its coefficients.
    """
    projection = null_space @ null_space.T
    pure = [j for j in range(len(names)) if projection[j, j] > 1.0 - tol]
    words = [names[j] for j in pure]
    if null_space.shape[1] == len(pure):
        return words
    rest = projection.copy()  # the part of the null space orthogonal to the pure modes
    rest[pure, :] = 0.0
    rest[:, pure] = 0.0
    values, vectors = np.linalg.eigh(rest)
    dim = sum(name.startswith("translation") for name in names)
    for vector in vectors[:, values > 0.5].T:
        translation, rotation = vector[:dim], vector[dim:]
        if dim == 3 and np.linalg.norm(translation) < tol:
            axis = rotation / np.abs(rotation).max()
            words.append(f"rotation about the axis ({', '.join(f'{a:.2g}' for a in axis)})")
        elif np.linalg.norm(rotation) < tol:
            direction = translation / np.abs(translation).max()
            words.append(f"translation along ({', '.join(f'{a:.2g}' for a in direction)})")
        else:
            vector = vector / np.abs(vector).max()
            words.append("a combination " + " ".join(
                f"{v:+.2g}·({names[j]})" for j, v in enumerate(vector) if abs(v) > 1e-3))
    return words


__all__ = ["describe_motions", "free_rigid_body_motions", "node_components",
           "rigid_body_mode_names", "rigid_body_modes"]
