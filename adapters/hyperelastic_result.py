"""The Solution of a hyperelastic solve through a framework, from its load steps: the last
step's equilibrium is the result, every step's displacement and reactions are kept for the
step-by-step comparison (femcheck.nonlinear_steps)."""

from __future__ import annotations

import numpy as np

from contracts.problem import Problem
from contracts.solution import LoadStep, Solution, SolverInfo


def stepped_solution(adapter: str, problem: Problem, steps: list[LoadStep],
                     displacements: list[np.ndarray], reactions: list[np.ndarray],
                     solver: SolverInfo, timings: dict[str, float],
                     versions: dict[str, str], law: str) -> Solution:
    """``displacements``/``reactions``: (n_nodes, dim) per step, in the Problem's node order."""
    return Solution(
        adapter=adapter, case=problem.name, level=problem.level,
        displacement=displacements[-1], strain_energy=steps[-1].strain_energy,
        external_work=steps[-1].external_work, reactions=reactions[-1],
        solver=solver, timings=timings, n_dofs=problem.n_dofs, versions=versions,
        extra={"law": law}, steps=steps, step_displacements=np.stack(displacements),
        step_reactions=np.stack(reactions))
