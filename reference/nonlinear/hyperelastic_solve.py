"""solve_nonlinear(problem) → Solution: the oracle's hyperelastic static solve, step by step.

Loads are dead loads (the reference-configuration f_ext of reference.loads) and, like the
prescribed displacements, are scaled by each of the Problem's load factors in turn
(``Problem.load_steps``, (1.0,) when empty). The Solution holds the equilibrium after
every step (displacement, strain energy U, external work λ f_extᵀu, reactions ∇U − λ f_ext
at the constrained dofs, Newton's residual and energy history); its ``displacement`` is
the last step's.
"""

from __future__ import annotations

import time

import numpy as np
import scipy

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import LoadStep, Solution, SolverInfo, peak_memory_mb
from femcheck.contracts.validation import checked_load_steps, constrained_dofs
from femcheck.reference.loads import external_force
from femcheck.reference.nonlinear.energy_assembly import hyperelastic_body
from femcheck.reference.nonlinear.newton import LoadPath, NewtonSettings, solve_load_steps


def solve_nonlinear(problem: Problem, settings: NewtonSettings = NewtonSettings(),
                    law: str | None = None) -> Solution:
    """Newton's method on the Problem's hyperelastic energy at each load step.

    ``law`` overrides the material's (diagnoses compare StVK with Neo-Hookean, or the
    linear law solved the same way). Raises InvertedElement (naming the element and the
    load factor), NewtonFailure, or InvalidLoadSteps instead of returning a wrong answer.
    """
    n_nodes, dim = problem.mesh.n_nodes, problem.dim
    timings = {}
    start = time.perf_counter()
    body = hyperelastic_body(problem, law)
    dofs, values = constrained_dofs(problem)
    force = external_force(problem)
    path = LoadPath(force, dofs, values)
    steps = checked_load_steps(problem.load_steps)
    timings["assembly"] = time.perf_counter() - start

    start = time.perf_counter()
    results = solve_load_steps(body, path, steps, settings)
    timings["solve"] = time.perf_counter() - start

    start = time.perf_counter()
    records, reactions = [], []
    for result in results:
        residual = body.gradient(result.u) - result.load_factor * force
        reaction = np.zeros_like(residual)
        reaction[dofs] = residual[dofs]
        reactions.append(reaction.reshape(n_nodes, dim))
        records.append(LoadStep(
            load_factor=result.load_factor, iterations=result.iterations,
            strain_energy=body.energy(result.u),
            external_work=float(result.load_factor * force @ result.u),
            residuals=result.residuals, energies=result.energies, order=result.order))
    timings["postprocess"] = time.perf_counter() - start

    last = results[-1]
    return Solution(
        adapter="reference", case=problem.name, level=problem.level,
        displacement=last.u.reshape(n_nodes, dim), strain_energy=records[-1].strain_energy,
        external_work=records[-1].external_work, reactions=reactions[-1],
        solver=SolverInfo(name="newton+superlu", iterations=sum(r.iterations for r in results),
                          residual=last.relative_residual, converged=True, rtol=settings.rtol),
        timings=timings, peak_memory_mb=peak_memory_mb(), n_dofs=n_nodes * dim,
        versions={"numpy": np.__version__, "scipy": scipy.__version__},
        extra={"law": body.law.name, "dirichlet": "elimination"},
        steps=records, step_displacements=np.stack([r.u.reshape(n_nodes, dim) for r in results]),
        step_reactions=np.stack(reactions),
    )
