"""Mesh geometry and topology on the ground floor: signed measures, edge lengths, facets.

The primitives every part needs to read a P1 simplex mesh the same way: the validator
(``contracts.validation``), the cases' mesh generators, the adapters' facet matching, the
harness. Vectorised over cells; no loop over elements.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np


def signed_measures(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Signed length (1D), area (2D) or volume (3D) of every simplex.

    Positive for increasing x (1D), counter-clockwise triangles and right-handed tetrahedra:
    the slides' Δ and V.
    """
    dim = points.shape[1]
    origin = points[cells[:, 0]]
    # one (n_cells, dim) gather per edge: contiguous columns, ~3x faster than slicing an
    # (n_cells, dim, dim) array of all edges at a million cells
    a = points[cells[:, 1]] - origin
    if dim == 1:
        return a[:, 0]
    b = points[cells[:, 2]] - origin
    if dim == 2:
        return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    c = points[cells[:, 3]] - origin  # triple product: 3x faster than det
    return (a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1])
            - a[:, 1] * (b[:, 0] * c[:, 2] - b[:, 2] * c[:, 0])
            + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])) / 6.0


def longest_edges(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Longest edge length of every simplex."""
    longest = np.zeros(cells.shape[0])
    # each coordinate of each vertex gathered once, as contiguous columns: ~1.8x faster than
    # (n_cells, dim) rows summed by einsum at two million tets (within an ulp of it: another
    # order of the same three squares)
    coordinates = [np.ascontiguousarray(points[:, axis]) for axis in range(points.shape[1])]
    vertices = [[x[nodes] for x in coordinates]
                for nodes in (np.ascontiguousarray(cells[:, k]) for k in range(cells.shape[1]))]
    for i, j in combinations(range(cells.shape[1]), 2):  # ≤ 6 edges per simplex
        squared = np.zeros(cells.shape[0])
        for a, b in zip(vertices[i], vertices[j]):
            difference = b - a
            squared += difference * difference
        np.maximum(longest, squared, out=longest)
    return np.sqrt(longest)


def cell_facets(cells: np.ndarray) -> np.ndarray:
    """All facets of all cells, nodes sorted within each facet: (n_cells·(d+1), d).

    Facet k of cell c is row c·(d+1) + k and omits the cell's k-th node.
    """
    n_vertices = cells.shape[1]
    facets = np.stack([np.delete(cells, k, axis=1) for k in range(n_vertices)], axis=1)
    return np.sort(facets.reshape(-1, n_vertices - 1), axis=1)


def facet_keys(facets: np.ndarray, n_nodes: int) -> np.ndarray:
    """One hashable scalar per facet (node order ignored), for np.unique / np.isin."""
    facets = np.sort(np.asarray(facets, dtype=np.int64), axis=1)
    width = facets.shape[1]
    if float(n_nodes) ** width < 2.0**62:
        keys = np.zeros(facets.shape[0], dtype=np.int64)
        for column in range(width):
            keys = keys * n_nodes + facets[:, column]
        return keys
    # Too many nodes to pack into an int64: compare the raw bytes of each row.
    facets = np.ascontiguousarray(facets)
    return facets.view(np.dtype((np.void, facets.itemsize * width))).ravel()


def cell_facet_keys(cells: np.ndarray, n_nodes: int) -> np.ndarray:
    """``facet_keys(cell_facets(cells), n_nodes)`` without building the facets: row
    c·(d+1) + k is the key of the facet omitting vertex k of cell c.

    Each facet's nodes are ordered by minimum and maximum of its columns instead of a row
    sort of an (n_cells·(d+1), d) array: ~4x faster at two million tetrahedra, the same keys.
    """
    n_vertices = cells.shape[1]
    width = n_vertices - 1
    if width == 0 or float(n_nodes) ** width >= 2.0**62:  # not packable: raw bytes, as facet_keys
        return facet_keys(cell_facets(cells), n_nodes)
    columns = [np.ascontiguousarray(cells[:, k], dtype=np.int64) for k in range(n_vertices)]
    keys = np.empty((len(cells), n_vertices), dtype=np.int64)
    for k in range(n_vertices):
        others = columns[:k] + columns[k + 1:]
        if width == 1:
            keys[:, k] = others[0]
            continue
        low, high = np.minimum(others[0], others[1]), np.maximum(others[0], others[1])
        if width == 2:
            keys[:, k] = low * n_nodes + high
            continue
        third = others[2]
        middle = np.clip(third, low, high)  # the median of the three
        keys[:, k] = (np.minimum(low, third) * n_nodes + middle) * n_nodes + np.maximum(high, third)
    return keys.ravel()


def cell_facet(cells: np.ndarray, row: int) -> np.ndarray:
    """The sorted nodes of row ``row`` of ``cell_facets(cells)`` (for messages)."""
    cell, omitted = divmod(int(row), cells.shape[1])
    return np.sort(np.delete(cells[cell], omitted))


def boundary_facets(cells: np.ndarray, n_nodes: int | None = None) -> np.ndarray:
    """Facets belonging to exactly one cell (sorted node indices), in cell order."""
    if n_nodes is None:
        n_nodes = int(cells.max()) + 1
    facets = cell_facets(cells)
    _, first, counts = np.unique(
        facet_keys(facets, n_nodes), return_index=True, return_counts=True
    )
    return facets[np.sort(first[counts == 1])]



def facet_sides(cells: np.ndarray) -> np.ndarray:
    """For a positively oriented cell, the side of facet k (its nodes sorted) on which the
    omitted vertex k lies, as the parity (0/1) of the permutation taking the cell's vertex
    order to (sorted facet, vertex k): (n_cells, d+1), no geometry needed.

    The simplex (sorted facet, vertex k) has the cell's own vertices, so its signed measure
    is the cell's times the sign of that permutation. Sorting the other vertices takes as
    many swaps as their inversions; moving vertex k to the end takes d − k more.
    """
    n_vertices = cells.shape[1]
    # inverted[i, j] (i < j): cell[i] > cell[j], one comparison per vertex pair
    inverted = {(i, j): (cells[:, i] > cells[:, j]).astype(np.int8)
                for i, j in combinations(range(n_vertices), 2)}
    inversions = sum(inverted.values())
    # inversions involving vertex k: a later vertex smaller than it, an earlier one larger
    with_k = np.stack([sum(flag for pair, flag in inverted.items() if k in pair)
                       for k in range(n_vertices)], axis=1)
    moves = (n_vertices - 1 - np.arange(n_vertices)).astype(np.int8)
    return (inversions[:, None] - with_k + moves) % 2


def max_edge_length(points: np.ndarray, cells: np.ndarray) -> float:
    """The mesh size h: the largest edge length over all simplices."""
    return float(longest_edges(points, cells).max())


__all__ = ["boundary_facets", "cell_facet", "cell_facet_keys", "cell_facets", "facet_keys",
           "facet_sides", "longest_edges", "max_edge_length", "signed_measures"]
