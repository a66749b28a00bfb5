"""Scale invariance: the same problem in other units must give the same dimensionless answer.

``scaled_problem`` maps a Problem to lengths × ℓ, Young's modulus × e and stresses × s,
consistently: coordinates ℓx, tractions s·t, body forces (s/ℓ)·f, point loads s·ℓ^(d−1)·F
(the 2D thickness is kept), prescribed displacements (sℓ/e)·ū and the exact solution
ũ(x) = (sℓ/e)·u(x/ℓ). Linear elasticity then gives exactly ũ, so the dimensionless
displacement u·e/(sℓ) and strain energy U·e/(s²ℓ^d) must equal the unscaled ones to
round-off: ``scale_invariance_study`` checks that for every solver in ``SOLVERS`` (the oracle's
three and scikit-fem's direct solve, in-process) over E and ℓ spanning 15 and 12 decades,
and also asks whether the pieces of femcheck that hold tolerances still work at each scale:

- validation (``contracts.validation.validate``) must accept every scaled Problem, and still
  reject one with conflicting Dirichlet values (1 % apart) — as must the oracle's own
  ``contracts.validation.constrained_dofs``;
- a baseline check (``contracts.checks`` tolerance "baseline") of the strain energy must
  still detect a relative change of 1e-6.

Powers of ten are not exact in binary, so scaling itself perturbs K and f at ~1e-16
relative; the differences allowed are those of two direct solves, max(1e-10, ε·κ₁(K_ff))
(femcheck.roundoff.roundoff_tolerance), and for CG the iterative tolerance.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np
import pandas as pd

from femcheck.contracts.problem import ExactSolution, Problem
from femcheck.contracts.solution import Solution

MODULI = (1e-3, 1.0, 1e6, 1e12)
LENGTHS = (1e-6, 1e-3, 1.0, 1e3, 1e6)
RELATIVE_CHANGE = 1e-6  # what a baseline check must still notice
CONFLICT = 1.01  # a second Dirichlet condition prescribing 1 % more


def scaled_problem(problem: Problem, length: float, modulus: float, stress: float = 1.0) -> Problem:
    """The Problem in units where lengths are × ``length``, E × ``modulus``, stresses
    × ``stress``."""
    dim = problem.dim
    displacement = stress * length / modulus
    exact = problem.exact
    if exact is not None:
        exact = ExactSolution(
            lambda x, u=exact.displacement: displacement * u(x / length),
            lambda x, g=exact.gradient: (stress / modulus) * g(x / length))
    return replace(
        problem,
        mesh=replace(problem.mesh, points=problem.mesh.points * length),
        material=replace(problem.material, E=problem.material.E * modulus),
        dirichlet=tuple(replace(d, values=None if d.values is None else d.values * displacement)
                        for d in problem.dirichlet),
        tractions=tuple(replace(t, values=np.asarray(t.values) * stress)
                        for t in problem.tractions),
        body_forces=tuple(replace(b, values=np.asarray(b.values) * stress / length)
                          for b in problem.body_forces),
        point_loads=tuple(replace(p, force=np.asarray(p.force) * stress * length ** (dim - 1))
                          for p in problem.point_loads),
        exact=exact,
        params={**problem.params, "length_scale": length, "modulus_scale": modulus},
    )


def _skfem(problem: Problem) -> Solution:
    from femcheck.adapters.skfem_adapter import SkfemAdapter

    return SkfemAdapter().solve(problem, {"solver": "direct"})


def _reference(**options) -> Callable[[Problem], Solution]:
    from femcheck import reference

    return lambda problem: reference.solve(problem, **options)


SOLVERS: dict[str, tuple[Callable[[Problem], Solution], str]] = {
    # name: (solve, tolerance kind: "direct" → round-off × κ, "iterative" → CG's)
    "reference lagrange+superlu": (_reference(), "direct"),
    "reference elimination+superlu": (_reference(dirichlet="elimination", solver="superlu"),
                                      "direct"),
    "reference elimination+cg": (_reference(dirichlet="elimination", solver="cg+pyamg-sa"),
                                 "iterative"),
    "skfem superlu": (_skfem, "direct"),
}


def dimensionless(problem: Problem, solution: Solution, length: float, modulus: float,
                  stress: float = 1.0) -> tuple[np.ndarray, float]:
    """u·e/(sℓ) and U·e/(s²ℓ^d) of a solution of the scaled problem."""
    u = solution.displacement * modulus / (stress * length)
    return u, solution.strain_energy * modulus / (stress**2 * length**problem.dim)


def validation_outcome(problem: Problem) -> str:
    """"ok", or the error validate raised (the class name and message)."""
    from femcheck.contracts.validation import ProblemError, validate

    try:
        validate(problem)
    except ProblemError as error:
        return f"{type(error).__name__}: {error}"
    return "ok"


def conflict_detection(problem: Problem) -> dict[str, bool | None]:
    """Does validation (and the oracle) still reject Dirichlet values 1 % apart at this scale?
    None when the Problem has no nonzero prescribed values to duplicate."""
    from femcheck.contracts.validation import ConflictingDirichlet, constrained_dofs, validate

    condition = next((d for d in problem.dirichlet
                      if d.values is not None and np.any(d.values)), None)
    if condition is None:
        return {"validation_rejects_conflict": None, "oracle_rejects_conflict": None}
    conflicting = replace(problem, dirichlet=problem.dirichlet + (
        replace(condition, values=condition.values * CONFLICT),))
    outcome = {}
    try:
        validate(conflicting)
        outcome["validation_rejects_conflict"] = False
    except ConflictingDirichlet:
        outcome["validation_rejects_conflict"] = True
    try:
        constrained_dofs(conflicting)
        outcome["oracle_rejects_conflict"] = False
    except ValueError:
        outcome["oracle_rejects_conflict"] = True
    return outcome


def baseline_detects_change(energy: float) -> bool:
    """Whether the default baseline tolerance fails an energy changed by RELATIVE_CHANGE."""
    from femcheck.contracts.checks import make_check

    check = make_check("strain_energy", energy, "baseline", kind="baseline")
    return not check.evaluate(energy * (1.0 + RELATIVE_CHANGE)).passed


#: the study's default (case, level, parameters): a 2D and a 3D problem
STUDY_CASES = (("cantilever", 1, {"L": 4.0, "D": 1.0, "E": 1.0, "P": 1.0}),
               ("cantilever3d", 0, {"E": 1.0, "P": 1.0}))


def scale_invariance_study(cases_and_levels=STUDY_CASES, moduli=MODULI, lengths=LENGTHS,
                           solvers=tuple(SOLVERS)) -> pd.DataFrame:
    """One row per case × E × ℓ × solver: the dimensionless differences to the unscaled
    solve and whether they are within tolerance, plus the validation/baseline probes."""
    from femcheck import cases
    from femcheck.contracts.checks import tolerance
    from femcheck.reference import error_norms
    from femcheck.roundoff import roundoff_tolerance
    from femcheck.runner import equilibrium_residual

    rows = []
    for name, level, params in cases_and_levels:
        base = cases.build(name, level, **params)
        direct_tolerance, _ = roundoff_tolerance(base)
        allowed = {"direct": direct_tolerance,
                   "iterative": tolerance("displacement_iterative").atol}
        references = {s: SOLVERS[s][0](base) for s in solvers}
        base_errors = ({s: _l2_relative(error_norms(base, sol.displacement))
                        for s, sol in references.items()}
                       if base.exact is not None else {})
        for modulus in moduli:
            for length in lengths:
                problem = scaled_problem(base, length, modulus)
                common = {"case": name, "E": params.get("E", 1.0) * modulus, "length_scale": length,
                          "validation": validation_outcome(problem), **conflict_detection(problem)}
                for solver in solvers:
                    solve, kind = SOLVERS[solver]
                    row = {**common, "solver": solver, "tolerance": allowed[kind]}
                    try:
                        solution = solve(problem)
                    except Exception as error:  # a solver that breaks at this scale is a finding
                        rows.append({**row, "passed": False,
                                     "error": f"{type(error).__name__}: {error}"})
                        continue
                    u, energy = dimensionless(problem, solution, length, modulus)
                    u0, energy0 = dimensionless(base, references[solver], 1.0, 1.0)
                    difference = np.abs(u - u0).max() / np.abs(u0).max()
                    row["max_rel_displacement_diff"] = float(difference)
                    row["rel_energy_diff"] = abs(energy - energy0) / abs(energy0)
                    row["equilibrium"] = equilibrium_residual(problem, solution.reactions)
                    row["iterations"] = solution.solver.iterations
                    row["base_iterations"] = references[solver].solver.iterations
                    if base.exact is not None:
                        errors = _l2_relative(error_norms(problem, solution.displacement))
                        base_error = base_errors[solver]
                        row["rel_l2_error_diff"] = abs(errors - base_error) / base_error
                    row["baseline_detects_1e-6"] = baseline_detects_change(solution.strain_energy)
                    row["passed"] = bool(
                        common["validation"] == "ok"
                        and row["max_rel_displacement_diff"] <= allowed[kind]
                        and row["rel_energy_diff"] <= allowed[kind]
                        and row.get("rel_l2_error_diff", 0.0) <= allowed[kind])
                    rows.append(row)
    return pd.DataFrame(rows)


def _l2_relative(norms: dict[str, float]) -> float:
    return norms["l2"] / norms["l2_exact"]
