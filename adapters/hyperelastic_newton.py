"""The load-stepped Newton loop of the adapters whose framework hands over the hyperelastic
internal force, tangent and energy (scikit-fem, NGSolve, GetFEM, Kratos, MFEM): ψ, P and
the tangent are each adapter's (the framework's own law where it is ours), only the loop
is shared, so that every such code stops by one rule: full Newton steps, halved only while
a trial state inverts an element (Neo-Hookean), converged when ‖r_free‖ ≤ rtol ·
max(‖λ f‖, ‖f_int‖, ‖r_free at the step's start‖), rtol = NEWTON_RTOL (option
"newton_rtol"), or when the residual stalls at round-off below 1e-8 of that scale.
``timed_hyperelastic_solve`` runs such a solve in its timed phases (mesh, assembly, solve)
with the framework's own parts passed in, as ``assembled_system.timed_solve`` does for
the linear path.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution, failed
from femcheck.contracts.solver_choice import NEWTON_RTOL

from .assembled_system import LinearSystem, linear_system
from .hyperelastic_result import LoadStepRecord, inverted_element
from .lame import lame_parameters, thickness

Model = TypeVar("Model")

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


def newton_stopped(residuals: list[float], scale: float, rtol: float) -> bool:
    """The stopping rule every code shares, on the history ‖r_free‖ of a step's iterates
    (the last is the current one's): ‖r_free‖ ≤ rtol · scale, or a stall at round-off
    (the previous residual already below 1e-8 · scale and this one not halving it)."""
    norm = residuals[-1]
    stalled = (len(residuals) >= 3 and residuals[-2] <= 1e-8 * scale
               and norm > 0.5 * residuals[-2])
    return bool(norm <= rtol * scale or scale == 0.0 or stalled)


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
    record = LoadStepRecord()
    for load_factor in problem.load_steps or (1.0,):
        u[D] = load_factor * system.prescribed[D]
        J, cell = min_jacobian(problem, u[nodal])
        if law == "neo_hookean" and J <= 0.0:
            return inverted_element(name, problem, cell, load_factor, J,
                                    "by the step's prescribed displacements")
        residuals, energies, first = [], [], None
        for iteration in range(MAX_ITERATIONS + 1):
            try:
                internal = np.asarray(forms.internal_force(u), dtype=float)
            except (ValueError, ArithmeticError) as error:
                # a framework's own error on an iterate (SfePy's TL terms: "ccore error")
                # is named by what caused it when an element is turned inside out
                J, cell = min_jacobian(problem, u[nodal])
                if J > 0.0:
                    raise
                return inverted_element(name, problem, cell, load_factor, J,
                                        f"at Newton iteration {iteration}, where the "
                                        f"framework's force failed ({type(error).__name__}: "
                                        f"{str(error)[:120]})")
            r = internal - load_factor * f
            norm = float(np.linalg.norm(r[free]))
            first = norm if first is None else first
            scale = max(float(np.linalg.norm(load_factor * f)), float(np.linalg.norm(internal)),
                        first)
            residuals.append(norm)
            energies.append(float(forms.strain_energy(u)) - load_factor * float(f @ u))
            if not np.isfinite(norm):
                return failed(name, problem.name, problem.level,
                              f"non-finite residual at load factor {load_factor:g}, "
                              f"Newton iteration {iteration}")
            if newton_stopped(residuals, scale, rtol):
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
            return inverted_element(name, problem, cell, load_factor, J)
        record.add(load_factor, u, r, D, nodal, iteration, float(forms.strain_energy(u)),
                   float(load_factor * f @ u), residuals, energies, scale)
    return record.solution(name, problem, solver_name, rtol, {}, versions, law)


def chosen_law(problem: Problem, options: dict) -> str:
    """The hyperelastic law to solve: the Problem's, unless option "law" overrides it (it
    exists only for the negative tests: a code that solves another energy must be caught)."""
    return options.get("law", problem.material.law)


@dataclass(frozen=True)
class LawParameters:
    """What a framework's hyperelastic forms take: the law, λ and μ (2D: of the Problem's
    plane mode), the thickness h (1 in 3D)."""

    law: str
    lam: float
    mu: float
    h: float


def timed_hyperelastic_solve(
        adapter: str, problem: Problem, options: dict, build: Callable[[], Model],
        loads: Callable[[Model], tuple[np.ndarray, np.ndarray]],
        forms: Callable[[Model, LawParameters], HyperelasticForms],
        versions: Callable[[], dict[str, str]], solver_name: str = "newton+superlu",
        check: Callable[[Model, LinearSystem], None] | None = None,
        plane: str | None = None) -> Solution:
    """The hyperelastic solve of an adapter under the shared Newton loop, in three timed
    phases.

    mesh: ``build()``, the framework's mesh, space and dof map (its model); assembly:
    ``loads(model)``, (the load vector at the full load, dof_of_node) in the framework's
    dofs, from which the Dirichlet data follow (``linear_system`` without K: the loads and
    constraints are all the loop takes), ``check(model, system)`` where the framework must
    agree with them, and ``forms(model, parameters)``; solve: ``newton_load_steps`` with
    rtol from option "newton_rtol". ``plane`` overrides the Problem's 2D mode in λ, μ (for
    scikit-fem's negative tests only). A failed solve (named by the loop: the load factor,
    the element) keeps the timings so far.
    """
    timings = {}
    start = time.perf_counter()
    model = build()
    timings["mesh"] = time.perf_counter() - start

    start = time.perf_counter()
    f, dof_of_node = loads(model)
    system = linear_system(problem, sp.csr_matrix((len(f), len(f))), f, dof_of_node)
    if check is not None:
        check(model, system)
    lam, mu = lame_parameters(problem.material, problem.dim, plane)
    parameters = LawParameters(chosen_law(problem, options), lam, mu,
                               thickness(problem.material, problem.dim))
    hyperelastic = forms(model, parameters)
    timings["assembly"] = time.perf_counter() - start

    start = time.perf_counter()
    solution = newton_load_steps(problem, hyperelastic, system, parameters.law, adapter,
                                 solver_name, versions(),
                                 float(options.get("newton_rtol", NEWTON_RTOL)))
    timings["solve"] = time.perf_counter() - start
    solution.timings = timings
    return solution
