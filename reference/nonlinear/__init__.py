"""The oracle's nonlinear elasticity (FORMULATION §6), one idea per module:

- ``kinematics``: F = D_s D_m⁻¹, the Green and Cauchy strains;
- ``energies``: ψ, P = ∂ψ/∂F and A = ∂²ψ/∂F² of the linear, St. Venant–Kirchhoff and
  Neo-Hookean laws (2D plane strain and 3D);
- ``energy_assembly``: U, ∇U and ∇²U of the whole body (the tangent through reference.sparsity);
- ``newton``: Newton's method on the total energy, descent line search, load stepping;
- ``hyperelastic_solve``: ``solve_nonlinear(problem) -> Solution`` with the equilibrium of
  every step.
"""

from femcheck.reference.nonlinear.energy_assembly import (
    HyperelasticBody,
    InvertedElement,
    hyperelastic_body,
)
from femcheck.reference.nonlinear.hyperelastic_solve import solve_nonlinear
from femcheck.reference.nonlinear.newton import NewtonFailure, NewtonSettings

__all__ = ["HyperelasticBody", "InvertedElement", "NewtonFailure", "NewtonSettings",
           "hyperelastic_body", "solve_nonlinear"]
