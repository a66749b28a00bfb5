"""Material constants: Lamé parameters, the plane-stress λ*, and the cross-section factor.

FORMULATION §1 (Hirai slides 5-9, 46-48). With the 3D λ the 2D formulation is plane
strain; plane stress replaces λ by λ* = 2λμ/(λ+2μ) = νE/(1−ν²). The cross-section factor
is the slides' thickness h in 2D, the bar's area A in 1D and 1 in 3D: it multiplies every
2D (1D) stiffness, mass and load integral.
"""

from __future__ import annotations

from femcheck.contracts.problem import Material


def lame_parameters(E: float, nu: float) -> tuple[float, float]:
    """λ = νE/((1+ν)(1−2ν)), μ = E/(2(1+ν))."""
    lam = nu * E / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    return lam, mu


def plane_stress_lambda(lam: float, mu: float) -> float:
    """λ* = 2λμ/(λ+2μ): the λ that turns the 2D plane-strain energy into plane stress."""
    return 2.0 * lam * mu / (lam + 2.0 * mu)


def effective_lame(material: Material) -> tuple[float, float]:
    """(λ, μ) to use in K = λJ^λ + μJ^μ, honouring ``material.plane`` in 2D.

    plane="stress" gives (λ*, μ); "strain" or None (1D/3D) gives the 3D (λ, μ).
    """
    lam, mu = lame_parameters(material.E, material.nu)
    if material.plane == "stress":
        return plane_stress_lambda(lam, mu), mu
    if material.plane not in (None, "strain"):
        raise ValueError(f"Material.plane must be 'strain', 'stress' or None, "
                         f"got {material.plane!r}")
    return lam, mu


def cross_section(material: Material, dim: int) -> float:
    """The factor multiplying element integrals: A in 1D, thickness h in 2D, 1 in 3D."""
    return float(material.thickness) if dim in (1, 2) else 1.0
