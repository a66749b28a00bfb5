"""The oracle's linear solvers: SuperLU (direct) and CG preconditioned by pyamg SA-AMG.

Both return the solution and a SolverInfo whose residual is the true final relative
residual ‖b − Ax‖/‖b‖, recomputed after the solve (not the solver's own estimate).
"""

from __future__ import annotations

import inspect

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femcheck.contracts.solution import SolverInfo

# A direct solve of a non-singular system leaves ~κ·1e-16; far above that, it did not solve
# it (a numerically singular K, e.g. a body free to move rigidly, still factors).
DIRECT_RESIDUAL_LIMIT = 1e-6


def relative_residual(A: sp.spmatrix, x: np.ndarray, b: np.ndarray) -> float:
    """‖b − Ax‖/‖b‖ (absolute ‖b − Ax‖ when b = 0)."""
    norm_b = float(np.linalg.norm(b))
    norm_r = float(np.linalg.norm(b - A @ x))
    return norm_r / norm_b if norm_b > 0 else norm_r


def _check_finite(x: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(x)):
        bad = int(np.argmax(~np.isfinite(x)))
        raise FloatingPointError(
            f"{what} produced non-finite values (first at unknown {bad}); the system is "
            f"singular or ill-posed: is the body fully constrained against rigid motion?")


def direct_solve(A: sp.spmatrix, b: np.ndarray) -> tuple[np.ndarray, SolverInfo]:
    """Sparse LU (SuperLU via scipy's splu); works for K and the indefinite saddle system."""
    try:
        x = spla.splu(sp.csc_matrix(A)).solve(b)
    except RuntimeError as error:  # SuperLU reports an exactly singular factor this way
        raise FloatingPointError(
            f"SuperLU failed ({error}); the system is singular: is the body fully "
            f"constrained against rigid motion?") from error
    _check_finite(x, "SuperLU")
    residual = relative_residual(A, x, b)
    if residual > DIRECT_RESIDUAL_LIMIT:
        raise FloatingPointError(
            f"SuperLU left a relative residual of {residual:.2e}: the system is singular or "
            f"nearly so; is the body fully constrained against rigid motion?")
    return x, SolverInfo(name="superlu", residual=residual)


#: pyamg smoothed-aggregation settings for elasticity, measured on cantilever3d (rtol 1e-8):
#: dropping couplings below 2 % of the diagonal in the strength graph takes CG from 24-41
#: iterations (growing from 1e4 to 1e6 dofs) to 20-23 (flat), and halves the time at 1e6;
#: the rigid-body candidates need no extra relaxation ("improve_candidates") here; 0.1
#: would drop too much (250 iterations). The matrix goes in as BSR with one block per node,
#: so that aggregates hold whole nodes. Used in 3D only, where it was measured: in 2D
#: (femcheck.stress's stretched-cell series) it changes the iterations from 7, 21, 67 to
#: 7, 21, 18 at aspect ratios 1, 4, 16, which that study's trend does not expect.
AMG_SETTINGS_3D = {"strength": ("symmetric", {"theta": 0.02}), "improve_candidates": None}

#: The 3D V-cycle's smoother (pre and post, every level): one symmetric point Gauss-Seidel
#: sweep on each level's matrix as CSR. pyamg relaxes a BSR level with its 3×3 block
#: Gauss-Seidel, twice as dear per sweep as the point sweep on the same matrix in CSR, for
#: the same iteration count within one or two (docs/decisions.md, benchmarks/amg_settings.py).
RELAXATION_3D = ("gauss_seidel", {"sweep": "symmetric"})


