"""The sparsity pattern of P1 vector matrices, built once per mesh and reused (K, J^λ, J^μ, M).

Every global matrix of the oracle couples two nodes i, j exactly when they share a cell,
through a dim×dim block. Global matrices are symmetric block by block (block (j, i) is
the transpose of block (i, j)), so only the "upper" blocks i ≤ j are summed over cells:
the diagonal blocks (i, i) and one block per mesh edge (i < j). With the nodes of each cell
sorted, the local pair (a ≤ b) of a cell always lands in the upper block
(cells[a], cells[b]), so each cell contributes nv(nv+1)/2 blocks (10 for a tetrahedron,
6 for a triangle) instead of nv², and the sum is one np.bincount per block component.

The pattern also holds the CSR structure of the full matrix (node-major dofs,
dof = node*dim + component, sorted column indices) and, for each CSR entry, which
component of which upper block it reads (transposed for the mirrored blocks j > i), so a
matrix is one gather from the summed upper blocks. It has exactly the entries a COO → CSR
conversion of the element matrices would produce (explicit zeros included).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femcheck.reference.simplex import local_pairs

#: Patterns kept (least recently used dropped first): a 384k-tetrahedron one is ~0.2 GB.
CACHE_SIZE = 4
_cache: OrderedDict[tuple, "NodePairPattern"] = OrderedDict()


@dataclass(frozen=True, eq=False)
class NodePairPattern:
    """Upper node-pair blocks of one mesh and the CSR structure of its dim×dim-block matrices.

    sorted_cells: (n_cells, nv) the mesh cells with each row's nodes in increasing order.
    pair_block: (n_pairs, n_cells) the upper block each local pair (simplex.local_pairs) adds
        to.
    n_blocks: number of upper blocks (used nodes' diagonals, then edges).
    indptr, indices: CSR structure of the (n_nodes*dim)² matrix.
    source: (nnz,) for each CSR entry, its flat index into a (dim, dim, n_blocks) array of
        summed upper blocks (component (q, p) for entries of mirrored blocks).
    """

    n_nodes: int
    dim: int
    sorted_cells: np.ndarray
    pair_block: np.ndarray
    n_blocks: int
    indptr: np.ndarray
    indices: np.ndarray
    source: np.ndarray

    @property
    def n_dofs(self) -> int:
        return self.n_nodes * self.dim

    def sum_pairs(self, values: np.ndarray) -> np.ndarray:
        """Sum per-cell, per-local-pair values (n_pairs, n_cells) into the upper blocks."""
        return np.bincount(self.pair_block.ravel(), weights=values.ravel(),
                           minlength=self.n_blocks)

    def to_csr(self, blocks: np.ndarray) -> sp.csr_matrix:
        """The full symmetric matrix from summed upper blocks (dim, dim, n_blocks)."""
        if blocks.shape != (self.dim, self.dim, self.n_blocks):
            raise ValueError(f"blocks of shape {blocks.shape}, the pattern expects "
                             f"{(self.dim, self.dim, self.n_blocks)}")
        data = np.ascontiguousarray(blocks).ravel()[self.source]
        # Copies of the cached structure: callers may modify a matrix in place.
        matrix = sp.csr_matrix((data, self.indices.copy(), self.indptr.copy()),
                               shape=(self.n_dofs, self.n_dofs))
        matrix.has_sorted_indices = True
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


def _unique_inverse(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(keys, return_inverse=True), with a stable sort: timsort exploits the runs
    of mesh-ordered keys and is ~3× faster here than np.unique's quicksort."""
    flat = keys.ravel()
    order = np.argsort(flat, kind="stable")
    ordered = flat[order]
    first = np.empty(len(flat), dtype=bool)
    first[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=first[1:])
    inverse = np.empty(len(flat), dtype=np.intp)
    inverse[order] = np.cumsum(first) - 1
    return ordered[first], inverse.reshape(keys.shape)


def _upper_blocks(sorted_cells: np.ndarray, n_nodes: int):
    """Number the upper blocks: used nodes' diagonals, then unique edges (lo < hi)."""
    a, b = local_pairs(sorted_cells.shape[1])
    n_diagonal_pairs = sorted_cells.shape[1]
    nodes = sorted_cells.T.astype(np.int64, copy=False)
    edge_keys = nodes[a[n_diagonal_pairs:]] * n_nodes + nodes[b[n_diagonal_pairs:]]
    edges, edge_block = _unique_inverse(edge_keys)
    used = np.zeros(n_nodes, dtype=bool)
    used[nodes.ravel()] = True
    used_nodes = np.flatnonzero(used)
    diagonal_block = np.cumsum(used, dtype=np.intp) - 1
    pair_block = np.concatenate([diagonal_block[nodes],
                                 len(used_nodes) + edge_block])
    lo, hi = np.divmod(edges, n_nodes)
    return pair_block, used_nodes, lo, hi


def _csr_structure(rows: np.ndarray, cols: np.ndarray, source: np.ndarray, n_nodes: int,
                   dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR (indptr, indices, source) of the dim×dim blocks at node pairs (rows, cols).

    source[k, p, q] (integers) is carried into the CSR order as data by scipy's BSR → CSR
    conversion, which also sorts the columns.
    """
    order = np.argsort(rows * n_nodes + cols, kind="stable")
    counts = np.bincount(rows, minlength=n_nodes)
    block_indptr = np.concatenate([[0], np.cumsum(counts)])
    blocks = sp.bsr_matrix((source[order], cols[order], block_indptr),
                           shape=(n_nodes * dim, n_nodes * dim), blocksize=(dim, dim))
    csr = blocks.tocsr()
    index_type = np.int32 if csr.nnz < np.iinfo(np.int32).max else np.int64
    return (csr.indptr.astype(index_type, copy=False), csr.indices.astype(index_type, copy=False),
            csr.data.astype(np.intp, copy=False))


def build_pattern(cells: np.ndarray, n_nodes: int, dim: int) -> NodePairPattern:
    """The pattern of a mesh (uncached); see node_pair_pattern."""
    sorted_cells = _check_cells(cells, n_nodes)
    pair_block, used_nodes, lo, hi = _upper_blocks(sorted_cells, n_nodes)
    n_blocks = len(used_nodes) + len(lo)
    # Entry (p, q) of upper block u sits at flat index (p*dim + q)*n_blocks + u; the
    # mirrored block (hi, lo) of edge u reads its transpose, (q, p), and the lower half of
    # a diagonal block its upper half, so every matrix is symmetric to the last bit.
    component = np.arange(dim * dim, dtype=np.intp).reshape(dim, dim) * n_blocks
    n_diagonal = len(used_nodes)
    diagonal = (np.arange(n_diagonal, dtype=np.intp)[:, None, None]
                + np.minimum(component, component.T))
    edge = np.arange(n_diagonal, n_blocks, dtype=np.intp)[:, None, None]
    rows = np.concatenate([used_nodes, lo, hi])
    cols = np.concatenate([used_nodes, hi, lo])
    source = np.concatenate([diagonal, edge + component, edge + component.T])
    indptr, indices, source = _csr_structure(rows, cols, source, n_nodes, dim)
    for array in (sorted_cells, pair_block, indptr, indices, source):
        array.flags.writeable = False  # shared by every matrix of this mesh
    return NodePairPattern(n_nodes, dim, sorted_cells, pair_block, n_blocks,
                           indptr, indices, source)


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
