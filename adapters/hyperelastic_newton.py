"""The load-stepped Newton loop of the adapters whose framework hands over the hyperelastic
internal force, tangent and energy (scikit-fem, NGSolve, GetFEM, Kratos, MFEM): ψ, P and
the tangent are each adapter's (the framework's own law where it is ours), only the loop
is shared, so that every such code stops by one rule: full Newton steps, halved only while
a trial state inverts an element (Neo-Hookean), converged when ‖r_free‖ ≤ rtol ·
max(‖λ f‖, ‖f_int‖, ‖r_free at the step's start‖), rtol = NEWTON_RTOL (option
"newton_rtol"), or when the residual stalls at round-off below 1e-8 of that scale.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp

from contracts.problem import Problem
from contracts.solution import LoadStep, Solution, SolverInfo, failed, newton_order
from contracts.solver_choice import NEWTON_RTOL

from .assembled_system import LinearSystem

MAX_ITERATIONS = 50
MAX_HALVINGS = 30


@dataclass
class HyperelasticForms:
    """A framework's hyperelastic body in its own dofs: internal force f_int(u) = ∂U/∂u,
    tangent ∂²U/∂u² (sparse), strain energy U(u)."""

    internal_force: Callable[[np.ndarray], np.ndarray]
    tangent: Callable[[np.ndarray], sp.spmatrix]
    strain_energy: Callable[[np.ndarray], float]


def min_jacobian(problem: Problem, displacement: np.ndarray) -> tuple[float, int]:
    """(min over the cells of J = det F, that cell) for a nodal (n_nodes, dim) displacement:
    P1's F is constant per cell, J = det D_s / det D_m."""
    cells, X = problem.mesh.cells, problem.mesh.points
    x = X + displacement

    def edge_determinant(points: np.ndarray) -> np.ndarray:
        corners = points[cells]
        return np.linalg.det(corners[:, :-1] - corners[:, -1:])

    J = edge_determinant(x) / edge_determinant(X)
    cell = int(np.argmin(J))
    return float(J[cell]), cell


def newton_load_steps(problem: Problem, forms: HyperelasticForms, system: LinearSystem,
                      law: str, name: str, solver_name: str, versions: dict[str, str],
                      rtol: float = NEWTON_RTOL) -> Solution:
    """Newton at each of the Problem's load steps; ``system`` holds the framework's load
    vector at the full load and the Dirichlet data in its dofs. Returns the Solution with
    every LoadStep, or a failed one naming the load factor (no convergence, an element
    turned inside out)."""
    from scipy.sparse.linalg import splu

    D, f, nodal = system.constrained, system.f, system.dof_of_node
    free = np.setdiff1d(np.arange(len(f)), D)
    u = np.zeros(len(f))
    steps, states, reactions, total = [], [], [], 0
    final_relative = 0.0
    for load_factor in problem.load_steps or (1.0,):
        u[D] = load_factor * system.prescribed[D]
        J, cell = min_jacobian(problem, u[nodal])
        if law == "neo_hookean" and J <= 0.0:
            return failed(name, problem.name, problem.level,
                          f"element {cell} inverted at load factor {load_factor:g} "
                          f"(J = {J:.3e}) by the step's prescribed displacements")
        residuals, energies, first = [], [], None
        for iteration in range(MAX_ITERATIONS + 1):
            internal = np.asarray(forms.internal_force(u), dtype=float)
            r = internal - load_factor * f
            norm = float(np.linalg.norm(r[free]))
            first = norm if first is None else first
            scale = max(float(np.linalg.norm(load_factor * f)), float(np.linalg.norm(internal)),
                        first)
            residuals.append(norm)
            energies.append(float(forms.strain_energy(u)) - load_factor * float(f @ u))
            stalled = (iteration >= 2 and residuals[-2] <= 1e-8 * scale
                       and norm > 0.5 * residuals[-2])
            if not np.isfinite(norm):
                return failed(name, problem.name, problem.level,
                              f"non-finite residual at load factor {load_factor:g}, "
                              f"Newton iteration {iteration}")
            if norm <= rtol * scale or scale == 0.0 or stalled:
                break
            if iteration == MAX_ITERATIONS:
                return failed(name, problem.name, problem.level,
                              f"Newton did not converge at load factor {load_factor:g} in "
                              f"{MAX_ITERATIONS} iterations (residual {norm:.3e})")
            K = sp.csc_matrix(forms.tangent(u))
            du = np.zeros(len(f))
            du[free] = splu(K[free][:, free].tocsc()).solve(-r[free])
            for _ in range(MAX_HALVINGS):  # halve only while the trial state is inadmissible
                J, cell = min_jacobian(problem, (u + du)[nodal])
                if J > 0.0 or law == "stvk":
                    break
                du *= 0.5
            u = u + du
        J, cell = min_jacobian(problem, u[nodal])
        if J <= 0.0:
            return failed(name, problem.name, problem.level,
                          f"element {cell} inverted at load factor {load_factor:g} "
                          f"(J = {J:.3e}) in the equilibrium found")
        total += iteration
        final_relative = norm / scale if scale else 0.0
        reaction = np.zeros(len(f))
        reaction[D] = r[D]
        states.append(u[nodal].copy())
        reactions.append(reaction[nodal])
        steps.append(LoadStep(
            load_factor=float(load_factor), iterations=iteration,
            strain_energy=float(forms.strain_energy(u)),
            external_work=float(load_factor * f @ u), residuals=residuals, energies=energies,
            order=newton_order(residuals, scale)))

    return Solution(
        adapter=name, case=problem.name, level=problem.level,
        displacement=states[-1], strain_energy=steps[-1].strain_energy,
        external_work=steps[-1].external_work, reactions=reactions[-1],
        solver=SolverInfo(name=solver_name, iterations=total, residual=final_relative,
                          converged=True, rtol=rtol),
        n_dofs=problem.n_dofs, versions=versions, extra={"law": law},
        steps=steps, step_displacements=np.stack(states), step_reactions=np.stack(reactions))
