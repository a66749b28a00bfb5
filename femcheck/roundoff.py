"""How much round-off two correct direct solves of one system may differ by.

A backward-stable direct solve of K_ff u = b has a relative forward error of about
ε·κ(K_ff). Two codes that assemble the identical K and factorise it differently (SuperLU,
MUMPS, another ordering) therefore agree to ε·κ, not to a fixed number: 1e-10 covers
κ ≤ ~5e5 (the default suite), a slender beam (κ ≈ 4e6) needs more. The estimate is the
1-norm condition number of the oracle's K restricted to the free dofs, ‖K_ff‖₁·‖K_ff⁻¹‖₁
with ‖K_ff⁻¹‖₁ from Higham's estimator (scipy's onenormest, a few solves with one LU).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femcheck.contracts.problem import Problem

# The fixed floor: identical discretisation + direct solve, κ small.
ROUND_OFF = 1e-10
# Above this size one more LU factorisation costs too much for a tolerance; keep the floor.
MAX_DOFS = 200_000


def free_stiffness(problem: Problem) -> sp.csc_matrix:
    """The oracle's K with the Dirichlet rows and columns removed."""
    from femcheck.contracts.validation import constrained_dofs
    from femcheck.reference import stiffness_matrix

    K = stiffness_matrix(problem).tocsc()
    dofs, _ = constrained_dofs(problem)
    free = np.setdiff1d(np.arange(K.shape[0]), dofs)
    return K[free][:, free]


def condition_estimate(problem: Problem) -> float | None:
    """κ₁(K_ff) (an estimate, within a small factor of the true value), or None when the
    problem is too large to afford one more factorisation."""
    if problem.n_dofs > MAX_DOFS:
        return None
    return one_norm_condition(free_stiffness(problem))


def one_norm_condition(K: sp.spmatrix) -> float:
    """κ₁(K) = ‖K‖₁·‖K⁻¹‖₁, ‖K⁻¹‖₁ by Higham's estimator with one LU (seeded)."""
    K = sp.csc_matrix(K)
    lu = spla.splu(K)
    inverse = spla.LinearOperator(K.shape, matvec=lu.solve,
                                  rmatvec=lambda x: lu.solve(x, trans="T"), dtype=float)
    # onenormest starts from random vectors: seed it (and restore the caller's generator)
    # so the same problem always gets the same tolerance; t = 4 columns make the lower
    # bound tighter than the default 2.
    state = np.random.get_state()
    try:
        np.random.seed(0)
        return float(spla.onenormest(K) * spla.onenormest(inverse, t=4))
    finally:
        np.random.set_state(state)


def roundoff_tolerance(problem: Problem) -> tuple[float, str]:
    """max(1e-10, ε·κ₁(K_ff)) and the reason, for differences between direct solves."""
    kappa = condition_estimate(problem)
    if kappa is None:
        return ROUND_OFF, ("direct solves agree to round-off "
                           f"(κ not estimated above {MAX_DOFS} dofs)")
    bound = np.finfo(float).eps * kappa
    if bound <= ROUND_OFF:
        return ROUND_OFF, f"direct solves agree to round-off (ε·κ₁ = {bound:.1e} ≤ 1e-10)"
    return bound, f"direct solves agree to ε·κ₁(K_ff) = {bound:.1e} (κ₁ ≈ {kappa:.2e})"
