"""Derived quantities: energies, element strains and stresses (Voigt, the slides' order).

Voigt order with engineering shear (FORMULATION §1): 1D [ε], 2D [ε_ξξ, ε_ηη, 2ε_ξη],
3D [ε_ξξ, ε_ηη, ε_ζζ, 2ε_ηζ, 2ε_ζξ, 2ε_ξη]; σ = Dε with D = λI_λ + μI_μ (σ = Eε in 1D).

Energy convention: ``strain_energy`` is U = ½uᵀKu; ``external_work`` is W = f_extᵀu, the
work of the applied loads (tractions, body forces, point loads; not of reactions) over the
final displacement, without a ½. For a linear static solution with zero prescribed values
Clapeyron's theorem gives W = 2U; with non-zero prescribed values uᵀKu = W + rᵀu instead.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.problem import Material
from femcheck.reference import elements
from femcheck.reference.material import cross_section, effective_lame

# (row, column) of each engineering strain component in the displacement gradient
VOIGT_PAIRS = {
    1: [(0, 0)],
    2: [(0, 0), (1, 1), (0, 1)],
    3: [(0, 0), (1, 1), (2, 2), (1, 2), (2, 0), (0, 1)],
}


def strain_energy(Ku: np.ndarray, u: np.ndarray) -> float:
    """U = ½ uᵀKu for a flat node-major u, from the product K u (reference.solve has it
    from the eliminated system, without K)."""
    return 0.5 * float(u @ Ku)


def external_work(f: np.ndarray, u: np.ndarray) -> float:
    """W = f_extᵀu (no ½; see the module docstring)."""
    return float(f @ u)


def displacement_gradients(points: np.ndarray, cells: np.ndarray, displacement: np.ndarray
                           ) -> np.ndarray:
    """∂u_p/∂x_q per element, (n_cells, dim, dim), displacement (n_nodes, dim)."""
    G = elements.gradients(points, cells)
    return np.einsum("nip,qin->npq", displacement[cells], G)


def voigt_strain(gradient: np.ndarray) -> np.ndarray:
    """Engineering Voigt strain from displacement gradients (…, dim, dim)."""
    dim = gradient.shape[-1]
    columns = [gradient[..., p, q] if p == q else gradient[..., p, q] + gradient[..., q, p]
               for p, q in VOIGT_PAIRS[dim]]
    return np.stack(columns, axis=-1)


def elasticity_matrix(material: Material, dim: int) -> np.ndarray:
    """D = λI_λ + μI_μ in Voigt form (effective λ in plane stress); [[E]] in 1D."""
    if dim == 1:
        return np.array([[material.E]])
    lam, mu = effective_lame(material)
    n_shear = {2: 1, 3: 3}[dim]
    I_lambda = np.zeros((dim + n_shear, dim + n_shear))
    I_lambda[:dim, :dim] = 1.0
    I_mu = np.diag([2.0] * dim + [1.0] * n_shear)
    return lam * I_lambda + mu * I_mu


def element_strains(points: np.ndarray, cells: np.ndarray, displacement: np.ndarray
                    ) -> np.ndarray:
    """Constant Voigt strain of each element, (n_cells, 1|3|6)."""
    return voigt_strain(displacement_gradients(points, cells, displacement))


def element_stresses(strains: np.ndarray, material: Material) -> np.ndarray:
    """σ = Dε per element (in-plane components in 2D), same shape as ``strains``."""
    dim = {1: 1, 3: 2, 6: 3}[strains.shape[-1]]
    return strains @ elasticity_matrix(material, dim).T


def element_strain_energies(points: np.ndarray, cells: np.ndarray, displacement: np.ndarray,
                            material: Material) -> np.ndarray:
    """½ εᵀDε · measure · cross-section per element; their sum is ½uᵀKu."""
    dim = points.shape[1]
    strains = element_strains(points, cells, displacement)
    density = 0.5 * np.einsum("ni,ni->n", strains, element_stresses(strains, material))
    return density * elements.measures(points, cells) * cross_section(material, dim)
