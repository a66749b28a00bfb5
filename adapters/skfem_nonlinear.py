"""scikit-fem's own Newton loop for the hyperelastic laws (StVK, Neo-Hookean, 2D plane strain
and 3D), on the adapter's mesh, P1 basis, loads and Dirichlet data.

The residual ∫ P(F) : ∇v h dx and the tangent ∫ dP(F)[∇du] : ∇v h dx are scikit-fem
forms written here as directional derivatives (dP = dF S + F dS for StVK; for Neo-Hookean
dP = μ dF + (μ − λ ln J) F⁻ᵀ dFᵀ F⁻ᵀ + λ (F⁻ᵀ : dF) F⁻ᵀ), a derivation independent of the
oracle's index-form tangent. Newton: full steps, halved only while a trial state inverts
an element (J ≤ 0 at a quadrature point; Neo-Hookean); converged when
‖r_free‖ ≤ rtol · max(‖λ f‖, ‖f_int‖, ‖r_free at the step's start‖), rtol = 1e-12 (option
"newton_rtol"), or when the residual stalls at round-off below 1e-8 of that scale.
"""

from __future__ import annotations

import time

import numpy as np

from contracts.problem import Problem
from contracts.solution import LoadStep, Solution, SolverInfo, failed, newton_order
from contracts.solver_choice import NEWTON_RTOL

from .base import library_versions
from .lame import lame_parameters, thickness

#: P1 gradients are constant per cell, so ψ, P and dP are too: one point integrates them
#: exactly (the loads, P1 × P1, keep the linear adapter's order 2)
HYPERELASTIC_QUADRATURE_ORDER = 1
MAX_ITERATIONS = 50
MAX_HALVINGS = 30


def _laws(lam: float, mu: float, h: float, dim: int):
    """law -> (energy Functional, residual LinearForm, tangent BilinearForm, state), where
    state(H) gives the fields the tangent reads (computed once per Newton iterate, not
    once per pair of basis functions)."""
    from skfem import BilinearForm, Functional, LinearForm
    from skfem.helpers import ddot, det, grad, identity, inv, mul, trace, transpose

    def green(H):
        return 0.5 * (H + transpose(H) + mul(transpose(H), H))

    def stvk_S(E):
        return lam * trace(E) * identity(E) + 2.0 * mu * E

    def stvk_psi(H):
        E = green(H)
        return 0.5 * lam * trace(E) ** 2 + mu * ddot(E, E)

    def stvk_P(H):
        return mul(identity(H) + H, stvk_S(green(H)))

    def stvk_state(H):
        return {"F": identity(H) + H, "S": stvk_S(green(H))}

    def stvk_dP(dF, w):
        F, S = w["F"], w["S"]
        dE = 0.5 * (mul(transpose(dF), F) + mul(transpose(F), dF))
        return mul(dF, S) + mul(F, lam * trace(dE) * identity(dE) + 2.0 * mu * dE)

    def nh_psi(H):
        F = identity(H) + H
        log_J = np.log(det(F))
        I1 = ddot(F, F) + (3 - dim)  # plane strain: C₃₃ = 1
        return 0.5 * mu * (I1 - 3.0 - 2.0 * log_J) + 0.5 * lam * log_J ** 2

    def nh_P(H):
        F = identity(H) + H
        F_inv_t = transpose(inv(F))
        return mu * (F - F_inv_t) + lam * np.log(det(F)) * F_inv_t

    def nh_state(H):
        F = identity(H) + H
        return {"F_inv_t": transpose(inv(F)), "c": mu - lam * np.log(det(F))}

    def nh_dP(dF, w):
        F_inv_t, c = w["F_inv_t"], w["c"]
        return (mu * dF + c * mul(mul(F_inv_t, transpose(dF)), F_inv_t)
                + lam * ddot(F_inv_t, dF) * F_inv_t)

    forms = {}
    for name, psi, P, dP, state in (("stvk", stvk_psi, stvk_P, stvk_dP, stvk_state),
                                    ("neo_hookean", nh_psi, nh_P, nh_dP, nh_state)):
        def energy(w, psi=psi):
            return h * psi(grad(w["u"]))

        def residual(v, w, P=P):
            return h * ddot(P(grad(w["u"])), grad(v))

        def tangent(du, v, w, dP=dP):
            return h * ddot(dP(grad(du), w), grad(v))

        forms[name] = (Functional(energy), LinearForm(residual), BilinearForm(tangent), state)
    return forms


def _min_jacobian(basis, u: np.ndarray) -> tuple[float, int]:
    """(min J over the quadrature points, its element)."""
    from skfem.helpers import det, identity

    H = basis.interpolate(u).grad
    J = det(identity(H) + H).min(axis=1)
    element = int(np.argmin(J))
    return float(J[element]), element


