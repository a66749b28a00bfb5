"""Test oracle: the slides' element matrices written out densely, one element at a time.

L = [[L_pq]] with L_pq = g_p g_qᵀ|V| in γ = [γ_u; γ_v; (γ_w)] order, M with
M_pq = δ_pq Σ_r L_rr + L_qp, the permutation matrix P (γ = P u_{i,j,k(,l)}) as a matrix,
and J^λ = PᵀLP, J^μ = PᵀMP, K^e = λJ^λ + μJ^μ by explicit matrix products (Hirai slides
18-21, 56-58). Slow on purpose: the running assembly (reference.assembly with
reference.simplex) never forms these; tests compare it against them.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.problem import Material
from femcheck.reference import elements, rod
from femcheck.reference.material import cross_section, effective_lame


def permutation_matrix(n_vertices: int, dim: int) -> np.ndarray:
    """The slides' P (6×6 for triangles, 12×12 for tetrahedra): γ = P u_{i,j,k(,l)}."""
    size = n_vertices * dim
    node, component = np.divmod(np.arange(size), dim)
    P = np.zeros((size, size))
    P[component * n_vertices + node, np.arange(size)] = 1.0
    return P


def l_matrix(gradient_vectors: list[np.ndarray], weight: float) -> np.ndarray:
    """L = [[g_p g_qᵀ·weight]] of one element from its g_p (the slides' a, b, c)."""
    return np.block([[np.outer(g_p, g_q) * weight for g_q in gradient_vectors]
                     for g_p in gradient_vectors])


def m_matrix(L: np.ndarray, dim: int) -> np.ndarray:
    """M of one element: M_pq = δ_pq Σ_r L_rr + L_qp, block by block."""
    nv = L.shape[0] // dim

    def block(p: int, q: int) -> np.ndarray:
        return L[p * nv:(p + 1) * nv, q * nv:(q + 1) * nv]

    trace = sum(block(r, r) for r in range(dim))
    return np.block([[(trace if p == q else 0.0) + block(q, p) for q in range(dim)]
                     for p in range(dim)])


def connection_matrices(points: np.ndarray, cells: np.ndarray, thickness: float = 1.0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Element (J^λ, J^μ) = (PᵀLP, PᵀMP), each (n_cells, (d+1)d, (d+1)d), node-major."""
    dim, nv = points.shape[1], cells.shape[1]
    G = elements.gradients(points, cells)
    measure = elements.measures(points, cells)
    P = permutation_matrix(nv, dim)
    J_lambda, J_mu = [], []
    for e in range(len(cells)):  # one element at a time: the slides' steps as written
        L = l_matrix([G[p, :, e] for p in range(dim)], thickness * measure[e])
        J_lambda.append(P.T @ L @ P)
        J_mu.append(P.T @ m_matrix(L, dim) @ P)
    return np.array(J_lambda), np.array(J_mu)


def element_stiffness(points: np.ndarray, cells: np.ndarray, material: Material) -> np.ndarray:
    """Element K: (EA/L)[[1,−1],[−1,1]] in 1D, λJ^λ + μJ^μ in 2D (effective λ) and 3D."""
    dim = points.shape[1]
    if dim == 1:
        return rod.element_stiffness(points, cells, material.E, cross_section(material, 1))
    lam, mu = effective_lame(material)
    J_lambda, J_mu = connection_matrices(points, cells, cross_section(material, dim))
    return lam * J_lambda + mu * J_mu
