"""Lamé parameters as every adapter must use them, plane stress and plane strain included."""

from __future__ import annotations

from femcheck.contracts.problem import Material


def lame_parameters(material: Material, dim: int, plane: str | None = None) -> tuple[float, float]:
    """(λ, μ) for the elasticity form in ``dim`` dimensions.

    In 2D, plane strain uses the 3D λ; plane stress replaces it by λ* = 2λμ/(λ+2μ)
    (= νE/(1−ν²)). ``plane`` overrides the material's mode; it exists only so a test can
    force an adapter into the wrong mode and check that the cross-check catches it.
    """
    E, nu = material.E, material.nu
    lam = nu * E / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    if dim == 2:
        mode = plane or material.plane
        if mode == "stress":
            lam = 2.0 * lam * mu / (lam + 2.0 * mu)
        elif mode != "strain":
            raise ValueError(f"2D material needs plane='strain' or 'stress', got {mode!r}")
    return lam, mu


def thickness(material: Material, dim: int) -> float:
    """The factor h multiplying 2D forms (1 in 3D)."""
    return material.thickness if dim == 2 else 1.0
