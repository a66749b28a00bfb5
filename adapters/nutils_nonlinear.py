"""Nutils' hyperelastic solve (StVK, Neo-Hookean; 2D plane strain and 3D): FORMULATION §6's
ψ written as a Nutils energy functional, minimised by Nutils' own Newton.

Π(u; λ) = ∫ h ψ(F) dx − λ f·u with F = I + ∇u, f the linear adapter's exact load vector and
λ the load factor (a Nutils argument, so the system is built once for every step). ψ is
the slides' formula, term by term: StVK ½λ tr(E)² + μ tr(E²) with E = ½(FᵀF − I);
Neo-Hookean (μ/2)(I₁ − ln I₃ − 3) + (λ/8)(ln I₃)², I₁ = tr(FᵀF), I₃ = det(FᵀF); in 2D plane
strain the 3D tensors have C₃₃ = 1, so I₁ gains 1 and E, I₃ are the in-plane ones. The
residual and tangent are Nutils' derivatives of Π (``solver.System``), Newton is
``solver.Newton`` with Nutils' direct linear solver (its default, Arnoldi to 1e-3, would
be an inexact Newton). Prescribed values are Nutils constraints, set before each step;
the iterations stop by the shared rule ‖r_free‖ ≤ rtol · max(‖λ f‖, ‖f_int‖, ‖r_free at
the step's start‖), rtol = NEWTON_RTOL (option "newton_rtol"), or at a stall at round-off
below 1e-8 of that scale (adapters/hyperelastic_newton.py), with f_int taken at the step's
start (at each iterate it would cost a Newton iteration more). Full steps: Nutils'
LinesearchNewton stalls on these cases (docs/decisions.md).
"""

from __future__ import annotations

import time

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution, failed
from femcheck.contracts.solver_choice import NEWTON_RTOL
from femcheck.contracts.validation import constrained_dofs

from .base import library_versions
from .hyperelastic_newton import newton_stopped
from .hyperelastic_result import LoadStepRecord, inverted_element
from .lame import lame_parameters, thickness

#: P1 gradients are constant per cell, so ψ is too: degree 1 integrates it exactly
HYPERELASTIC_DEGREE = 1
MAX_ITERATIONS = 50


def strain_energy_density(law: str, F, lam: float, mu: float, dim: int):
    """ψ(F) of FORMULATION §6 as a Nutils expression (plane strain in 2D: C₃₃ = 1)."""
    C = np.einsum("ki,kj->ij", F, F)  # FᵀF
    if law == "stvk":
        E = 0.5 * (C - np.eye(dim))  # E₃₃ = 0 in plane strain
        return 0.5 * lam * np.trace(E) ** 2 + mu * np.trace(E @ E)
    if law == "neo_hookean":
        I1 = np.trace(C) + (3 - dim)  # C₃₃ = 1
        log_I3 = np.log(np.linalg.det(C))  # I₃ = det C (C₃₃ = 1 adds nothing)
        return 0.5 * mu * (I1 - log_I3 - 3.0) + lam / 8.0 * log_I3 ** 2
    raise ValueError(f"nutils: no hyperelastic law {law!r} (expected 'stvk' or 'neo_hookean')")


def solve_hyperelastic(problem: Problem, options: dict, name: str, model: dict,
                       f: np.ndarray) -> Solution:
    """Nutils' Newton at each of the Problem's load steps on the adapter's ``model``
    (topology, geometry, checked degree-1 basis); ``f`` the load vector, dof = dim·node + c."""
    from nutils import evaluable, function, solver

    dim, n = problem.dim, problem.mesh.n_nodes
    timings = {}
    start = time.perf_counter()
    topology, geometry, basis = model["topology"], model["geometry"], model["basis"]
    argument = function.Argument("u", (n * dim,))
    load_factor_argument = function.Argument("load_factor", ())
    u_field = basis @ np.reshape(argument, (n, dim))
    F = np.eye(dim) + function.grad(u_field, geometry)
    lam, mu = lame_parameters(problem.material, dim)
    h = thickness(problem.material, dim)
    # option "law" overrides the Problem's: only for the negative tests (another energy
    # must be caught), like the linear path's "plane"
    law = options.get("law", problem.material.law)
    energy = topology.integral(h * strain_energy_density(law, F, lam, mu, dim)
                               * function.J(geometry), degree=HYPERELASTIC_DEGREE)
    work = np.sum(f * argument)
    system = solver.System(energy - load_factor_argument * work, trial="u")
    # compiled once (``.eval`` compiles again at every call): the strain energy at every
    # iterate; internal forces and det F per cell (one point each) once per step
    strain_energy_of = evaluable.compile(evaluable.asarray(energy))
    state_of = evaluable.compile(tuple(evaluable.asarray(quantity) for quantity in (
        function.derivative(energy, "u"), topology.sample("gauss", 1).bind(np.linalg.det(F)))))
    newton = solver.Newton(solver="direct")
    rtol = float(options.get("newton_rtol", NEWTON_RTOL))
    D, prescribed = constrained_dofs(problem)
    timings["assembly"] = time.perf_counter() - start

    start = time.perf_counter()
    u = np.zeros(n * dim)
    record = LoadStepRecord()
    dof_of_node = np.arange(n * dim).reshape(n, dim)
    for load_factor in problem.load_steps or (1.0,):
        constrain = np.full(n * dim, np.nan)
        constrain[D] = load_factor * prescribed
        u[D] = constrain[D]
        with np.errstate(invalid="ignore", divide="ignore"):  # an inverted J: NaN, caught
            f_int, J = state_of({"u": u})
        if law == "neo_hookean" and not J.min() > 0.0:
            return inverted_element(name, problem, int(np.argmin(J)), load_factor, J.min(),
                                    "by the step's prescribed displacements")
        external = load_factor * f
        # ‖f_int‖ at the step's start stands in for the iterate's (evaluating it costs
        # as much as a Newton iteration); the final scale below uses the converged one
        scale = max(float(np.linalg.norm(external)), float(np.linalg.norm(f_int)))
        residuals, energies = [], []
        iterates = newton(system, arguments={"u": u, "load_factor": load_factor},
                          constrain={"u": constrain})
        with np.errstate(invalid="ignore", divide="ignore"):
            for iteration, (arguments, norm) in enumerate(iterates):
                u = arguments["u"]
                scale = max(scale, float(norm)) if not residuals else scale
                residuals.append(float(norm))
                energies.append(float(strain_energy_of({"u": u})) - float(external @ u))
                if newton_stopped(residuals, scale, rtol):
                    break
                if iteration == MAX_ITERATIONS or not np.isfinite(norm):
                    return failed(name, problem.name, problem.level,
                                  f"Nutils' Newton did not converge at load factor "
                                  f"{load_factor:g} in {iteration} iterations "
                                  f"(residual {norm:.3e})")
            f_int, J = state_of({"u": u})
        if not np.all(np.isfinite(J)) or J.min() <= 0.0:
            return inverted_element(name, problem, int(np.argmin(J)), load_factor, J.min())
        scale = max(scale, float(np.linalg.norm(f_int)))
        record.add(load_factor, u, f_int - external, D, dof_of_node, iteration,
                   energies[-1] + float(external @ u), float(external @ u), residuals,
                   energies, scale)
    timings["solve"] = time.perf_counter() - start

    return record.solution(name, problem, "nutils-newton+direct", rtol, timings,
                           library_versions("nutils", "numpy"), law)
