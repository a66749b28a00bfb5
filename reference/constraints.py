"""Dirichlet conditions: by Lagrange multipliers (Hirai) or by elimination (ETH).

Lagrange (FORMULATION §3): with A the n_dofs × n_c selection matrix of the constrained
dofs and ū their prescribed values, stationarity of ½uᵀKu − f_extᵀu − λ_Aᵀ(Aᵀu − ū) gives
the symmetric saddle-point system
    [[K, −A], [−Aᵀ, 0]] [u; λ_A] = [f_ext; −ū],
whose multipliers λ_A are the reaction forces at the constrained dofs (K u = f_ext + A λ_A).
Elimination (ETH): zero the constrained rows and columns of K, put 1 on their diagonal,
set the right-hand side to ū there and subtract K[:, c] ū elsewhere; reactions are then
(K u − f_ext) at the constrained dofs. Both give the same u. The constrained dofs and
their values are gathered once, by contracts.validation.constrained_dofs.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def selection_matrix(dofs: np.ndarray, n_dofs: int) -> sp.csr_matrix:
    """A (n_dofs × n_c): column k selects dof ``dofs[k]``, so Aᵀu = u[dofs]."""
    k = np.arange(dofs.size)
    return sp.csr_matrix((np.ones(dofs.size), (dofs, k)), shape=(n_dofs, dofs.size))


def constraint_scale(K: sp.spmatrix, diagonal: np.ndarray | None = None) -> float:
    """A typical diagonal entry of K, the scale of the multiplier block.

    With A's entries 1 and K's of order E (1e7 for steel-like units) the saddle-point
    matrix mixes scales, and SuperLU's pivoting then loses up to κ-many digits (seen:
    5e-9 on the cantilever). Scaling A by s leaves u unchanged and gives λ_A = s μ.
    diagonal: K's diagonal if known (the assembly reads it from its blocks: scipy's
    search of every row for it is ~5 % of the oracle's assembly phase).
    """
    diagonal = np.abs(K.diagonal() if diagonal is None else diagonal)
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
                       scale: float = 1.0, overwrite_K: bool = False
                       ) -> tuple[sp.csr_matrix, np.ndarray]:
    """K with constrained rows/columns zeroed and s on their diagonal, and its RHS.

    With s = 1 this is the ETH slides' system (1 on the diagonal, ū on the right). The
    solution does not depend on s; with s a typical diagonal entry of K the constrained
    rows carry forces (s·ū), like the others, so an iterative solver's relative residual
    ‖b − Au‖/‖b‖ is unit-consistent instead of mixing displacements with forces (found by
    the scale-invariance study: at E = 1e-3, CG stopped early on the ū rows).

    The entries are zeroed in K's CSR data and then dropped (with any zero K stored),
    which gives the matrix diag(free)·K·diag(free) + s·diag(constrained) exactly, ~10×
    faster than forming those products. overwrite_K: do it in K's own arrays instead of
    in a copy (K a CSR matrix; its values are overwritten either way, and it is the
    returned matrix unless a constrained dof stores no diagonal entry, when a new one with
    that entry is returned): the oracle's assembly phase saves a matrix-sized copy that a
    fresh process would pay to fault in. ``stiffness_product`` recovers K u from the
    result and K's constrained rows.
    """
    if not (overwrite_K and sp.isspmatrix_csr(K)):
        K = sp.csr_matrix(K, copy=True)
    n = K.shape[0]
    constrained = np.zeros(n, dtype=bool)
    constrained[dofs] = True
    prescribed = np.zeros(n)
    prescribed[dofs] = values
    rhs = f - K @ prescribed if np.any(values) else np.array(f, dtype=float)
    rhs[dofs] = scale * values
    K.data[constrained[K.indices]] = 0.0  # the constrained columns
    rows = np.flatnonzero(constrained)
    counts = np.diff(K.indptr)[rows]
    # the stored entries of the constrained rows: their index ranges, concatenated
    entries = np.arange(counts.sum()) + np.repeat(K.indptr[rows] - np.cumsum(counts) + counts,
                                                   counts)
    K.data[entries] = 0.0
    on_diagonal = entries[K.indices[entries] == np.repeat(rows, counts)]
    if on_diagonal.size == rows.size:
        K.data[on_diagonal] = scale
    else:  # a constrained dof without a stored diagonal entry (an unused node): add it
        K = K + sp.diags(scale * constrained.astype(float), format="csr")
    K.eliminate_zeros()
    return K, rhs


def stiffness_product(K_mod: sp.spmatrix, constrained_rows: sp.spmatrix, dofs: np.ndarray,
                      u: np.ndarray) -> np.ndarray:
    """K u from the eliminated matrix and K's constrained rows C = K[dofs], for any u.

    K differs from K_mod only in the constrained rows (C) and columns (Cᵀ, K being
    symmetric): at a free row, (K u)_i = (K_mod u)_i + Σ_c K_ic u_c; at a constrained one,
    (K u)_c = (C u)_c. Where u is 0 at the constrained dofs every term is one ``K @ u``
    sums, to the bit.
    """
    product = K_mod @ u
    if np.any(u[dofs]):
        product += constrained_rows.T @ u[dofs]
    product[dofs] = constrained_rows @ u
    return product


def reactions_from_residual(Ku: np.ndarray, f: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """Reaction forces K u − f_ext at the constrained dofs, zero elsewhere, (n_dofs,)."""
    reactions = np.zeros_like(f)
    reactions[dofs] = Ku[dofs] - f[dofs]
    return reactions


def reactions_from_multipliers(multipliers: np.ndarray, dofs: np.ndarray, n_dofs: int
                               ) -> np.ndarray:
    """A λ_A as a (n_dofs,) vector."""
    reactions = np.zeros(n_dofs)
    reactions[dofs] = multipliers
    return reactions
