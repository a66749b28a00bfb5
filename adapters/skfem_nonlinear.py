"""scikit-fem's own Newton loop for the hyperelastic laws (StVK, Neo-Hookean, 2D plane strain
and 3D), on the adapter's mesh, P1 basis, loads and Dirichlet data.

The residual ∫ P(F) : ∇v h dx and the tangent ∫ dP(F)[∇du] : ∇v h dx are scikit-fem
forms written here as directional derivatives (dP = dF S + F dS for StVK; for Neo-Hookean
dP = μ dF + (μ − λ ln J) F⁻ᵀ dFᵀ F⁻ᵀ + λ (F⁻ᵀ : dF) F⁻ᵀ), a derivation independent of the
oracle's index-form tangent. The Newton loop over them (full steps, halved only while a
trial state inverts an element; the stopping rule every code shares) is
adapters/hyperelastic_newton.py.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution

from .assembled_system import LinearSystem
from .base import library_versions
from .hyperelastic_newton import HyperelasticForms, LawParameters, timed_hyperelastic_solve

#: P1 gradients are constant per cell, so ψ, P and dP are too: one point integrates them
#: exactly (the loads, P1 × P1, keep the linear adapter's order 2)
HYPERELASTIC_QUADRATURE_ORDER = 1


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


def solve_hyperelastic(problem: Problem, options: dict, name: str,
                       build: Callable[[], object], element,
                       assemble: Callable[[object], LinearSystem]) -> Solution:
    """Newton (adapters.hyperelastic_newton) at each of the Problem's load steps on the
    mesh ``build()`` makes, with the P1 vector ``element``; ``assemble(mesh)`` is the
    adapter's assembled loads and Dirichlet data (skfem dof order)."""
    import skfem

    def forms(mesh, law: LawParameters) -> HyperelasticForms:
        basis = skfem.Basis(mesh, element, intorder=HYPERELASTIC_QUADRATURE_ORDER)
        energy_form, residual_form, tangent_form, state = _laws(
            law.lam, law.mu, law.h, problem.dim)[law.law]
        return HyperelasticForms(
            internal_force=lambda u: skfem.asm(residual_form, basis, u=basis.interpolate(u)),
            tangent=lambda u: skfem.asm(tangent_form, basis,
                                        **state(basis.interpolate(u).grad)),
            strain_energy=lambda u: float(skfem.asm(energy_form, basis,
                                                    u=basis.interpolate(u))))

    def loads(mesh):
        system = assemble(mesh)
        return system.f, system.dof_of_node

    # option "plane" overrides the Problem's 2D mode, like "law" (timed_hyperelastic_solve):
    # only for the negative tests (a code in the other plane mode must be caught)
    return timed_hyperelastic_solve(name, problem, options, build, loads, forms,
                                    lambda: library_versions("skfem", "numpy", "scipy"),
                                    plane=options.get("plane"))
