"""MFEM's hyperelastic solve through a Python NonlinearFormIntegrator (PyMFEM's SWIG director
``PyNonlinearFormIntegrator``): MFEM runs the element loop, the geometry (``Tr.Weight()``,
``CalcPhysDShape``), the quadrature and the assembly of energy (``GetEnergy``), internal
force (``Mult``) and tangent (``GetGradient``); the element's ψ, P = ∂ψ/∂F and
A = ∂²ψ/∂F² are written here in index form, as in FORMULATION §6.

MFEM's own laws are not ours, so they are not used: its ``NeoHookeanModel`` is
W = (μ/2)(J^(−2/3) I₁ − 3) + (K/2)(J − 1)² (isochoric I₁, a (J − 1)² volume term), and its
``HyperelasticModel`` has no director in PyMFEM 4.7 (no Python subclass can replace EvalW,
EvalP, AssembleH). In 2D, plane strain: F is 2 × 2 with C₃₃ = 1 (I₁ gains 1). The Newton
loop over these is adapters/hyperelastic_newton.py, the loads and Dirichlet data the
linear adapter's.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem

from .hyperelastic_newton import HyperelasticForms


def stvk(H: np.ndarray, lam: float, mu: float, order: int) -> float | np.ndarray:
    """St. Venant–Kirchhoff at H = F − I: order 0 ψ = ½λ tr(E)² + μ tr(E²), 1 P = F S with
    S = λ tr(E) I + 2μE, 2 A_iJkL = δ_ik S_JL + λ F_iJ F_kL + μ(F_iL F_kJ + (F Fᵀ)_ik δ_JL)."""
    E = 0.5 * (H + H.T + H.T @ H)
    trace = E.trace()
    if order == 0:
        return 0.5 * lam * trace ** 2 + mu * float(np.sum(E * E))
    identity = np.eye(len(H))
    F, S = identity + H, lam * trace * identity + 2.0 * mu * E
    if order == 1:
        return F @ S
    return (np.einsum("ik,JL->iJkL", identity, S) + lam * np.einsum("iJ,kL->iJkL", F, F)
            + mu * (np.einsum("iL,kJ->iJkL", F, F)
                    + np.einsum("ik,JL->iJkL", F @ F.T, identity)))


def neo_hookean(H: np.ndarray, lam: float, mu: float, order: int) -> float | np.ndarray:
    """Neo-Hookean at H = F − I (J > 0): order 0 ψ = (μ/2)(I₁ − ln I₃ − 3) + (λ/8)(ln I₃)²
    = (μ/2)(I₁ − 3) − μ ln J + (λ/2)(ln J)², 1 P = μ(F − F⁻ᵀ) + λ ln J F⁻ᵀ,
    2 A_iJkL = μ δ_ik δ_JL + (μ − λ ln J) F⁻¹_Jk F⁻¹_Li + λ F⁻¹_Ji F⁻¹_Lk."""
    dim = len(H)
    identity = np.eye(dim)
    F = identity + H
    log_J = float(np.log(np.linalg.det(F)))
    if order == 0:
        I1 = float(np.sum(F * F)) + (3 - dim)  # plane strain: C₃₃ = 1
        return 0.5 * mu * (I1 - 3.0) - mu * log_J + 0.5 * lam * log_J ** 2
    F_inv = np.linalg.inv(F)
    if order == 1:
        return mu * (F - F_inv.T) + lam * log_J * F_inv.T
    return (mu * np.einsum("ik,JL->iJkL", identity, identity)
            + (mu - lam * log_J) * np.einsum("Jk,Li->iJkL", F_inv, F_inv)
            + lam * np.einsum("Ji,Lk->iJkL", F_inv, F_inv))


LAWS = {"stvk": stvk, "neo_hookean": neo_hookean}


def integrator(law: str, lam: float, mu: float, h: float, dim: int):
    """An MFEM NonlinearFormIntegrator of h ψ on P1 simplices (one quadrature point: F is
    constant per cell). Element vectors are component-major: (u_x of the nodes, u_y, …)."""
    import mfem.ser as mfem

    if law not in LAWS:
        raise ValueError(f"mfem: no hyperelastic law {law!r} ({', '.join(LAWS)})")
    density = LAWS[law]

    class HyperelasticIntegrator(mfem.PyNonlinearFormIntegrator):
        def gradient(self, element, transformation, values):
            """(H, the nodes' physical shape gradients (n, dim), h × quadrature weight)."""
            n = element.GetDof()
            point = mfem.IntRules.Get(element.GetGeomType(), 0).IntPoint(0)
            transformation.SetIntPoint(point)
            shape_gradients = mfem.DenseMatrix(n, dim)
            element.CalcPhysDShape(transformation, shape_gradients)
            G = shape_gradients.GetDataArray().copy()
            U = np.array(values.GetDataArray()).reshape(dim, n)
            return U @ G, G, h * point.weight * transformation.Weight()

        def GetElementEnergy(self, element, transformation, values):
            H, _, weight = self.gradient(element, transformation, values)
            return weight * density(H, lam, mu, 0)

        def AssembleElementVector(self, element, transformation, values, vector):
            H, G, weight = self.gradient(element, transformation, values)
            local = weight * (density(H, lam, mu, 1) @ G.T).ravel()
            vector.SetSize(len(local))
            vector.Assign(local)

        def AssembleElementGrad(self, element, transformation, values, matrix):
            H, G, weight = self.gradient(element, transformation, values)
            n = dim * len(G)
            local = weight * np.einsum("iJkL,aJ,bL->iakb", density(H, lam, mu, 2),
                                       G, G).reshape(n, n)
            matrix.SetSize(n, n)
            matrix.Assign(local)

    return HyperelasticIntegrator()


def hyperelastic_forms(problem: Problem, space, law: str, lam: float, mu: float, h: float,
                       as_scipy) -> HyperelasticForms:
    """U, ∂U/∂u and ∂²U/∂u² of MFEM's NonlinearForm on the P1 vector ``space``
    (``as_scipy``: the adapter's SparseMatrix → CSR)."""
    import mfem.ser as mfem

    form = mfem.NonlinearForm(space)
    kernel = integrator(law, lam, mu, h, problem.dim)
    form.AddDomainIntegrator(kernel)  # the form deletes its C++ side
    size = space.GetVSize()

    # the Python side of the integrator (and the space) must live as long as the form: the
    # callables hold them
    def internal_force(u: np.ndarray, _alive=(kernel, space)) -> np.ndarray:
        result = mfem.Vector(size)
        form.Mult(mfem.Vector(u), result)
        return np.array(result.GetDataArray())

    def tangent(u: np.ndarray) -> sp.csr_matrix:
        return as_scipy(mfem.Opr2SparseMat(form.GetGradient(mfem.Vector(u)))).copy()

    return HyperelasticForms(internal_force, tangent,
                             lambda u: float(form.GetEnergy(mfem.Vector(u))))
