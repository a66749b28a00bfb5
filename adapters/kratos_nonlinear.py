"""Kratos' hyperelastic solve: StructuralMechanics' TotalLagrangianElement2D3N/3D4N with
ConstitutiveLaws' KirchhoffSaintVenant{PlaneStrain2D,3D}Law (StVK) and
HyperElastic{PlaneStrain2D,3D}Law (Neo-Hookean, (μ/2)(I₁ − 3) − μ ln J + (λ/2)(ln J)²,
ours since ln I₃ = 2 ln J). Kratos' block builder gives the tangent and the residual at a
state; the Newton loop over them is adapters/hyperelastic_newton.py.

Kratos' total Lagrangian elements read the deformation from the nodes' current
coordinates (X = X₀ + u), not from DISPLACEMENT, so a state sets both. Their internal
force and tangent equal the oracle's ∂U/∂u and ∂²U/∂u² to round-off; the laws'
STRAIN_ENERGY does not (Kratos 10.4, checked in tests/test_adapter_kratos.py):
- KirchhoffSaintVenant reports ½λ tr(E)² + ½μ tr(E²), half the μ term of the potential of
  its own stress S = λ tr(E) I + 2μE; the energy here is ½ S : E from Kratos' own
  PK2_STRESS_VECTOR and GREEN_LAGRANGE_STRAIN_VECTOR (exact for a law quadratic in E);
- HyperElasticPlaneStrain2DLaw reports ψ − μ/2 at every F (its I₁ is the trace of the 2 × 2
  C, without C₃₃ = 1): the μ/2 is added back. The 3D law's STRAIN_ENERGY is ψ.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem

from .hyperelastic_newton import HyperelasticForms

TOTAL_LAGRANGIAN = {2: "TotalLagrangianElement2D3N", 3: "TotalLagrangianElement3D4N"}
LAWS = {("stvk", 2): "KirchhoffSaintVenantPlaneStrain2DLaw",
        ("stvk", 3): "KirchhoffSaintVenant3DLaw",
        ("neo_hookean", 2): "HyperElasticPlaneStrain2DLaw",
        ("neo_hookean", 3): "HyperElastic3DLaw"}


def hyperelastic_law(law: str, dim: int):
    """A Kratos constitutive law object for our ``law`` (ConstitutiveLawsApplication)."""
    if (law, dim) not in LAWS:
        raise ValueError(f"kratos: no hyperelastic law {law!r} in {dim}D")
    import KratosMultiphysics.ConstitutiveLawsApplication as laws

    return getattr(laws, LAWS[law, dim])()


def set_state(part, problem: Problem, dof_of_node: np.ndarray, u: np.ndarray) -> None:
    """Nodal DISPLACEMENT and current coordinates X₀ + u from the dof vector ``u``."""
    import KratosMultiphysics as KM

    nodal = np.zeros((problem.mesh.n_nodes, 3))
    nodal[:, :problem.dim] = u[dof_of_node]
    for node, value in zip(part.Nodes, nodal):  # nodes are created in id order
        node.SetSolutionStepValue(KM.DISPLACEMENT, value.tolist())
        node.X, node.Y, node.Z = node.X0 + value[0], node.Y0 + value[1], node.Z0 + value[2]


def strain_energy_densities(part, law: str, dim: int, lam: float, mu: float) -> np.ndarray:
    """ψ per element (P1: one value per cell), from Kratos' own integration-point output
    with the corrections of the module docstring."""
    import KratosMultiphysics as KM

    info, psi = part.ProcessInfo, []
    for element in part.Elements:
        if law == "stvk":
            stress = element.CalculateOnIntegrationPoints(KM.PK2_STRESS_VECTOR, info)[0]
            strain = element.CalculateOnIntegrationPoints(KM.GREEN_LAGRANGE_STRAIN_VECTOR,
                                                          info)[0]
            psi.append(0.5 * float(np.dot(stress, strain)))  # Voigt: engineering shear strain
        else:
            psi.append(element.CalculateOnIntegrationPoints(KM.STRAIN_ENERGY, info)[0])
    psi = np.asarray(psi, dtype=float)
    if law == "neo_hookean" and dim == 2:
        psi += 0.5 * mu  # Kratos' plane-strain I₁ lacks C₃₃ = 1
    return psi


def hyperelastic_forms(problem: Problem, system, dof_of_node: np.ndarray, law: str,
                       lam: float, mu: float, h: float) -> HyperelasticForms:
    """U, ∂U/∂u (−(Kratos' RHS) with every load condition inactive) and the tangent (Kratos'
    LHS) at a dof vector; ``system`` is the adapter's KratosSystem on total Lagrangian
    elements, its nodes still at X₀."""
    import KratosMultiphysics as KM

    part = system.part
    volumes = np.array([element.GetGeometry().DomainSize() for element in part.Elements])
    for condition in part.Conditions:
        condition.Set(KM.ACTIVE, False)
    built: dict = {}

    def assembled(u: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
        key = u.tobytes()
        if key not in built:  # the loop asks force and tangent at the same state
            set_state(part, problem, dof_of_node, u)
            built.clear()
            built[key] = system.build()
        return built[key]

    def strain_energy(u: np.ndarray) -> float:
        set_state(part, problem, dof_of_node, u)
        return float(h * volumes @ strain_energy_densities(part, law, problem.dim, lam, mu))

    return HyperelasticForms(internal_force=lambda u: -assembled(u)[1],
                             tangent=lambda u: assembled(u)[0], strain_energy=strain_energy)
