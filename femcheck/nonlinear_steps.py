"""Nonlinear (hyperelastic) results judged step by step against the oracle, and diagnosed.

Every code solves the identical Problem through the same load factors, so after each step
the equilibria must agree: displacement (max nodal difference over the oracle's max),
strain energy and reactions. The tolerance follows from Newton's stopping rule: each code
stops at ‖r‖ ≤ NEWTON_RTOL × its force scale, which leaves a displacement error of at
most about κ₁(K_T)·NEWTON_RTOL relative, K_T the oracle's tangent on the free dofs at the
final state (its conditioning, estimated like femcheck.roundoff's); never below the
linear solves' round-off floor 1e-10. The Newton iterations of each step are reported
side by side (they differ with each code's strategy; they are not checked).

The diagnosis names the mismatches users hit: another energy (StVK against Neo-Hookean),
a linear solve labelled nonlinear (its steps are λ·u_linear, and its difference to the
oracle grows as the load squared), or another plane mode: a 2D code that uses the plane-
stress λ* = 2λμ/(λ + 2μ) in the plane-strain kinematics (what "plane stress" means in
most hand-written hyperelastic forms) where the Problem says plane strain.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution
from femcheck.contracts.solver_choice import NEWTON_RTOL
from femcheck.result_rows import StepDifference

#: the floor of the tolerance: linear direct solves agree to it (femcheck.roundoff)
ROUND_OFF = 1e-10
#: a re-solve "matches" a candidate when it explains it this well (far below any law's
#: difference at these loads, far above Newton's tolerance)
MATCH = 1e-6


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = float(np.abs(b).max())
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a - b).max())


def step_comparison(problem: Problem, solution: Solution, oracle: Solution) -> StepDifference:
    """The worst per-step differences of ``solution`` to the oracle, Newton's tolerance and
    both codes' iterations per step; ValueError when the steps are missing or are other
    load factors."""
    if solution.step_displacements is None or not solution.steps:
        raise ValueError("no per-step results: a nonlinear Problem needs the equilibrium "
                         "after every load step")
    mine = [step.load_factor for step in solution.steps]
    theirs = [step.load_factor for step in oracle.steps]
    if not np.allclose(mine, theirs, rtol=1e-14, atol=0.0):
        raise ValueError(f"load factors {mine} are not the Problem's {theirs}")
    displacement = max(_relative(u, v) for u, v in zip(solution.step_displacements,
                                                       oracle.step_displacements))
    energy = max(abs(a.strain_energy - b.strain_energy) / abs(b.strain_energy)
                 for a, b in zip(solution.steps, oracle.steps))
    reactions = None
    if solution.step_reactions is not None and oracle.step_reactions is not None:
        reactions = max(_relative(r, s) for r, s in zip(solution.step_reactions,
                                                        oracle.step_reactions))
    tolerance, reason = newton_tolerance(problem, oracle)
    return StepDifference(
        max_relative=displacement, energy_relative=energy, reaction_relative=reactions,
        iterations=",".join(str(step.iterations) for step in solution.steps),
        oracle_iterations=",".join(str(step.iterations) for step in oracle.steps),
        tolerance=tolerance, tolerance_reason=reason)


def newton_tolerance(problem: Problem, oracle: Solution) -> tuple[float, str]:
    """max(1e-10, κ₁(K_T,ff) · NEWTON_RTOL) and its reason (K_T at the oracle's last step)."""
    from femcheck.contracts.validation import constrained_dofs
    from femcheck.reference.nonlinear import hyperelastic_body
    from femcheck.roundoff import one_norm_condition

    K = hyperelastic_body(problem).hessian(oracle.displacement.ravel()).tocsc()
    dofs, _ = constrained_dofs(problem)
    free = np.setdiff1d(np.arange(K.shape[0]), dofs)
    kappa = one_norm_condition(K[free][:, free])
    bound = max(ROUND_OFF, kappa * NEWTON_RTOL)
    return bound, (f"Newton stops at ‖r‖ ≤ {NEWTON_RTOL:g}·(force scale) in every code: "
                   f"displacements agree to κ₁(K_T)·{NEWTON_RTOL:g} = {kappa * NEWTON_RTOL:.1e} "
                   f"(κ₁ ≈ {kappa:.1e} at the last step), at least {ROUND_OFF:g}")


def diagnose_nonlinear(problem: Problem, solution: Solution, oracle: Solution) -> str | None:
    """A sentence naming the mismatch, if the candidate is another law's solution."""
    from femcheck.reference import solve
    from femcheck.reference.nonlinear import solve_nonlinear

    u = solution.displacement
    linear = solve(replace(problem, material=replace(problem.material, law="linear"),
                           load_steps=()), dirichlet="elimination").displacement
    if _relative(u, linear) <= MATCH:
        growth = ""
        if solution.step_displacements is not None and len(solution.steps) >= 2:
            loads = np.array([step.load_factor for step in solution.steps])
            gaps = [np.abs(a - b).max() for a, b in zip(solution.step_displacements,
                                                        oracle.step_displacements)]
            slope = float(np.polyfit(np.log(loads), np.log(gaps), 1)[0])
            growth = f"; its difference to the oracle grows as load^{slope:.1f}"
        return (f"a linear solve labelled nonlinear: the displacement is the linear model's "
                f"(to {_relative(u, linear):.0e}), not {problem.material.law}'s{growth}")
    other = {"stvk": "neo_hookean", "neo_hookean": "stvk"}[problem.material.law]
    try:
        alternative = solve_nonlinear(problem, law=other).displacement
    except FloatingPointError:  # the other law fails here (an inverted element): not it
        alternative = None
    if alternative is not None and _relative(u, alternative) <= MATCH:
        return (f"solved with the {other} energy instead of {problem.material.law} (matches the "
                f"oracle's {other} solve to {_relative(u, alternative):.0e})")
    if problem.dim == 2 and problem.material.plane == "strain":
        try:
            plane_stress = solve_nonlinear(plane_stress_equivalent(problem)).displacement
        except FloatingPointError:
            return None
        if _relative(u, plane_stress) <= MATCH:
            return (f"computed in plane stress, not the Problem's plane strain: the displacement "
                    f"is the oracle's with the plane-stress λ* = 2λμ/(λ+2μ) (to "
                    f"{_relative(u, plane_stress):.0e}); {problem.material.law} in 2D here is "
                    "plane strain (E₃₃ = 0, the 3D λ)")
    return None


def plane_stress_equivalent(problem: Problem) -> Problem:
    """The plane-strain Problem whose Lamé parameters are plane stress's (λ*, μ): E' =
    E(1 + 2ν)/(1 + ν)², ν' = ν/(1 + ν) give μ' = μ and λ' = 2λμ/(λ + 2μ) = νE/(1 − ν²)."""
    E, nu = problem.material.E, problem.material.nu
    material = replace(problem.material, E=E * (1.0 + 2.0 * nu) / (1.0 + nu) ** 2,
                       nu=nu / (1.0 + nu))
    return replace(problem, material=material)
