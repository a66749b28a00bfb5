"""The hyperelastic body as an energy of the nodal displacements: U, ∇U and ∇²U.

FORMULATION §6: U(x) = Σ_e V^e ψ(F^e), with F^e = D_s D_m⁻¹ = I + H^e (see
reference.nonlinear.kinematics).
With ∂F_ij/∂x_aj' = δ_ij' ∂N_a/∂X_j the element gradient and Hessian are

    ∂U^e/∂x_ai = V^e P_iJ ∂N_a/∂X_J,       ∂²U^e/∂x_ai∂x_bk = V^e A_iJkL ∂N_a/∂X_J ∂N_b/∂X_L,

summed into a node-major vector and, through the mesh's cached node-pair pattern
(reference.sparsity: the upper blocks only, the Hessian being symmetric), a CSR matrix.
V^e includes the thickness in 2D. Cells are taken with their nodes sorted, as the
pattern holds them: F = D_s D_m⁻¹ does not depend on the vertex order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem
from femcheck.reference.material import cross_section, effective_lame
from femcheck.reference.nonlinear.energies import Law, law_of
from femcheck.reference.nonlinear.kinematics import (
    displacement_gradient,
    jacobian_minus_one,
    reference_shape,
)
from femcheck.reference.sparsity import NodePairPattern, local_pairs, node_pair_pattern


class InvertedElement(FloatingPointError):
    """An element turned inside out (J = det F ≤ 0), where the energy is not defined."""

    def __init__(self, element: int, jacobian: float, load_factor: float | None = None):
        self.element, self.jacobian, self.load_factor = element, jacobian, load_factor
        where = "" if load_factor is None else f" at load factor {load_factor:g}"
        super().__init__(f"element {element} inverted{where}: J = det F = {jacobian:.3e} ≤ 0")


@dataclass(frozen=True, eq=False)
class HyperelasticBody:
    """The reference configuration of one Problem and its law, ready to evaluate U(u).

    gradients: ∇N_a per element (n_cells, dim+1, dim); volume: V^e × thickness (n_cells,).
    """

    law: Law
    lam: float
    mu: float
    points: np.ndarray
    pattern: NodePairPattern
    D_m_inverse: np.ndarray
    gradients: np.ndarray
    volume: np.ndarray

    @property
    def cells(self) -> np.ndarray:
        return self.pattern.sorted_cells

    @property
    def n_dofs(self) -> int:
        return self.points.size

    def displacement_gradients(self, u: np.ndarray, check: bool = True) -> np.ndarray:
        """H = F − I per element for the node-major displacement u; with ``check``, raises
        InvertedElement for the first element with J ≤ 0 when the law needs J > 0."""
        H = displacement_gradient(u.reshape(self.points.shape), self.cells, self.D_m_inverse)
        if check and self.law.needs_positive_jacobian:
            raise_if_inverted(H)
        return H

    def energy(self, u: np.ndarray) -> float:
        """U = Σ_e V^e ψ(F^e) (+∞ if the law is undefined at u: an inverted element)."""
        H = self.displacement_gradients(u, check=False)
        return float(self.volume @ self.law.energy(H, self.lam, self.mu))

    def gradient(self, u: np.ndarray) -> np.ndarray:
        """∇U, the internal nodal forces, node-major (n_dofs,)."""
        P = self.law.stress(self.displacement_gradients(u), self.lam, self.mu)
        element_force = np.einsum("n,niJ,naJ->nai", self.volume, P, self.gradients)
        dim = self.points.shape[1]
        force = np.zeros((self.points.shape[0], dim))
        for i in range(dim):
            force[:, i] = np.bincount(self.cells.ravel(), weights=element_force[:, :, i].ravel(),
                                      minlength=self.points.shape[0])
        return force.ravel()

    def hessian(self, u: np.ndarray) -> sp.csr_matrix:
        """∇²U, the tangent stiffness (CSR, node-major, symmetric to the last bit)."""
        A = self.law.tangent(self.displacement_gradients(u), self.lam, self.mu)
        a, b = local_pairs(self.gradients.shape[1])
        # K[e, pair, i, k] = V^e A_iJkL ∂N_a/∂X_J ∂N_b/∂X_L for the upper pairs (a ≤ b)
        weighted = np.einsum("n,nijkl,npj->npikl", self.volume, A, self.gradients[:, a])
        pair_blocks = np.einsum("npikl,npl->pnik", weighted, self.gradients[:, b])
        dim = self.points.shape[1]
        blocks = np.empty((dim, dim, self.pattern.n_blocks))
        for i in range(dim):
            for k in range(dim):
                blocks[i, k] = self.pattern.sum_pairs(pair_blocks[:, :, i, k])
        return self.pattern.to_csr(blocks)


def raise_if_inverted(H: np.ndarray, load_factor: float | None = None) -> None:
    """InvertedElement for the first element whose J = det(I + H) ≤ 0 (or is not finite)."""
    J = 1.0 + jacobian_minus_one(H)
    bad = ~(J > 0.0)
    if bad.any():
        element = int(np.flatnonzero(bad)[0])
        raise InvertedElement(element, float(J[element]), load_factor)


def hyperelastic_body(problem: Problem, law: str | None = None) -> HyperelasticBody:
    """The HyperelasticBody of a 2D (plane strain) or 3D Problem; ``law`` overrides the
    material's (the linear law's Newton solve is the linear oracle's K u = f)."""
    mesh, material = problem.mesh, problem.material
    law = law_of(material.law if law is None else law, mesh.dim, material.plane)
    lam, mu = effective_lame(material)  # plane stress only reaches here for the linear law
    pattern = node_pair_pattern(mesh.cells, mesh.n_nodes, mesh.dim)
    D_m_inverse, gradients, measure = reference_shape(mesh.points, pattern.sorted_cells)
    volume = cross_section(material, mesh.dim) * measure
    return HyperelasticBody(law, lam, mu, np.asarray(mesh.points, dtype=float), pattern,
                            D_m_inverse, gradients, volume)
