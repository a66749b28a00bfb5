"""Strain-energy densities ψ(F) of FORMULATION §6, with P = ∂ψ/∂F and A = ∂²ψ/∂F².

One formula per function, vectorised over elements. Each takes the displacement gradient
H = F − I (n, d, d) (see reference.nonlinear.kinematics: small strains keep their
digits) and gives ψ (n,), the first Piola–Kirchhoff stress P (n, d, d) or the consistent
tangent A[n, i, J, k, L] = ∂P_iJ/∂F_kL (n, d, d, d, d).

- linear:  ψ = ½λ tr(ε)² + μ tr(ε²), ε = ½(F + Fᵀ) − I  (Cauchy strain)
- StVK:    ψ = ½λ tr(E)² + μ tr(E²), E = ½(FᵀF − I)    (Green strain)
- Neo-Hookean: ψ = (μ/2)(I₁ − ln I₃ − 3) + (λ/8)(ln I₃)², I₁ = tr C, I₃ = det C = J²

In 2D these are plane strain: the out-of-plane stretch is 1, so E₃₃ = 0 (the 2×2 forms
are exact) and C₃₃ = 1 adds 1 to I₁ and nothing to I₃. Plane stress would need the
out-of-plane stretch solved per element, which is not done: ``law_of`` refuses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from femcheck.reference.nonlinear.kinematics import cauchy_strain, green_strain, jacobian_minus_one

LAWS = ("linear", "stvk", "neo_hookean")


def _trace(A: np.ndarray) -> np.ndarray:
    return np.trace(A, axis1=-2, axis2=-1)


def quadratic_energy(strain: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """½λ tr(e)² + μ tr(e²): the linear model with e = ε, StVK with e = E (the slides'
    "replace Cauchy strain with Green strain")."""
    return 0.5 * lam * _trace(strain) ** 2 + mu * np.einsum("nij,nji->n", strain, strain)


def quadratic_stress(strain: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """∂/∂e of quadratic_energy: λ tr(e) I + 2μ e."""
    return lam * _trace(strain)[:, None, None] * np.eye(strain.shape[-1]) + 2.0 * mu * strain


# ----------------------------------------------------------------------------- linear


def linear_energy(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """ψ = ½λ tr(ε)² + μ tr(ε²)."""
    return quadratic_energy(cauchy_strain(H), lam, mu)


def linear_stress(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """P = σ = λ tr(ε) I + 2μ ε (symmetric: the linear model has no geometric stiffness)."""
    return quadratic_stress(cauchy_strain(H), lam, mu)


def linear_tangent(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """A_iJkL = λ δ_iJ δ_kL + μ (δ_ik δ_JL + δ_iL δ_Jk), constant."""
    n, d = H.shape[0], H.shape[-1]
    delta = np.eye(d)
    constant = (lam * np.einsum("ij,kl->ijkl", delta, delta)
                + mu * (np.einsum("ik,jl->ijkl", delta, delta)
                        + np.einsum("il,jk->ijkl", delta, delta)))
    return np.broadcast_to(constant, (n, d, d, d, d))


# ----------------------------------------------------------------------------- StVK


def stvk_energy(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """ψ = ½λ tr(E)² + μ tr(E²)."""
    return quadratic_energy(green_strain(H), lam, mu)


def stvk_second_piola(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """S = ∂ψ/∂E = λ tr(E) I + 2μ E."""
    return quadratic_stress(green_strain(H), lam, mu)


def stvk_stress(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """P = F S."""
    S = stvk_second_piola(H, lam, mu)
    return S + H @ S


def stvk_tangent(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """A_iJkL = δ_ik S_JL + λ F_iJ F_kL + μ (F_iL F_kJ + (F Fᵀ)_ik δ_JL).

    The first term is the geometric (initial-stress) stiffness, the rest F C F with the
    isotropic C = λ I⊗I + 2μ 𝕀 written out."""
    delta = np.eye(H.shape[-1])
    F = delta + H
    S = stvk_second_piola(H, lam, mu)
    FFt = F @ F.transpose(0, 2, 1)
    return (np.einsum("ik,njl->nijkl", delta, S)
            + lam * np.einsum("nij,nkl->nijkl", F, F)
            + mu * (np.einsum("nil,nkj->nijkl", F, F) + np.einsum("nik,jl->nijkl", FFt, delta)))


# ----------------------------------------------------------------------------- Neo-Hookean


def log_jacobian(H: np.ndarray) -> np.ndarray:
    """ln J = ln det F (NaN where J ≤ 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.log1p(jacobian_minus_one(H))


def neo_hookean_energy(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """ψ = (μ/2)(I₁ − ln I₃ − 3) + (λ/8)(ln I₃)² = μ tr E − μ ln J + (λ/2)(ln J)²
    (I₁ − 3 = 2 tr E, ln I₃ = 2 ln J); +∞ where J ≤ 0 (inverted)."""
    log_J = log_jacobian(H)
    energy = mu * _trace(green_strain(H)) - mu * log_J + 0.5 * lam * log_J ** 2
    return np.where(jacobian_minus_one(H) > -1.0, energy, np.inf)


def neo_hookean_stress(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """P = μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ, with F − F⁻ᵀ = H + Hᵀ F⁻ᵀ (J > 0 required)."""
    F_inv_t = np.linalg.inv(np.eye(H.shape[-1]) + H).transpose(0, 2, 1)
    log_J = log_jacobian(H)
    return (mu * (H + H.transpose(0, 2, 1) @ F_inv_t)
            + lam * log_J[:, None, None] * F_inv_t)


def neo_hookean_tangent(H: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """A_iJkL = μ δ_ik δ_JL + λ F⁻ᵀ_iJ F⁻ᵀ_kL + (μ − λ ln J) F⁻¹_Jk F⁻¹_Li (J > 0)."""
    n, d = H.shape[0], H.shape[-1]
    delta = np.eye(d)
    F_inv = np.linalg.inv(delta + H)
    F_inv_t = F_inv.transpose(0, 2, 1)
    log_J = log_jacobian(H)
    return (mu * np.broadcast_to(np.einsum("ik,jl->ijkl", delta, delta), (n, d, d, d, d))
            + lam * np.einsum("nij,nkl->nijkl", F_inv_t, F_inv_t)
            + (mu - lam * log_J)[:, None, None, None, None]
            * np.einsum("njk,nli->nijkl", F_inv, F_inv))


# ----------------------------------------------------------------------------- the laws


@dataclass(frozen=True)
class Law:
    """One strain-energy law: ψ, P and A as functions of (H = F − I, λ, μ)."""

    name: str
    energy: Callable[[np.ndarray, float, float], np.ndarray]
    stress: Callable[[np.ndarray, float, float], np.ndarray]
    tangent: Callable[[np.ndarray, float, float], np.ndarray]
    #: the energy is infinite for J ≤ 0, so an inverted element cannot be evaluated
    needs_positive_jacobian: bool = False
    #: a finite-strain law, whose equilibrium with an inverted element is an error (the
    #: linear model's J means nothing: its large-rotation states invert by design)
    finite_strain: bool = True


_LAWS = {
    "linear": Law("linear", linear_energy, linear_stress, linear_tangent, finite_strain=False),
    "stvk": Law("stvk", stvk_energy, stvk_stress, stvk_tangent),
    "neo_hookean": Law("neo_hookean", neo_hookean_energy, neo_hookean_stress,
                       neo_hookean_tangent, needs_positive_jacobian=True),
}


def law_of(name: str, dim: int, plane: str | None = None) -> Law:
    """The Law called ``name``; refuses plane stress in 2D (see the module docstring)."""
    if name not in _LAWS:
        raise ValueError(f"material law must be one of {LAWS}, got {name!r}")
    if dim == 2 and plane == "stress" and name != "linear":
        raise ValueError(
            f"material law {name!r} with plane='stress' is not supported: plane stress in "
            "finite strain needs the out-of-plane stretch solved per element (not "
            "implemented); use plane='strain'")
    if dim not in (2, 3):
        raise ValueError(f"nonlinear elasticity is defined here in 2D and 3D, got dim {dim}")
    return _LAWS[name]
