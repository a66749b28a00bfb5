"""The Solution of a hyperelastic solve through a framework, from its load steps: the last
step's equilibrium is the result, every step's displacement and reactions are kept for the
step-by-step comparison (femcheck.nonlinear_steps). ``LoadStepRecord`` collects them as a
load-stepped Newton (the shared loop, FElupe's, Nutils') reaches each equilibrium, and
``inverted_element`` names the failure every such solve shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import LoadStep, Solution, SolverInfo, failed, newton_order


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


def inverted_element(adapter: str, problem: Problem, cell: int, load_factor: float,
                     J: float, where: str = "in the equilibrium found") -> Solution:
    """The failed Solution of a step that turned ``cell`` inside out (J = det F ≤ 0, or
    not finite); ``where``: in the equilibrium found, or by the step's prescribed
    displacements."""
    return failed(adapter, problem.name, problem.level,
                  f"element {cell} inverted at load factor {load_factor:g} (J = {J:.3e}) "
                  f"{where}")


@dataclass
class LoadStepRecord:
    """The equilibria of a load-stepped Newton solve, one LoadStep each, with the step's
    displacement and reactions in the Problem's node order."""

    steps: list[LoadStep] = field(default_factory=list)
    displacements: list[np.ndarray] = field(default_factory=list)
    reactions: list[np.ndarray] = field(default_factory=list)
    iterations: int = 0
    final_relative: float = 0.0  # the last step's ‖r_free‖ / scale

    def add(self, load_factor: float, u: np.ndarray, residual: np.ndarray,
            constrained: np.ndarray, dof_of_node: np.ndarray, iterations: int,
            strain_energy: float, external_work: float, residuals: list[float],
            energies: list[float], scale: float) -> None:
        """One equilibrium: ``u`` and the residual f_int − λ f in the framework's dofs
        (the reactions are its values at the ``constrained`` dofs), ``residuals`` the
        Newton history ‖r_free‖ and ``scale`` the stopping rule's."""
        self.iterations += iterations
        self.final_relative = residuals[-1] / scale if scale else 0.0
        reaction = np.zeros(len(u))
        reaction[constrained] = residual[constrained]
        self.displacements.append(u[dof_of_node].copy())
        self.reactions.append(reaction[dof_of_node])
        self.steps.append(LoadStep(
            load_factor=float(load_factor), iterations=iterations,
            strain_energy=strain_energy, external_work=external_work, residuals=residuals,
            energies=energies, order=newton_order(residuals, scale)))

    def solution(self, adapter: str, problem: Problem, solver_name: str, rtol: float,
                 timings: dict[str, float], versions: dict[str, str], law: str) -> Solution:
        """The Solution of every step recorded, converged by the stopping rule at ``rtol``."""
        solver = SolverInfo(name=solver_name, iterations=self.iterations,
                            residual=self.final_relative, converged=True, rtol=rtol)
        return stepped_solution(adapter, problem, self.steps, self.displacements,
                                self.reactions, solver, timings, versions, law)
