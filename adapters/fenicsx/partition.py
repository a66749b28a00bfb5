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

from femcheck.contracts.geometry import cell_facet_keys, facet_keys


@dataclass(frozen=True)
class SlabPartition:
    """Slabs across ``axis``; a cell whose key (its lowest + highest vertex coordinate:
    the same bits whatever order its row lists the vertices in) reaches ``cuts[k]`` is in
    slab k + 1 or later. ``ghosted`` (their ``facet_keys``, node order ignored) are the
    cells with a facet neighbour in another slab, whose ranks follow, CSR-wise."""

    axis: int
    cuts: np.ndarray  # (n_parts - 1,) ascending
    margin: float  # a cell with a neighbour across a cut has its key this close to it
    ghosted: np.ndarray  # (m,) contracts.geometry.facet_keys of their rows, ascending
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
        cell, rank = _ghosts(cells[band], owners[band], n_parts, len(points))
        ghosted, first = np.unique(cell, return_index=True)  # band cells with ghosts
        counts = np.diff(np.append(first, len(cell)))
        keys = facet_keys(cells[band[ghosted]], len(points))
        order = np.argsort(keys, kind="stable")
        place = np.empty(len(order), dtype=np.intp)
        place[order] = np.arange(len(order))  # each ghosted cell's place in key order
        ranks = rank[np.argsort(np.repeat(place, counts), kind="stable")]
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
        entry = np.zeros(0, dtype=np.intp)
        if not len(self.ghosted):  # no cell of the mesh has a ghost
            near = near[:0]
        elif len(near):
            keys = facet_keys(cells[near], len(points))
            entry = np.minimum(np.searchsorted(self.ghosted, keys), len(self.ghosted) - 1)
            found = self.ghosted[entry] == keys
            near, entry = near[found], entry[found]
        starts, ends = self.ghost_offsets[entry], self.ghost_offsets[entry + 1]
        counts = np.ones(len(cells), dtype=np.int32)
        counts[near] += ends - starts
        offsets = np.zeros(len(cells) + 1, dtype=np.int32)
        np.cumsum(counts, out=offsets[1:])
        data = np.empty(offsets[-1], dtype=np.int32)
        data[offsets[:-1]] = owners
        for cell, start, end in zip(near, starts, ends):
            data[offsets[cell] + 1: offsets[cell + 1]] = self.ghost_ranks[start:end]
        return data, offsets


def _key(points: np.ndarray, cells: np.ndarray, axis: int) -> np.ndarray:
    coordinates = points[:, axis][cells]
    return coordinates.min(axis=1) + coordinates.max(axis=1)


def _near(key: np.ndarray, cuts: np.ndarray, margin: float) -> np.ndarray:
    if not len(cuts):
        return np.zeros(len(key), dtype=bool)
    return np.abs(key[:, None] - cuts[None, :]).min(axis=1) <= margin


def _ghosts(cells: np.ndarray, owners: np.ndarray, n_parts: int,
            n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """(cell, rank) pairs, by cell then rank: rank owns a facet neighbour of the cell (a
    row of ``cells``) and is not its owner."""
    keys = cell_facet_keys(cells, n_nodes)  # row c·(d+1) + k: facet k of cell c
    of_cell = np.repeat(np.arange(len(cells)), cells.shape[1])
    order = np.argsort(keys, kind="stable")
    keys, of_cell = keys[order], of_cell[order]
    shared = np.flatnonzero(keys[1:] == keys[:-1])  # interior facets
    a, b = of_cell[shared], of_cell[shared + 1]
    apart = owners[a] != owners[b]
    cell = np.concatenate([a[apart], b[apart]])
    rank = np.concatenate([owners[b[apart]], owners[a[apart]]])
    pairs = np.unique(cell.astype(np.int64) * n_parts + rank)
    return pairs // n_parts, (pairs % n_parts).astype(np.int32)