def amg_hierarchy(A: sp.spmatrix, near_nullspace: np.ndarray, blocksize: int = 1):
    """pyamg smoothed aggregation of SPD A with the near-null space B (AMG_SETTINGS_3D
    for 3 dofs per node, pyamg's defaults otherwise).

    In 3D the hierarchy is built on BSR (aggregates of whole nodes) and then relaxed on
    CSR (RELAXATION_3D): every level's matrix is converted once, the finest is A itself.
    """
    import pyamg

    A = sp.csr_matrix(A)
    blocked = blocksize > 1 and A.shape[0] % blocksize == 0
    relaxed_on_csr = blocked and blocksize == 3
    settings = AMG_SETTINGS_3D if blocksize == 3 else {}
    if relaxed_on_csr:  # the point smoother takes its level's matrix when called: CSR below
        settings = {**settings, "presmoother": RELAXATION_3D, "postsmoother": RELAXATION_3D}
    # pyamg starts its spectral-radius estimates (the prolongation smoother's ω) from
    # np.random.rand: a fixed start makes the same A give the same hierarchy, so the
    # oracle's iterative solve is repeatable to the last bit; the caller's stream is kept.
    caller_state = np.random.get_state()
    np.random.seed(0)
    try:
        hierarchy = pyamg.smoothed_aggregation_solver(
            sp.bsr_matrix(A, blocksize=(blocksize, blocksize)) if blocked else A,
            B=near_nullspace, symmetry="hermitian", **settings)
    finally:
        np.random.set_state(caller_state)
    if relaxed_on_csr:
        hierarchy.levels[0].A = A
        for level in hierarchy.levels[1:]:
            level.A = level.A.tocsr()
    return hierarchy


def v_cycle(hierarchy) -> spla.LinearOperator:
    """One V-cycle of a pyamg hierarchy from a zero initial guess, as a preconditioner.

    The cycle of pyamg's own (``hierarchy.aspreconditioner``), without its stopping test:
    that runs pyamg's solve loop for one cycle, which forms the residual's norm before and
    after it, two more matrix-vector products on the finest level for every application
    (~20 % of a CG iteration at 1e5 dofs). Per level: pre-smooth, restrict the residual,
    correct by the coarser level's cycle, post-smooth; the coarsest level solved directly.
    """
    levels = hierarchy.levels

    def cycle(level: int, b: np.ndarray) -> np.ndarray:
        if level == len(levels) - 1:
            return hierarchy.coarse_solver(levels[level].A, b)
        here = levels[level]
        x = np.zeros_like(b)
        here.presmoother(here.A, x, b)
        x += here.P @ cycle(level + 1, here.R @ (b - here.A @ x))
        here.postsmoother(here.A, x, b)
        return x

    finest = levels[0].A
    return spla.LinearOperator(finest.shape, matvec=lambda b: cycle(0, np.ravel(b)),
                               dtype=finest.dtype)


def cg_amg_solve(A: sp.spmatrix, b: np.ndarray, near_nullspace: np.ndarray,
                 rtol: float = 1e-10, maxiter: int = 2000, blocksize: int = 1
                 ) -> tuple[np.ndarray, SolverInfo]:
    """CG on SPD A, preconditioned by one V-cycle of pyamg smoothed aggregation.

    ``near_nullspace`` (n, k) is given to pyamg as B: the rigid-body modes, without which
    SA-AMG converges poorly for elasticity. ``blocksize``: dofs per node (node-major
    numbering), so that aggregates keep a node's components together.
    """
    A = sp.csr_matrix(A)
    hierarchy = amg_hierarchy(A, near_nullspace, blocksize)
    preconditioner = v_cycle(hierarchy)
    iterations = 0

    def count(_):
        nonlocal iterations
        iterations += 1

    # scipy ≥ 1.12 calls the relative tolerance rtol; 1.10 (Debian) calls it tol
    tolerance = "rtol" if "rtol" in inspect.signature(spla.cg).parameters else "tol"
    # converged: CG says so and the true residual is within 2×rtol (the recursive residual
    # CG tests drifts from the true one by rounding)
    x, status = spla.cg(A, b, M=preconditioner, maxiter=maxiter, callback=count,
                        atol=0.0, **{tolerance: rtol})
    _check_finite(x, "CG")
    residual = relative_residual(A, x, b)
    return x, SolverInfo(name="cg+pyamg-sa", iterations=iterations, residual=residual,
                         converged=bool(status == 0 and residual <= 2.0 * rtol), rtol=rtol)
