"""GetFEM's hyperelastic solve: its own finite-strain potentials in the generic weak form
language (GWFL), assembled by ``asm_generic`` at order 0 (U), 1 (internal force ∂U/∂u)
and 2 (tangent ∂²U/∂u²): GetFEM differentiates them itself.

The potentials, checked against FORMULATION §6 at given F (tests/hyperelastic_contract.py's
one-cell test): ``Saint_Venant_Kirchhoff_potential(Grad_u, [λ; μ])`` is our StVK;
``Compressible_Neo_Hookean_Bonet_potential(Grad_u, [λ; μ])`` = (μ/2)(I₁ − 3) − μ ln J +
(λ/2)(ln J)² is our Neo-Hookean. GetFEM's default ``Compressible_Neo_Hookean`` (the
finite-strain brick's "Compressible Neo Hookean") is not: c₁(I₁ J^(−2/3) − 3) + (d₁/2)(J − 1)²
is another function of F (under F = sI its first term vanishes, ours does not), equal to
ours for no c₁, d₁. In 2D their ``Plane_Strain_`` forms. The Newton loop over these is
adapters/hyperelastic_newton.py, the loads and Dirichlet data the linear adapter's.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from femcheck.contracts.problem import Problem

from .hyperelastic_newton import HyperelasticForms

#: our law -> GetFEM's GWFL potential with the parameters [λ; μ]
POTENTIALS = {"stvk": "Saint_Venant_Kirchhoff_potential",
              "neo_hookean": "Compressible_Neo_Hookean_Bonet_potential"}

#: P1 gradients are constant per cell: one point integrates ψ and its derivatives exactly
HYPERELASTIC_INTEGRATION = {2: "IM_TRIANGLE(1)", 3: "IM_TETRAHEDRON(1)"}


def potential(law: str, dim: int, lam: float, mu: float, h: float) -> str:
    """The GWFL expression h ψ(Grad_u) of ``law``."""
    if law not in POTENTIALS:
        raise ValueError(f"getfem: no hyperelastic law {law!r} ({', '.join(POTENTIALS)})")
    prefix = "Plane_Strain_" if dim == 2 else ""
    return f"{h!r}*{prefix}{POTENTIALS[law]}(Grad_u, [{lam!r}; {mu!r}])"


def hyperelastic_forms(problem: Problem, mesh, space, law: str, lam: float, mu: float,
                       h: float, as_scipy: Callable) -> HyperelasticForms:
    """U(u) = ∫ h ψ(I + ∇u) dx on GetFEM's P1 vector MeshFem ``space`` and its derivatives
    (``as_scipy``: the adapter's Spmat → CSR)."""
    import getfem as gf

    integration = gf.MeshIm(mesh, gf.Integ(HYPERELASTIC_INTEGRATION[problem.dim]))
    expression = potential(law, problem.dim, lam, mu, h)

    def assembled(order: int, u: np.ndarray):
        return gf.asm_generic(integration, order, expression, -1, "u", 1, space, u)

    return HyperelasticForms(
        internal_force=lambda u: np.asarray(assembled(1, u), dtype=float),
        tangent=lambda u: as_scipy(assembled(2, u)),
        strain_energy=lambda u: float(assembled(0, u)))
