"""Cell partitions for dolfinx: slabs of equal cell counts across the mesh's longest axis.

Debian's dolfinx 0.5.2 partitions with PT-SCOTCH only, through a distributed dual graph;
both took about 1.8 s of the 4.9 s of ``create_box`` at 1e6 dofs on 2 ranks. Every rank
holds the whole Problem, so each can cut by coordinates instead, with no communication:
a cell's owner is the slab the middle of its extent along the axis falls in, the cuts
being quantiles over all the Problem's cells. For the few ranks of one machine, on the
elongated domains of the cases, slabs across the longest axis have near-minimal
interfaces.

dolfinx 0.5's ``create_mesh`` asks the partitioner for each cell's owner followed by the
other ranks owning one of its facet neighbours (its ghost layer, which it builds the
topology from in every ghost mode). Only cells near a cut can have such a neighbour, so
the facets are matched there alone, on the Problem's cells, once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SlabPartition:
    """Slabs across ``axis``; a cell whose key (its lowest + highest vertex coordinate:
    the same bits whatever order its row lists the vertices in) reaches ``cuts[k]`` is in
    slab k + 1 or later. ``ghosted`` (its rows, sorted, as void keys)
    are the cells with a facet neighbour in another slab, whose ranks follow, CSR-wise."""

    axis: int
    cuts: np.ndarray  # (n_parts - 1,) ascending
    margin: float  # a cell with a neighbour across a cut has its key this close to it
    ghosted: np.ndarray  # (m,) void keys of sorted rows, ascending
    ghost_offsets: np.ndarray  # (m + 1,)
    ghost_ranks: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, cells: np.ndarray, n_parts: int) -> SlabPartition | None:
        """The partition of these cells (rows of node indices into ``points``) in
        ``n_parts`` slabs of (nearly) equal counts, or None when one would hold no cell
        (fewer distinct positions along the axis than parts)."""
        axis = int(np.argmax(points.max(axis=0) - points.min(axis=0)))
        coordinates = points[:, axis][cells]
        low, high = coordinates.min(axis=1), coordinates.max(axis=1)
        key = low + high
        positions = np.arange(1, n_parts) * len(key) // n_parts
        cuts = np.partition(key, positions)[positions] if len(positions) else np.zeros(0)
        owners = np.searchsorted(cuts, key, side="right")
        if np.bincount(owners, minlength=n_parts).min(initial=1) == 0:
            return None
        # Facet neighbours differ in one vertex: their lowest (and highest) coordinates
        # differ by at most the larger extent, their keys by twice that; the margin adds
        # the sum's round-off.
        extent = float((high - low).max(initial=0.0))
        margin = 2.0 * extent * (1.0 + 1e-9) + 1e-12 * float(np.abs(key).max(initial=0.0))
        band = np.flatnonzero(_near(key, cuts, margin))
        rows = np.sort(cells[band], axis=1)
        cell, rank = _ghosts(rows, owners[band], n_parts)
        ghosted_rows = rows[np.unique(cell)]
        counts = np.bincount(np.searchsorted(np.unique(cell), cell), minlength=len(ghosted_rows))
        keys = _void_keys(ghosted_rows)
        order = np.argsort(keys, kind="stable")
        starts = np.concatenate([[0], np.cumsum(counts)])
        ranks = np.concatenate([rank[starts[i]:starts[i + 1]] for i in order]) if len(order) \
            else np.zeros(0, dtype=np.int32)
        offsets = np.concatenate([[0], np.cumsum(counts[order])]).astype(np.int32)
        return cls(axis, cuts, margin, keys[order], offsets, ranks.astype(np.int32))

    def owners(self, points: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """The slab of each cell."""
        return np.searchsorted(self.cuts, _key(points, cells, self.axis),
                               side="right").astype(np.int32)

    def destinations(self, points: np.ndarray, cells: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(data, offsets): each cell's owner, then the other ranks owning a facet
        neighbour of it, ascending. ``cells``: any of the Problem's cells, in any order,
        their rows in any vertex order (a rank's share of them, as dolfinx hands them)."""
        key = _key(points, cells, self.axis)
        owners = np.searchsorted(self.cuts, key, side="right").astype(np.int32)
        near = np.flatnonzero(_near(key, self.cuts, self.margin))
        counts = np.ones(len(cells), dtype=np.int32)
        found_cells = np.zeros(0, dtype=np.int64)
        if len(near) and len(self.ghosted):
            keys = _void_keys(np.sort(cells[near], axis=1))
            at = np.minimum(np.searchsorted(self.ghosted, keys), len(self.ghosted) - 1)
            found = self.ghosted[at] == keys
            found_cells, at = near[found], at[found]
            counts[found_cells] += np.diff(self.ghost_offsets)[at]
        offsets = np.zeros(len(cells) + 1, dtype=np.int32)
        np.cumsum(counts, out=offsets[1:])
        data = np.empty(offsets[-1], dtype=np.int32)
        data[offsets[:-1]] = owners
        for cell, entry in zip(found_cells, at if len(found_cells) else []):
            ranks = self.ghost_ranks[self.ghost_offsets[entry]:self.ghost_offsets[entry + 1]]
            data[offsets[cell] + 1: offsets[cell + 1]] = ranks
        return data, offsets


def _key(points: np.ndarray, cells: np.ndarray, axis: int) -> np.ndarray:
    coordinates = points[:, axis][cells]
    return coordinates.min(axis=1) + coordinates.max(axis=1)


def _near(key: np.ndarray, cuts: np.ndarray, margin: float) -> np.ndarray:
    if not len(cuts):
        return np.zeros(len(key), dtype=bool)
    return np.abs(key[:, None] - cuts[None, :]).min(axis=1) <= margin


def _void_keys(rows: np.ndarray) -> np.ndarray:
    """Each row as one opaque value: equal rows give equal values, sortable."""
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    return rows.view(np.dtype((np.void, rows.itemsize * rows.shape[1]))).ravel()


def _ghosts(rows: np.ndarray, owners: np.ndarray, n_parts: int) -> tuple[np.ndarray, np.ndarray]:
    """(cell, rank) pairs, by cell then rank: rank owns a facet neighbour of the cell (a
    row of ``rows``, sorted) and is not its owner."""
    n_cells, n_vertices = rows.shape
    facets = np.concatenate([np.delete(rows, j, axis=1) for j in range(n_vertices)])
    of_cell = np.tile(np.arange(n_cells), n_vertices)
    order = np.lexsort(facets.T[::-1])
    facets, of_cell = facets[order], of_cell[order]
    shared = np.flatnonzero((facets[1:] == facets[:-1]).all(axis=1))  # interior facets
    a, b = of_cell[shared], of_cell[shared + 1]
    apart = owners[a] != owners[b]
    cell = np.concatenate([a[apart], b[apart]])
    rank = np.concatenate([owners[b[apart]], owners[a[apart]]])
    pairs = np.unique(cell.astype(np.int64) * n_parts + rank)
    return pairs // n_parts, (pairs % n_parts).astype(np.int32)
