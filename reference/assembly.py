"""Global matrices: J^λ, J^μ, K = λJ^λ + μJ^μ, consistent and lumped mass (scipy CSR).

Dofs are numbered node-major, dof = node*dim + component, the slides' u = [u_0, v_0, u_1,
v_1, …]. The stiffness is assembled in the slides' steps (reference.simplex): per element
the gradients g_p (the slides' a, b, c) and |V|, each block L_pq = g_p g_qᵀ|V|, summed over
the elements at the node pairs (that sum, placed by P at node-major dofs, is the global
J^λ = Σ_e PᵀLP); then M_pq = δ_pq Σ_r L_rr + L_qp gives J^μ = Σ_e PᵀMP and
K = λJ^λ + μJ^μ. The fast form, beside the slides' words: M is linear in L, so it is
formed once on the summed blocks instead of per element; only the node pairs a ≤ b of
each element are stored (L is symmetric); each block is summed with one np.bincount
over the cached node-pair pattern of reference.sparsity, which is shared by K, J^λ, J^μ
and M and gives their CSR structure. ``assemble`` keeps the plain COO → CSR path for any
element matrices.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Mesh, Problem
from femcheck.reference import elements, rod, simplex
from femcheck.reference.material import cross_section, effective_lame
from femcheck.reference.simplex import local_pairs
from femcheck.reference.sparsity import NodePairPattern, index_type, node_pair_pattern


def element_dofs(cells: np.ndarray, dim: int) -> np.ndarray:
    """Global dofs of each element in node-major order, (n_cells, (dim+1)*dim)."""
    dofs = cells[:, :, None].astype(np.int64) * dim + np.arange(dim)
    return dofs.reshape(cells.shape[0], -1)


def assemble(element_matrices: np.ndarray, dofs: np.ndarray, n_dofs: int) -> sp.csr_matrix:
    """Sum element matrices (n_cells, m, m) at the rows/columns ``dofs`` (n_cells, m)."""
    m = dofs.shape[1]
    dofs = dofs.astype(index_type(n_dofs), copy=False)
    rows = np.broadcast_to(dofs[:, :, None], (dofs.shape[0], m, m)).ravel()
    cols = np.broadcast_to(dofs[:, None, :], (dofs.shape[0], m, m)).ravel()
    matrix = sp.coo_matrix((element_matrices.ravel(), (rows, cols)), shape=(n_dofs, n_dofs))
    return matrix.tocsr()


def mesh_pattern(mesh: Mesh) -> NodePairPattern:
    """The mesh's (cached) node-pair sparsity pattern."""
    return node_pair_pattern(mesh.cells, mesh.n_nodes, mesh.dim)


def lambda_connection_blocks(mesh: Mesh, thickness: float = 1.0
                             ) -> tuple[NodePairPattern, np.ndarray]:
    """(pattern, J^λ) as summed node-pair blocks (dim, dim, n_blocks) of the pattern.

    J[p, q, u] is component (p, q) of upper node-pair block u: Σ_e of the element's
    L_pq at that pair. ``thickness``: the cross-section factor h in 2D.
    """
    pattern = mesh_pattern(mesh)
    G, measure = elements.gradients_and_measures(mesh.points, pattern.sorted_cells)
    measure *= thickness  # |V| (h|Δ| for triangles)
    dim = mesh.dim
    J_lambda = np.empty((dim, dim, pattern.n_blocks))
    L_pq = np.empty(pattern.pair_block.shape)  # one block of L at a time, for all elements
    weighted = np.empty(G.shape[1:])
    for p in range(dim):
        np.multiply(G[p], measure, out=weighted)  # g_p|V|
        for q in range(dim):
            simplex.l_block(weighted, G[q], out=L_pq)  # L_pq = g_p g_qᵀ|V| per element
            J_lambda[p, q] = pattern.sum_pairs(L_pq)  # J^λ = Σ_e PᵀLP, block (p, q)
    return pattern, J_lambda


