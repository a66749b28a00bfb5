"""NGSolve's hyperelastic solve: ψ(F) written once as an NGSolve CoefficientFunction of the
trial function, ``BilinearForm += Variation(h ψ dx)``; NGSolve differentiates it
symbolically (``Apply``: the internal force ∂U/∂u, ``AssembleLinearization``: the tangent
∂²U/∂u², ``Energy``: U), an independent derivation of the oracle's P and ∂P/∂F.

ψ as in FORMULATION §6: StVK ½λ tr(E)² + μ tr(E²) with E = ½(FᵀF − I); Neo-Hookean
(μ/2)(I₁ − ln I₃ − 3) + (λ/8)(ln I₃)², I₁ = tr C, I₃ = det C (plane strain: C₃₃ = 1, so
I₁ gains 1 and I₃ is the 2 × 2 determinant). The Newton loop over these is
adapters/hyperelastic_newton.py, the loads and Dirichlet data the linear adapter's.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem

from .hyperelastic_newton import HyperelasticForms


def strain_energy_density(law: str, F, lam: float, mu: float, dim: int):
    """ψ(F) of ``law`` as an NGSolve CoefficientFunction."""
    from ngsolve import Det, Id, InnerProduct, Trace, log

    C = F.trans * F
    if law == "stvk":
        E = 0.5 * (C - Id(dim))
        return 0.5 * lam * Trace(E) ** 2 + mu * InnerProduct(E, E)
    if law == "neo_hookean":
        I1 = Trace(C) + (3 - dim)  # plane strain: C₃₃ = 1
        ln_I3 = log(Det(C))
        return 0.5 * mu * (I1 - ln_I3 - 3.0) + lam / 8.0 * ln_I3 ** 2
    raise ValueError(f"ngsolve: no hyperelastic law {law!r} (stvk, neo_hookean)")


def hyperelastic_forms(problem: Problem, space, law: str, lam: float, mu: float,
                       h: float) -> HyperelasticForms:
    """U(u) = ∫ h ψ(I + ∇u) dx on ``space`` (VectorH1, order 1) and its two derivatives."""
    import ngsolve
    from ngsolve import Grad, Id, Variation, dx

    u = space.TrialFunction()
    F = Id(problem.dim) + Grad(u)
    form = ngsolve.BilinearForm(space, symmetric=False)  # full storage: the tangent as CSR
    form += Variation(h * strain_energy_density(law, F, lam, mu, problem.dim) * dx)
    state = ngsolve.GridFunction(space)
    result = state.vec.CreateVector()

    def at(values: np.ndarray) -> None:
        state.vec.FV().NumPy()[:] = values

    def internal_force(values: np.ndarray) -> np.ndarray:
        at(values)
        form.Apply(state.vec, result)
        return result.FV().NumPy().copy()

    def tangent(values: np.ndarray) -> sp.csr_matrix:
        at(values)
        form.AssembleLinearization(state.vec)
        return sp.csr_matrix(form.mat.CSR()).copy()  # NGSolve owns the arrays CSR() exposes

    def strain_energy(values: np.ndarray) -> float:
        at(values)
        return float(form.Energy(state.vec))

    return HyperelasticForms(internal_force, tangent, strain_energy)
