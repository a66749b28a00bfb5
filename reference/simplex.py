"""The slides' element algebra of P1 simplices (L, M, P, J^λ, J^μ), batched over elements.

The triangle (Hirai slides 10-22) and the tetrahedron (slides 44-58) share one structure
once the shape-function gradients are known: with g_p the vector of ∂N/∂x_p over the
element's nodes (the slides' a, b, c for p = ξ, η, ζ) and |V| the element measure times
the cross-section factor,

    L_pq = g_p g_qᵀ |V|,                 L = [[L_pq]]  (blocks in γ = [γ_u; γ_v; γ_w] order)
    M_pq = δ_pq Σ_r L_rr + L_qp,         e.g. M_aa = 2L_aa + L_bb (+ L_cc), M_ab = L_ba,
    J^λ = PᵀLP,  J^μ = PᵀMP,             P u_{i,j,k(,l)} = γ (node-major → component-major).

The storage is the slides' blocks: L[p, q] is the block L_pq, a matrix over the element's
node pairs (a, b). P only reorders: entry (a, b) of block L_pq is entry (a·dim + p,
b·dim + q) of PᵀLP, so no product with P is ever formed; reference.sparsity places each
entry at its global dofs. L is symmetric (L_qp = L_pqᵀ), so only the node pairs a ≤ b
(``local_pairs``) are kept: 10 per tetrahedron instead of 16. M is linear in L, so the
same formula gives Σ_e M^e from Σ_e L^e (``m_from_l`` serves both).

Gradient arrays have shape (dim, n_vertices, n_cells): G[p] is g_p of every element, one
contiguous vector per (component, node) over the cells.
"""

from __future__ import annotations

import numpy as np


def local_pairs(n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Local node pairs (a, b), a ≤ b, of a simplex: the diagonal (a, a) first, then a < b."""
    a, b = np.triu_indices(n_vertices, 1)
    diagonal = np.arange(n_vertices)
    return np.concatenate([diagonal, a]), np.concatenate([diagonal, b])


def l_block(weighted_g_p: np.ndarray, g_q: np.ndarray, out: np.ndarray | None = None
            ) -> np.ndarray:
    """The slides' L_pq = g_p g_qᵀ|V| of every element at its node pairs a ≤ b.

    weighted_g_p: g_p|V|, (n_vertices, n_cells); g_q: (n_vertices, n_cells).
    Returns (n_pairs, n_cells), row k the entry (a_k, b_k) of ``local_pairs``; written into
    ``out`` if given (a buffer reused for the dim² blocks saves page faults on large meshes).
    """
    a, b = local_pairs(g_q.shape[0])
    if out is None:
        out = np.empty((len(a), g_q.shape[1]))
    for k in range(len(a)):  # ≤ 10 node pairs, each a vector product over all cells
        np.multiply(weighted_g_p[a[k]], g_q[b[k]], out=out[k])
    return out


def m_from_l(L: np.ndarray) -> np.ndarray:
    """M from L, block by block: M_pq = δ_pq Σ_r L_rr + L_qp.

    L: (dim, dim, …) with L[p, q] the block L_pq stored by node pairs (one element's, or
    their sum over the mesh: the relation is linear). Entry (a, b) of L_qp is
    g_q[a] g_p[b]|V|, component (q, p) of the same node pair, so L_qp is read from L[q, p].
    """
    M = L.transpose(1, 0, *range(2, L.ndim)).copy()  # M_pq ← L_qp
    trace = np.trace(L, axis1=0, axis2=1)  # Σ_r L_rr
    for p in range(L.shape[0]):  # dim ≤ 3 diagonal blocks
        M[p, p] += trace
    return M


def lame_combination(L: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """K = λL + μM with M = ``m_from_l(L)``, written over L (no second array: the caller's
    L is 42 MB at 4e5 tetrahedra, and a fresh process pays to fault a copy in).

    The same operations as ``mu * m_from_l(L) + lam * L``, to the bit: K_pq = μL_qp + λL_pq
    off the diagonal (the pair (p, q), (q, p) is combined together, from a copy of one),
    K_pp = μ(L_pp + Σ_r L_rr) + λL_pp.
    """
    trace = np.trace(L, axis1=0, axis2=1)  # Σ_r L_rr, before any diagonal block changes
    for p in range(L.shape[0]):
        for q in range(p + 1, L.shape[0]):
            L_pq = L[p, q].copy()
            L[p, q] *= lam
            L[p, q] += mu * L[q, p]
            L[q, p] *= lam
            L[q, p] += mu * L_pq
        lam_L_pp = lam * L[p, p]
        L[p, p] += trace
        L[p, p] *= mu
        L[p, p] += lam_L_pp
    return L


def scalar_mass(measure: np.ndarray, n_vertices: int) -> np.ndarray:
    """∫ N_i N_j over a simplex of the given measure: measure/(n(n+1))·(1 + δ_ij).

    n = n_vertices; gives |e|/6 [[2,1],[1,2]] for an edge, |Δ|/12 (…) for a triangle,
    |V|/20 (…) for a tetrahedron, and 1 for a single node (a 1D 'facet').
    """
    pattern = np.ones((n_vertices, n_vertices)) + np.eye(n_vertices)
    return measure[:, None, None] * pattern / (n_vertices * (n_vertices + 1))


def simplex_measure(vertices: np.ndarray) -> np.ndarray:
    """Unsigned measure of k-simplices in R^d, vertices (n, k+1, d); 1 for k = 0.

    Uses the Gram determinant, so it serves facets (edges in 2D, triangles in 3D) as well.
    """
    n, n_vertices, _ = vertices.shape
    k = n_vertices - 1
    if k == 0:
        return np.ones(n)
    edges = vertices[:, 1:] - vertices[:, :1]
    gram = np.einsum("nid,njd->nij", edges, edges)
    return np.sqrt(np.abs(np.linalg.det(gram))) / float(np.prod(np.arange(1, k + 1)))