def partial_connection_blocks(mesh: Mesh, thickness: float = 1.0
                              ) -> tuple[NodePairPattern, np.ndarray, np.ndarray]:
    """(pattern, J^λ, J^μ) as summed node-pair blocks (dim, dim, n_blocks) of the pattern
    (J^μ: the same of M_pq)."""
    pattern, J_lambda = lambda_connection_blocks(mesh, thickness)
    return pattern, J_lambda, simplex.m_from_l(J_lambda)  # J^μ = Σ_e PᵀMP


def partial_connection_matrices(problem: Problem) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global (J^λ, J^μ) of a 2D (including thickness h) or 3D Problem."""
    mesh = problem.mesh
    if mesh.dim not in (2, 3):
        raise ValueError(f"J^λ and J^μ are defined in 2D and 3D only, got dim {mesh.dim}")
    pattern, J_lambda, J_mu = partial_connection_blocks(
        mesh, cross_section(problem.material, mesh.dim))
    return pattern.to_csr(J_lambda), pattern.to_csr(J_mu)


def _rod_stiffness_blocks(problem: Problem) -> tuple[NodePairPattern, np.ndarray]:
    """EA/L [[1, −1], [−1, 1]] per rod element: diagonal pairs +EA/L, the edge −EA/L."""
    mesh = problem.mesh
    pattern = mesh_pattern(mesh)
    factor = rod.axial_stiffness(mesh.points, pattern.sorted_cells, problem.material.E,
                                 cross_section(problem.material, 1))
    values = np.stack([factor, factor, -factor])  # local pairs (0, 0), (1, 1), (0, 1)
    return pattern, pattern.sum_pairs(values)[None, None]


def stiffness_blocks(problem: Problem) -> tuple[NodePairPattern, np.ndarray]:
    """(pattern, K as summed upper node-pair blocks): λJ^λ + μJ^μ (2D with the effective
    λ and thickness, 3D), EA/L rods in 1D. ``pattern.to_csr`` makes the matrix."""
    mesh = problem.mesh
    if mesh.dim == 1:
        return _rod_stiffness_blocks(problem)
    lam, mu = effective_lame(problem.material)
    pattern, J_lambda = lambda_connection_blocks(mesh, cross_section(problem.material, mesh.dim))
    return pattern, simplex.lame_combination(J_lambda, lam, mu)  # λJ^λ + μJ^μ, in J^λ


def stiffness_matrix(problem: Problem) -> sp.csr_matrix:
    """Global K: λJ^λ + μJ^μ (2D with the effective λ and thickness, 3D), EA/L rods in 1D."""
    pattern, K = stiffness_blocks(problem)
    return pattern.to_csr(K)


def mass_matrix(problem: Problem, lumped: bool = False) -> sp.csr_matrix:
    """Consistent mass (FORMULATION §5) or its lumped diagonal.

    Consistent: ρ·c·|T|/((d+1)(d+2))·(1+δ_ij)·I per node pair, i.e. ρh|Δ|/12 [[2I, I, I], …]
    for triangles and ρ|V|/20 (…) for tetrahedra (c = cross-section factor). Lumped:
    ρ·c·|T|/(d+1) on each node of each element (a third per triangle node, a quarter per
    tetrahedron node).
    """
    mesh = problem.mesh
    dim, n_vertices = mesh.dim, mesh.cells.shape[1]
    density = problem.material.rho * cross_section(problem.material, dim)
    measure = density * elements.measures(mesh.points, mesh.cells)
    if lumped:
        nodal = np.bincount(mesh.cells.ravel(), weights=np.repeat(measure / n_vertices, n_vertices),
                            minlength=mesh.n_nodes)
        return sp.diags(np.repeat(nodal, dim), format="csr")
    pattern = mesh_pattern(mesh)
    a, b = local_pairs(n_vertices)
    scalar = simplex.scalar_mass(measure, n_vertices)[:, a, b].T  # (n_pairs, n_cells)
    blocks = np.zeros((dim, dim, pattern.n_blocks))  # scalar·I per node pair
    blocks[np.arange(dim), np.arange(dim)] = pattern.sum_pairs(scalar)
    return pattern.to_csr(blocks)
