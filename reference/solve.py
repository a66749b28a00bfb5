"""solve(problem) → Solution: the oracle's static linear-elasticity solve, end to end.

Phases (timed): "assembly" (K, f_ext, Dirichlet data), "solve" (the linear system), and
"postprocess" (strain energy, external work, reactions). See reference.postprocess for
the energy convention and reference.constraints for the two Dirichlet methods.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pyamg
import scipy
import scipy.sparse as sp

from femcheck.contracts.problem import Problem
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.solution import Solution, peak_memory_mb
from femcheck.contracts.solver_choice import prefers_direct
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference import constraints, postprocess
from femcheck.reference.assembly import stiffness_blocks
from femcheck.reference.linear_solvers import cg_amg_solve, direct_solve
from femcheck.reference.loads import external_force

SOLVERS = ("auto", "superlu", "cg+pyamg-sa")
DIRICHLET_METHODS = ("lagrange", "elimination")


def _choose_solver(solver: str, dirichlet: str, n_dofs: int, dim: int) -> str:
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if dirichlet not in DIRICHLET_METHODS:
        raise ValueError(f"dirichlet must be one of {DIRICHLET_METHODS}, got {dirichlet!r}")
    if solver == "auto":
        # the saddle-point system is indefinite: CG cannot solve it
        # (SuperLU up to contracts.solver_choice's limit, CG + AMG above it)
        direct = dirichlet == "lagrange" or prefers_direct(n_dofs, dim)
        return "superlu" if direct else "cg+pyamg-sa"
    if solver == "cg+pyamg-sa" and dirichlet == "lagrange":
        raise ValueError("cg+pyamg-sa needs an SPD matrix: use dirichlet='elimination'")
    return solver


@dataclass(frozen=True)
class StaticSystem:
    """What the "assembly" phase produces: f_ext, the constrained dofs, the scale s of the
    constraint rows, the system A x = b to solve (saddle point or eliminated) and K's
    constrained rows. K itself is kept for the saddle point only: elimination forms A in
    K's own arrays (a second 9.7e6-entry matrix at 2e5 dofs is 117 MB for a fresh process
    to fault in), and ``stiffness_times`` recovers K u exactly from A and those rows."""

    f: np.ndarray
    dofs: np.ndarray
    scale: float
    A: sp.spmatrix
    b: np.ndarray
    constrained_rows: sp.csr_matrix
    K: sp.csr_matrix | None

    def stiffness_times(self, u: np.ndarray) -> np.ndarray:
        """K u for a flat node-major u."""
        if self.K is not None:
            return self.K @ u
        return constraints.stiffness_product(self.A, self.constrained_rows, self.dofs, u)


def static_system(problem: Problem, dirichlet: str = "lagrange") -> StaticSystem:
    """The oracle's assembly phase, as ``solve`` times it (benchmarks call it too)."""
    pattern, blocks = stiffness_blocks(problem)
    K = pattern.to_csr(blocks)
    f = external_force(problem)
    dofs, values = constrained_dofs(problem)
    scale = constraints.constraint_scale(K, pattern.diagonal(blocks))
    del blocks  # freed before the constrained system: a lower peak of memory
    constrained_rows = K[dofs]
    if dirichlet == "lagrange":
        A, b = constraints.lagrange_system(K, f, dofs, values, scale)
        return StaticSystem(f, dofs, scale, A, b, constrained_rows, K)
    A, b = constraints.elimination_system(K, f, dofs, values, scale, overwrite_K=True)
    return StaticSystem(f, dofs, scale, A, b, constrained_rows, None)


def solve(problem: Problem, dirichlet: str = "lagrange", solver: str = "auto",
          rtol: float = 1e-10) -> Solution:
    """Solve K u = f_ext with the Problem's Dirichlet conditions.

    dirichlet: "lagrange" (saddle point, reactions = multipliers) or "elimination"
        (reactions = K u − f_ext at the constrained dofs).
    solver: "superlu", "cg+pyamg-sa" (elimination only; ``rtol`` is its relative
        tolerance) or "auto" (SuperLU with Lagrange or up to
        contracts.solver_choice.DIRECT_SOLVE_LIMIT[dim] dofs, else CG+AMG).
    Returns a Solution with displacement and reactions as (n_nodes, dim) arrays.
    Raises FloatingPointError if the solve is singular or gives non-finite values.
    """
    n_nodes, dim = problem.mesh.n_nodes, problem.dim
    n_dofs = n_nodes * dim
    method = _choose_solver(solver, dirichlet, n_dofs, problem.dim)
    timings = {}

    start = time.perf_counter()
    system = static_system(problem, dirichlet)
    f, dofs, scale = system.f, system.dofs, system.scale
    timings["assembly"] = time.perf_counter() - start

    start = time.perf_counter()
    if method == "superlu":
        x, info = direct_solve(system.A, system.b)
    else:
        x, info = cg_amg_solve(system.A, system.b, rigid_body_modes(problem.mesh.points), rtol=rtol,
                               blocksize=dim)
    timings["solve"] = time.perf_counter() - start

    start = time.perf_counter()
    u = x[:n_dofs]
    Ku = system.stiffness_times(u)
    if dirichlet == "lagrange":
        reactions = constraints.reactions_from_multipliers(scale * x[n_dofs:], dofs, n_dofs)
    else:
        reactions = constraints.reactions_from_residual(Ku, f, dofs)
    energy = postprocess.strain_energy(Ku, u)
    work = postprocess.external_work(f, u)
    timings["postprocess"] = time.perf_counter() - start

    return Solution(
        adapter="reference", case=problem.name, level=problem.level,
        displacement=u.reshape(n_nodes, dim), strain_energy=energy, external_work=work,
        reactions=reactions.reshape(n_nodes, dim), solver=info, timings=timings,
        peak_memory_mb=peak_memory_mb(), n_dofs=n_dofs,
        versions={"numpy": np.__version__, "scipy": scipy.__version__, "pyamg": pyamg.__version__},
        extra={"dirichlet": dirichlet, "n_constrained": int(dofs.size)},
    )
