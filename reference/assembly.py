"""Global matrices: J^λ, J^μ, K = λJ^λ + μJ^μ, consistent and lumped mass (scipy CSR).

Dofs are numbered node-major, dof = node*dim + component, the slides' u = [u_0, v_0, u_1,
v_1, …]. The element matrices are sums of dim×dim node-pair blocks; in the slides' terms
(L_pq = g_p g_qᵀ|V|, M_pq = δ_pq Σ_r L_rr + L_qp, J^λ = PᵀLP, J^μ = PᵀMP), the block of
nodes (a, b) of one element is

    J^λ_ab = |V| ∇N_a ∇N_bᵀ,        J^μ_ab = |V| (∇N_b ∇N_aᵀ + (∇N_a·∇N_b) I),

so J^μ_ab = (J^λ_ab)ᵀ + tr(J^λ_ab) I. That relation is linear, so it holds for the
assembled blocks too: only J^λ is summed over the elements (one np.bincount per block
component, over the upper node pairs of reference.sparsity), then J^μ and K are formed
block by block on the (much smaller) assembled arrays. The pattern is cached per mesh and
shared by K, J^λ, J^μ and M. ``assemble`` keeps the plain COO → CSR path for any element
matrices.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from contracts.problem import Mesh, Problem
from reference import elements, rod, simplex
from reference.component_gradients import gradients_and_measures
from reference.material import cross_section, effective_lame
from reference.sparsity import NodePairPattern, local_pairs, node_pair_pattern


def element_dofs(cells: np.ndarray, dim: int) -> np.ndarray:
    """Global dofs of each element in node-major order, (n_cells, (dim+1)*dim)."""
    dofs = cells[:, :, None].astype(np.int64) * dim + np.arange(dim)
    return dofs.reshape(cells.shape[0], -1)


def assemble(element_matrices: np.ndarray, dofs: np.ndarray, n_dofs: int) -> sp.csr_matrix:
    """Sum element matrices (n_cells, m, m) at the rows/columns ``dofs`` (n_cells, m)."""
    m = dofs.shape[1]
    index_type = np.int32 if n_dofs < np.iinfo(np.int32).max else np.int64
    dofs = dofs.astype(index_type, copy=False)
    rows = np.broadcast_to(dofs[:, :, None], (dofs.shape[0], m, m)).ravel()
    cols = np.broadcast_to(dofs[:, None, :], (dofs.shape[0], m, m)).ravel()
    matrix = sp.coo_matrix((element_matrices.ravel(), (rows, cols)), shape=(n_dofs, n_dofs))
    return matrix.tocsr()


def mesh_pattern(mesh: Mesh) -> NodePairPattern:
    """The mesh's (cached) node-pair sparsity pattern."""
    return node_pair_pattern(mesh.cells, mesh.n_nodes, mesh.dim)


def assembled_j_lambda_blocks(mesh: Mesh, thickness: float = 1.0
                              ) -> tuple[NodePairPattern, np.ndarray]:
    """(pattern, Σ_e J^λ_ab) with J^λ_ab = c|V| ∇N_a ∇N_bᵀ summed into the upper blocks.

    Returns blocks (dim, dim, n_blocks): blocks[p, q, u] = Σ c|V| ∂N_a/∂x_p ∂N_b/∂x_q over
    the element pairs (a, b) of upper block u (c = thickness in 2D).
    """
    pattern = mesh_pattern(mesh)
    G, measure = gradients_and_measures(mesh.points, pattern.sorted_cells)
    weighted = G * (thickness * measure)
    pairs = list(zip(*local_pairs(G.shape[1])))  # (a, b), a ≤ b: 10 per tetrahedron
    dim = mesh.dim
    blocks = np.empty((dim, dim, pattern.n_blocks))
    product = np.empty((len(pairs), mesh.n_cells))
    # dim² block components × the local pairs: ≤ 90 vector products over all cells, written
    # into one reused buffer (fresh large arrays cost page faults on every call).
    for p in range(dim):
        for q in range(dim):
            for pair, (a, b) in enumerate(pairs):
                np.multiply(weighted[p, a], G[q, b], out=product[pair])
            blocks[p, q] = pattern.sum_pairs(product)
    return pattern, blocks


def j_mu_from_j_lambda(j_lambda: np.ndarray) -> np.ndarray:
    """J^μ blocks from J^λ blocks (dim, dim, n): (J^λ)ᵀ + tr(J^λ) I.

    The slides' M_pq = δ_pq Σ_r L_rr + L_qp, read block by block."""
    j_mu = j_lambda.transpose(1, 0, 2).copy()
    trace = np.trace(j_lambda, axis1=0, axis2=1)
    for p in range(j_lambda.shape[0]):
        j_mu[p, p] += trace
    return j_mu


def partial_connection_matrices(problem: Problem) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global (J^λ, J^μ) of a 2D (including thickness h) or 3D Problem."""
    mesh = problem.mesh
    if mesh.dim not in (2, 3):
        raise ValueError(f"J^λ and J^μ are defined in 2D and 3D only, got dim {mesh.dim}")
    pattern, j_lambda = assembled_j_lambda_blocks(mesh, cross_section(problem.material, mesh.dim))
    return pattern.to_csr(j_lambda), pattern.to_csr(j_mu_from_j_lambda(j_lambda))


def _rod_stiffness(problem: Problem) -> sp.csr_matrix:
    """EA/L [[1, −1], [−1, 1]] per rod element: diagonal pairs +EA/L, the edge −EA/L."""
    mesh = problem.mesh
    pattern = mesh_pattern(mesh)
    factor = rod.element_stiffness(mesh.points, mesh.cells, problem.material.E,
                                   cross_section(problem.material, 1))[:, 0, 0]
    values = np.stack([factor, factor, -factor])  # local pairs (0, 0), (1, 1), (0, 1)
    return pattern.to_csr(pattern.sum_pairs(values)[None, None])


def stiffness_matrix(problem: Problem) -> sp.csr_matrix:
    """Global K: λJ^λ + μJ^μ (2D with the effective λ and thickness, 3D), EA/L rods in 1D."""
    mesh = problem.mesh
    if mesh.dim == 1:
        return _rod_stiffness(problem)
    lam, mu = effective_lame(problem.material)
    pattern, j_lambda = assembled_j_lambda_blocks(mesh, cross_section(problem.material, mesh.dim))
    K = j_mu_from_j_lambda(j_lambda)
    K *= mu
    K += lam * j_lambda  # K = λJ^λ + μJ^μ, block by block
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
