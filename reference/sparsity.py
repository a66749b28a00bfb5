"""The sparsity pattern of P1 vector matrices, built once per mesh and reused (K, J^λ, J^μ, M).

Every global matrix of the oracle couples two nodes i, j exactly when they share a cell,
through a dim×dim block. Global matrices are symmetric block by block (block (j, i) is
the transpose of block (i, j)), so only the "upper" blocks i ≤ j are summed over cells:
the diagonal blocks (i, i) and one block per mesh edge (i < j). With the nodes of each cell
sorted, the local pair (a ≤ b) of a cell always lands in the upper block
(cells[a], cells[b]), so each cell contributes nv(nv+1)/2 blocks (10 for a tetrahedron,
6 for a triangle) instead of nv², and the sum is one np.bincount per block component.

The pattern also holds the block structure of the full matrix: every node pair (i, j)
sharing a cell, rows sorted by column, and for each the upper block it reads (transposed
for the mirrored blocks j > i). A matrix is then read from the summed upper blocks and
converted by scipy's BSR → CSR, a chunk of block rows at a time (node-major dofs,
dof = node*dim + component, sorted column indices). It has exactly the entries a COO → CSR
conversion of the element matrices would produce (explicit zeros included). Only
node-level arrays are kept: a tenth of the matrix's entries, which a fresh process (every
isolated solve) must also fault in.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femcheck.reference.simplex import local_pairs

#: Patterns kept (least recently used dropped first): a 384k-tetrahedron one is ~0.06 GB.
CACHE_SIZE = 4
#: Block rows per chunk of ``NodePairPattern.to_csr`` (a few MB of temporaries).
ROWS_PER_CHUNK = 4096
_cache: OrderedDict[tuple, "NodePairPattern"] = OrderedDict()


@dataclass(frozen=True, eq=False)
class NodePairPattern:
    """Upper node-pair blocks of one mesh and the block structure of its dim×dim-block matrices.

    sorted_cells: (n_cells, nv) the mesh cells with each row's nodes in increasing order.
    pair_block: (n_pairs, n_cells) the upper block each local pair (simplex.local_pairs) adds
        to.
    n_blocks: number of upper blocks: the n_diagonal used nodes' diagonals, then the edges.
    block_indptr, block_indices: CSR structure of the (n_nodes)² node-pair graph.
    block_source: (n_entries,) for each entry of that graph, the block it reads: upper block
        u (diagonal or i < j), or n_blocks + (u − n_diagonal) for the transpose of edge u.
    """

    n_nodes: int
    dim: int
    sorted_cells: np.ndarray
    pair_block: np.ndarray
    n_blocks: int
    n_diagonal: int
    block_indptr: np.ndarray
    block_indices: np.ndarray
    block_source: np.ndarray

    @property
    def n_dofs(self) -> int:
        return self.n_nodes * self.dim

    def sum_pairs(self, values: np.ndarray) -> np.ndarray:
        """Sum per-cell, per-local-pair values (n_pairs, n_cells) into the upper blocks."""
        return np.bincount(self.pair_block.ravel(), weights=values.ravel(),
                           minlength=self.n_blocks)

    def diagonal(self, blocks: np.ndarray) -> np.ndarray:
        """The diagonal of ``to_csr(blocks)``, (n_dofs,), read from the diagonal blocks
        (an unused node's entries are 0, as in the matrix)."""
        self._check_blocks(blocks)
        diagonal = np.zeros((self.n_nodes, self.dim))
        used = np.flatnonzero(np.diff(self.block_indptr))  # diagonal block k: k-th used node
        components = np.arange(self.dim)
        diagonal[used] = blocks[components, components, : self.n_diagonal].T
        return diagonal.ravel()

    def _check_blocks(self, blocks: np.ndarray) -> None:
        if blocks.shape != (self.dim, self.dim, self.n_blocks):
            raise ValueError(f"blocks of shape {blocks.shape}, the pattern expects "
                             f"{(self.dim, self.dim, self.n_blocks)}")

    def to_csr(self, blocks: np.ndarray) -> sp.csr_matrix:
        """The full symmetric matrix from summed upper blocks (dim, dim, n_blocks).

        Built ROWS_PER_CHUNK block rows at a time, straight into the matrix's own arrays:
        each chunk's blocks are read from ``blocks`` (an edge's mirrored place reads its
        transpose, a diagonal block's lower half its upper half, so every matrix is
        symmetric to the last bit) and converted by scipy's BSR → CSR. No matrix-sized
        temporary: a fresh process pays ~1 ms per MB it first touches on these machines.
        """
        self._check_blocks(blocks)
        dim, n_blocks, n_diagonal = self.dim, self.n_blocks, self.n_diagonal
        flat = blocks.reshape(-1)
        r, c = np.divmod(np.arange(dim * dim), dim)
        # where component (r, c) of an entry's block is in ``flat``, for an upper block,
        # a mirrored edge and a diagonal block (the kinds 0, 1, 2 below)
        offsets = n_blocks * np.stack([r * dim + c, c * dim + r,
                                       np.minimum(r, c) * dim + np.maximum(r, c)])
        size = dim * dim
        data = np.empty(size * self.block_indices.size)
        index_dtype = index_type(max(data.size, self.n_dofs))  # scipy's rule for both
        indices = np.empty(data.size, dtype=index_dtype)
        indptr = np.empty(self.n_dofs + 1, dtype=index_dtype)
        indptr[0] = 0
        block_indptr = self.block_indptr
        for first in range(0, self.n_nodes, ROWS_PER_CHUNK):
            last = min(first + ROWS_PER_CHUNK, self.n_nodes)
            start, stop = block_indptr[first], block_indptr[last]
            source = self.block_source[start:stop]
            mirrored = source >= n_blocks
            kind = mirrored.view(np.int8) + 2 * (source < n_diagonal)
            where = offsets[kind]
            where += (source - (n_blocks - n_diagonal) * mirrored)[:, None]  # upper block
            chunk = sp.bsr_matrix((flat.take(where).reshape(-1, dim, dim),
                                   self.block_indices[start:stop],
                                   block_indptr[first:last + 1] - start),
                                  shape=(dim * (last - first), self.n_dofs),
                                  blocksize=(dim, dim)).tocsr()
            data[size * start: size * stop] = chunk.data
            indices[size * start: size * stop] = chunk.indices
            indptr[dim * first + 1: dim * last + 1] = chunk.indptr[1:] + size * start
        matrix = sp.csr_matrix((data, indices, indptr), shape=(self.n_dofs, self.n_dofs))
        matrix.has_sorted_indices = True  # BSR → CSR keeps each row's block order
        return matrix


def _check_cells(cells: np.ndarray, n_nodes: int) -> np.ndarray:
    cells = np.asarray(cells)
    if cells.ndim != 2 or cells.shape[1] < 2:
        raise ValueError(f"cells must be (n_cells, n_vertices ≥ 2), got shape {cells.shape}")
    if not np.issubdtype(cells.dtype, np.integer):
        raise ValueError(f"cells must hold integer node indices, got dtype {cells.dtype}")
    if cells.size and (cells.min() < 0 or cells.max() >= n_nodes):
        bad = int(np.flatnonzero(((cells < 0) | (cells >= n_nodes)).any(axis=1))[0])
        raise ValueError(f"cell {bad} has node indices {cells[bad].tolist()} outside "
                         f"0..{n_nodes - 1}")
    sorted_cells = np.sort(cells, axis=1)
    repeated = (sorted_cells[:, 1:] == sorted_cells[:, :-1]).any(axis=1)
    if repeated.any():
        bad = int(np.flatnonzero(repeated)[0])
        raise ValueError(f"cell {bad} repeats a node: {cells[bad].tolist()}")
    return sorted_cells


def _number_unique(keys: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The sorted unique values of ``keys`` (1D); ``out[k]`` ← the rank of ``keys[k]`` among
    them (np.unique's inverse, written in place). A stable sort: timsort exploits the runs
    of mesh-ordered keys and is ~3× faster here than np.unique's quicksort."""
    order = np.argsort(keys, kind="stable")
    ordered = keys[order]
    first = np.empty(len(keys), dtype=bool)
    first[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=first[1:])
    out[order] = np.cumsum(first) - 1
    return ordered[first]


def _upper_blocks(sorted_cells: np.ndarray, n_nodes: int):
    """Number the upper blocks: used nodes' diagonals, then unique edges (lo < hi).

    Returns (pair_block, used_nodes, lo, hi): pair_block (n_pairs, n_cells) as in
    NodePairPattern, and the edges' end nodes. The arrays of all local pairs are written
    in place, one at a time: each is as large as pair_block itself.
    """
    a, b = local_pairs(sorted_cells.shape[1])
    n_diagonal_pairs = sorted_cells.shape[1]
    nodes = sorted_cells.T.astype(np.int64, copy=False)  # row k: local node k
    pair_block = np.empty((len(a), sorted_cells.shape[0]), dtype=np.intp)
    used = np.zeros(n_nodes, dtype=bool)
    used[nodes.ravel()] = True
    used_nodes = np.flatnonzero(used)
    diagonal_block = np.cumsum(used, dtype=np.intp) - 1
    np.take(diagonal_block, nodes, out=pair_block[:n_diagonal_pairs])
    edge_keys = nodes[a[n_diagonal_pairs:]]
    edge_keys *= n_nodes
    edge_keys += nodes[b[n_diagonal_pairs:]]
    edge_block = pair_block[n_diagonal_pairs:].reshape(-1)  # a view: numbered in place
    edges = _number_unique(edge_keys.reshape(-1), out=edge_block)
    edge_block += len(used_nodes)
    lo, hi = np.divmod(edges, n_nodes)
    return pair_block, used_nodes, lo, hi


def index_type(largest: int) -> type:
    """int32 when every index fits, else int64."""
    return np.int32 if largest < np.iinfo(np.int32).max else np.int64


def build_pattern(cells: np.ndarray, n_nodes: int, dim: int) -> NodePairPattern:
    """The pattern of a mesh (uncached); see node_pair_pattern."""
    sorted_cells = _check_cells(cells, n_nodes)
    pair_block, used_nodes, lo, hi = _upper_blocks(sorted_cells, n_nodes)
    n_diagonal, n_edges = len(used_nodes), len(lo)
    n_blocks = n_diagonal + n_edges
    index_dtype = index_type(max(n_blocks + n_edges, n_nodes))
    # The node pairs of the full matrix, in the order [mirrored (hi, lo), diagonal (i, i),
    # upper (lo, hi)], each with the block it reads (numbered as in to_csr's table). The
    # edges are sorted by (lo, hi), so a stable counting sort by row (scipy's COO → CSR,
    # which carries each pair's block along as its data) leaves every row's pairs in
    # increasing column order.
    rows = np.concatenate([hi, used_nodes, lo]).astype(index_dtype)
    cols = np.concatenate([lo, used_nodes, hi]).astype(index_dtype)
    source = np.concatenate([np.arange(n_blocks, n_blocks + n_edges, dtype=index_dtype),
                             np.arange(n_blocks, dtype=index_dtype)])
    graph = sp.csr_matrix((source, (rows, cols)), shape=(n_nodes, n_nodes))
    block_indptr, block_indices, block_source = graph.indptr, graph.indices, graph.data
    # shared by every matrix of this mesh; pair_block stays writeable because np.bincount
    # copies a read-only index array (numpy 1.24: 33 MB and 3 ms a call at 4e5 tetrahedra)
    for array in (sorted_cells, block_indptr, block_indices, block_source):
        array.flags.writeable = False
    return NodePairPattern(n_nodes, dim, sorted_cells, pair_block, n_blocks, n_diagonal,
                           block_indptr, block_indices, block_source)


def node_pair_pattern(cells: np.ndarray, n_nodes: int, dim: int) -> NodePairPattern:
    """The (cached) pattern of a mesh's cells for dim×dim node blocks.

    Keyed by a hash of the cells' contents (not their identity), so a mesh edited in place
    gets a new pattern.
    """
    cells = np.ascontiguousarray(cells)
    key = (hashlib.sha256(cells.view(np.uint8)).digest(),  # ~10 ms for 384k tetrahedra
           cells.shape, cells.dtype.str, int(n_nodes), int(dim))
    pattern = _cache.get(key)
    if pattern is None:
        pattern = build_pattern(cells, n_nodes, dim)
        _cache[key] = pattern
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    _cache.move_to_end(key)
    return pattern


def clear_cache() -> None:
    """Forget every cached pattern (benchmarks time a first assembly this way)."""
    _cache.clear()