def solve_hyperelastic(problem: Problem, options: dict, name: str, mesh, element,
                       system) -> Solution:
    """Newton at each of the Problem's load steps on ``mesh`` with the P1 vector
    ``element``; ``system`` is the adapter's assembled loads and Dirichlet data (skfem dof
    order)."""
    import skfem
    from scipy.sparse.linalg import splu

    dim = problem.dim
    timings = {}
    start = time.perf_counter()
    basis = skfem.Basis(mesh, element, intorder=HYPERELASTIC_QUADRATURE_ORDER)
    # options "law" and "plane" override the Problem's: they exist only for the negative
    # tests (a code that solves another energy, or in the other plane mode, must be caught)
    lam, mu = lame_parameters(problem.material, dim, options.get("plane"))
    law = options.get("law", problem.material.law)
    energy_form, residual_form, tangent_form, state = _laws(
        lam, mu, thickness(problem.material, dim), dim)[law]
    rtol = float(options.get("newton_rtol", NEWTON_RTOL))
    D, f = system.constrained, system.f
    free = np.setdiff1d(np.arange(basis.N), D)
    timings["assembly"] = time.perf_counter() - start

    start = time.perf_counter()
    u = np.zeros(basis.N)
    steps, states, reactions, total = [], [], [], 0
    final_relative = 0.0
    for load_factor in problem.load_steps or (1.0,):
        u[D] = load_factor * system.prescribed[D]
        J, element = _min_jacobian(basis, u)
        if law == "neo_hookean" and J <= 0.0:
            return failed(name, problem.name, problem.level,
                          f"element {element} inverted at load factor {load_factor:g} "
                          f"(J = {J:.3e}) by the step's prescribed displacements")
        residuals, energies, first = [], [], None
        for iteration in range(MAX_ITERATIONS + 1):
            field = basis.interpolate(u)
            internal = skfem.asm(residual_form, basis, u=field)
            r = internal - load_factor * f
            norm = float(np.linalg.norm(r[free]))
            first = norm if first is None else first
            scale = max(float(np.linalg.norm(load_factor * f)), float(np.linalg.norm(internal)),
                        first)
            residuals.append(norm)
            energies.append(float(skfem.asm(energy_form, basis, u=field))
                            - load_factor * float(f @ u))
            stalled = (iteration >= 2 and residuals[-2] <= 1e-8 * scale
                       and norm > 0.5 * residuals[-2])
            if norm <= rtol * scale or scale == 0.0 or stalled:
                break
            if iteration == MAX_ITERATIONS:
                return failed(name, problem.name, problem.level,
                              f"Newton did not converge at load factor {load_factor:g} in "
                              f"{MAX_ITERATIONS} iterations (residual {norm:.3e})")
            K = skfem.asm(tangent_form, basis, **state(field.grad)).tocsr()
            du = np.zeros(basis.N)
            du[free] = splu(K[free][:, free].tocsc()).solve(-r[free])
            for _ in range(MAX_HALVINGS):  # halve only while the trial state is inadmissible
                J, element = _min_jacobian(basis, u + du)
                if J > 0.0 or law == "stvk":
                    break
                du *= 0.5
            u = u + du
        J, element = _min_jacobian(basis, u)
        if J <= 0.0:
            return failed(name, problem.name, problem.level,
                          f"element {element} inverted at load factor {load_factor:g} "
                          f"(J = {J:.3e}) in the equilibrium found")
        total += iteration
        final_relative = norm / scale if scale else 0.0
        reaction = np.zeros(basis.N)
        reaction[D] = r[D]
        nodal = system.dof_of_node
        states.append(u[nodal].copy())
        reactions.append(reaction[nodal])
        steps.append(LoadStep(
            load_factor=float(load_factor), iterations=iteration,
            strain_energy=float(skfem.asm(energy_form, basis, u=basis.interpolate(u))),
            external_work=float(load_factor * f @ u), residuals=residuals, energies=energies,
            order=newton_order(residuals, scale)))
    timings["solve"] = time.perf_counter() - start

    return Solution(
        adapter=name, case=problem.name, level=problem.level,
        displacement=states[-1], strain_energy=steps[-1].strain_energy,
        external_work=steps[-1].external_work, reactions=reactions[-1],
        solver=SolverInfo(name="newton+superlu", iterations=total, residual=final_relative,
                          converged=True, rtol=rtol),
        timings=timings, n_dofs=problem.n_dofs,
        versions=library_versions("skfem", "numpy", "scipy"),
        extra={"law": law},
        steps=steps, step_displacements=np.stack(states), step_reactions=np.stack(reactions))

