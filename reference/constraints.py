"""Dirichlet conditions: by Lagrange multipliers (Hirai) or by elimination (ETH).

Lagrange (FORMULATION §3): with A the n_dofs × n_c selection matrix of the constrained
dofs and ū their prescribed values, stationarity of ½uᵀKu − f_extᵀu − λ_Aᵀ(Aᵀu − ū) gives
the symmetric saddle-point system
    [[K, −A], [−Aᵀ, 0]] [u; λ_A] = [f_ext; −ū],
whose multipliers λ_A are the reaction forces at the constrained dofs (K u = f_ext + A λ_A).
Elimination (ETH): zero the constrained rows and columns of K, put 1 on their diagonal,
set the right-hand side to ū there and subtract K[:, c] ū elsewhere; reactions are then
(K u − f_ext) at the constrained dofs. Both give the same u.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from contracts.problem import Problem, nodal_field


def constrained_dofs(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique constrained dofs and their prescribed values.

    A dof named by several conditions (a corner shared by two groups) is kept once; if
    they prescribe different values this raises, naming the node and component.
    """
    mesh = problem.mesh
    dim, n = mesh.dim, mesh.n_nodes
    dofs, values = [], []
    for condition in problem.dirichlet:  # loops over conditions, not elements
        nodes = mesh.boundary_nodes(condition.boundary)
        field = (np.zeros((n, dim)) if condition.values is None
                 else nodal_field(condition.values, n, dim))
        for component in condition.components:
            dofs.append(nodes * dim + component)
            values.append(field[nodes, component])
    if not dofs:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    all_dofs, all_values = np.concatenate(dofs), np.concatenate(values)
    unique, first = np.unique(all_dofs, return_index=True)
    unique_values = all_values[first]
    position = np.searchsorted(unique, all_dofs)
    # relative to the values themselves: an absolute floor would hide a conflict between
    # two prescribed values of micrometre size (found by the scale-invariance study)
    other = unique_values[position]
    mismatch = np.abs(all_values - other) > 1e-12 * np.maximum(np.abs(all_values), np.abs(other))
    if np.any(mismatch):
        dof = int(all_dofs[np.argmax(mismatch)])
        raise ValueError(f"conflicting Dirichlet values at node {dof // dim}, "
                         f"component {dof % dim}")
    return unique, unique_values


def selection_matrix(dofs: np.ndarray, n_dofs: int) -> sp.csr_matrix:
    """A (n_dofs × n_c): column k selects dof ``dofs[k]``, so Aᵀu = u[dofs]."""
    k = np.arange(dofs.size)
    return sp.csr_matrix((np.ones(dofs.size), (dofs, k)), shape=(n_dofs, dofs.size))


def constraint_scale(K: sp.spmatrix) -> float:
    """A typical diagonal entry of K, the scale of the multiplier block.

    With A's entries 1 and K's of order E (1e7 for steel-like units) the saddle-point
    matrix mixes scales, and SuperLU's pivoting then loses up to κ-many digits (seen:
    5e-9 on the cantilever). Scaling A by s leaves u unchanged and gives λ_A = s μ.
    """
    diagonal = np.abs(K.diagonal())
    return float(diagonal.mean()) if diagonal.size and diagonal.any() else 1.0


def lagrange_system(K: sp.spmatrix, f: np.ndarray, dofs: np.ndarray, values: np.ndarray,
                    scale: float = 1.0) -> tuple[sp.csc_matrix, np.ndarray]:
    """The saddle-point matrix [[K, −sA], [−sAᵀ, 0]] and right-hand side [f; −sū].

    With s = 1 this is the slides' system and the multipliers are the reactions λ_A;
    with another s they are λ_A / s (see ``constraint_scale``).
    """
    A = scale * selection_matrix(dofs, K.shape[0])
    S = sp.bmat([[K, -A], [-A.T, None]], format="csc")
    return S, np.concatenate([f, -scale * values])


def elimination_system(K: sp.spmatrix, f: np.ndarray, dofs: np.ndarray, values: np.ndarray,
                       scale: float = 1.0) -> tuple[sp.csr_matrix, np.ndarray]:
    """K with constrained rows/columns zeroed and s on their diagonal, and its RHS.

    With s = 1 this is the ETH slides' system (1 on the diagonal, ū on the right). The
    solution does not depend on s; with s a typical diagonal entry of K the constrained
    rows carry forces (s·ū), like the others, so an iterative solver's relative residual
    ‖b − Au‖/‖b‖ is unit-consistent instead of mixing displacements with forces (found by
    the scale-invariance study: at E = 1e-3, CG stopped early on the ū rows).
    """
    n = K.shape[0]
    free = np.ones(n)
    free[dofs] = 0.0
    keep = sp.diags(free)
    K_mod = (keep @ K @ keep + sp.diags(scale * (1.0 - free))).tocsr()
    prescribed = np.zeros(n)
    prescribed[dofs] = values
    rhs = f - K @ prescribed
    rhs[dofs] = scale * values
    return K_mod, rhs


def reactions_from_residual(K: sp.spmatrix, u: np.ndarray, f: np.ndarray, dofs: np.ndarray
                            ) -> np.ndarray:
    """Reaction forces K u − f_ext at the constrained dofs, zero elsewhere, (n_dofs,)."""
    reactions = np.zeros_like(f)
    reactions[dofs] = (K @ u - f)[dofs]
    return reactions


def reactions_from_multipliers(multipliers: np.ndarray, dofs: np.ndarray, n_dofs: int
                               ) -> np.ndarray:
    """A λ_A as a (n_dofs,) vector."""
    reactions = np.zeros(n_dofs)
    reactions[dofs] = multipliers
    return reactions
