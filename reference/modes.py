"""Natural frequencies and the spectrum of the damped first-order system.

``natural_frequencies``: K φ = ω² M φ on the free dofs (the Dirichlet dofs removed, which is
the constrained problem when the prescribed values are zero), by scipy's eigsh in
shift-invert mode about σ = 0 (the lowest modes converge fastest there and keep their full
relative precision), consistent or lumped mass. Modes are M-orthonormal and returned at the
Problem's nodes (zero at the constrained dofs).

``damped_eigenvalues``: the eigenvalues κ of ẏ = [[0, I], [−M⁻¹K, −M⁻¹C]] y on the free
dofs, from the generalized problem [[0, I], [−K, −C]] y = κ [[I, 0], [0, M]] y (dense; for
small meshes: explicit-Euler stability is |1 + hκ| < 1 for every κ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg as spla

from femcheck.contracts.problem import Problem
from femcheck.contracts.rigid_modes import free_rigid_body_motions
from femcheck.reference.dynamics import dynamic_system

#: Above this many free dofs the dense damped eigenproblem (2n × 2n) is refused.
DENSE_LIMIT = 3000


@dataclass(frozen=True)
class Modes:
    """ω (rad/time, ascending) and the M-orthonormal mode shapes (n_modes, n_nodes, dim)."""

    omega: np.ndarray
    shapes: np.ndarray
    mass: str

    @property
    def frequencies(self) -> np.ndarray:
        """f = ω/2π (cycles per time)."""
        return self.omega / (2.0 * np.pi)


def natural_frequencies(problem: Problem, n_modes: int = 6, mass: str = "consistent",
                        sigma: float = 0.0) -> Modes:
    """The ``n_modes`` lowest ω of K φ = ω² M φ with the Dirichlet dofs removed.

    Shift-invert about ``sigma`` ≤ 0: the eigenvalues θ = 1/(ω² − σ) of (K − σM)⁻¹M are
    found, the largest first, so the lowest ω² come out to full relative precision (a plain
    eigh of (K, M) resolves them only to ε·ω²_max). sigma = 0 factorises K_ff itself, so the
    Problem must be fixed against rigid motion; a free body needs sigma < 0. Small systems
    (≤ 200 free dofs, or n_modes close to their number) are solved densely, in the same
    inverted form.
    """
    system = dynamic_system(problem, mass)
    free = system.free
    if not isinstance(n_modes, int) or not 1 <= n_modes <= free.size:
        raise ValueError(f"n_modes = {n_modes!r} must be an integer in 1..{free.size} "
                         "(the number of free dofs)")
    if not (np.isfinite(sigma) and sigma <= 0):
        raise ValueError(f"sigma = {sigma!r} must be ≤ 0 (a shift below the spectrum)")
    if sigma == 0:
        constrained = system.constrained
        _, free_motions = free_rigid_body_motions(problem.mesh.points, problem.mesh.cells,
                                                  constrained // system.dim,
                                                  constrained % system.dim)
        if free_motions:
            motions = "; ".join(", ".join(words) for words in free_motions.values())
            raise ValueError(f"the Dirichlet conditions leave rigid-body motions free "
                             f"({motions}), so K_ff is singular at sigma = 0 (the body is "
                             "free to move rigidly); pass sigma < 0")
    K = system.K[free][:, free].tocsc()
    M = system.M[free][:, free].tocsc()
    try:
        if n_modes >= free.size - 1 or free.size <= 200:
            theta, vectors = scipy.linalg.eigh(
                M.toarray(), (K - sigma * M).toarray(),
                subset_by_index=(free.size - n_modes, free.size - 1))
            values = sigma + 1.0 / theta
        else:
            values, vectors = spla.eigsh(K, k=n_modes, M=M, sigma=sigma, which="LM")
    except (RuntimeError, np.linalg.LinAlgError) as error:  # singular / not definite
        raise ValueError(f"K − σM is singular or indefinite for σ = {sigma} ({error}): is "
                         "the body free to move rigidly? then pass sigma < 0") from None
    order = np.argsort(values)
    values, vectors = values[order], vectors[:, order]
    if values[0] < -1e-8 * abs(values[-1]):
        raise FloatingPointError(f"negative eigenvalue ω² = {values[0]:.3g}: K is not "
                                 "positive semi-definite on the free dofs")
    # eigh(M, K − σM) normalises φᵀ(K − σM)φ = 1: rescale to φᵀMφ = 1
    vectors = vectors / np.sqrt(np.einsum("ik,ik->k", vectors, M @ vectors))
    shapes = np.zeros((n_modes, system.n_dofs))
    shapes[:, free] = vectors.T
    return Modes(omega=np.sqrt(np.clip(values, 0.0, None)),
                 shapes=shapes.reshape(n_modes, system.n_nodes, system.dim), mass=mass)


def damped_eigenvalues(problem: Problem, mass: str = "consistent",
                       damping: tuple[float, float] | None = None) -> np.ndarray:
    """All 2·n_free eigenvalues κ of the (damped) first-order system on the free dofs."""
    system = dynamic_system(problem, mass, damping)
    free = system.free
    if free.size > DENSE_LIMIT:
        raise ValueError(f"{free.size} free dofs: the dense damped eigenproblem is limited "
                         f"to {DENSE_LIMIT}; use a coarser mesh")
    K = system.K[free][:, free].toarray()
    M = system.M[free][:, free].toarray()
    C = np.zeros_like(K) if system.C is None else system.C[free][:, free].toarray()
    identity, zero = np.eye(free.size), np.zeros_like(K)
    operator = np.block([[zero, identity], [-K, -C]])
    weight = np.block([[identity, zero], [zero, M]])
    return scipy.linalg.eigvals(operator, weight)
