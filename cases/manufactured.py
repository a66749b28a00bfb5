"""Manufactured solutions on the unit square / cube, for convergence rates.

The exact field is a product of sines per component,

    u_i(x) = A_i ∏_j sin(k_ij π x_j),

which vanishes on the whole boundary (zero Dirichlet on group "boundary") and varies from
component to component through the integer wavenumbers k_ij and amplitudes A_i. Its body
force f = −div σ(u) = −[μ Δu + (λ + μ) ∇(div u)] (λ → λ* in plane stress) is written out
analytically below from the first and second derivatives of the sines, and given to the
solvers as a P1 nodal field (its interpolation error is O(h²), so it does not spoil the
L2 rate 2 or the H1/energy rate 1 of P1 elements).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from femcheck.cases.elasticity import lame
from femcheck.cases.meshes import box, rectangle, with_groups
from femcheck.cases.meshes import perturb as perturbed
from femcheck.cases.registry import CaseError, case
from femcheck.contracts.problem import BodyForce, Dirichlet, ExactSolution, Material, Mesh, Problem


def _sines(x: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sin(k_ij π x_j), cos(k_ij π x_j) as (n, dim_u, dim_x), and the rates w_ij = k_ij π."""
    w = np.pi * np.asarray(k, dtype=float)
    phase = x[:, None, :] * w[None, :, :]
    return np.sin(phase), np.cos(phase), w


def sine_displacement(x: np.ndarray, *, A, k) -> np.ndarray:
    """u_i = A_i ∏_j sin(k_ij π x_j): (n, dim)."""
    s, _, _ = _sines(x, k)
    return np.asarray(A, dtype=float)[None, :] * s.prod(axis=2)


def _derivative(x: np.ndarray, A, k, orders: np.ndarray) -> np.ndarray:
    """∂^orders u_i (n, dim): orders[j] ∈ {0, 1, 2} derivatives in x_j of every factor."""
    s, c, w = _sines(x, k)
    # d/dt sin(wt) = w cos(wt);  d²/dt² sin(wt) = −w² sin(wt)
    factors = np.where(orders == 0, s, np.where(orders == 1, w * c, -(w**2) * s))
    return np.asarray(A, dtype=float)[None, :] * factors.prod(axis=2)


def sine_gradient(x: np.ndarray, *, A, k) -> np.ndarray:
    """∂u_i/∂x_j = A_i w_ij cos(w_ij x_j) ∏_{l≠j} sin(w_il x_l): (n, dim, dim).

    The sines and cosines are evaluated once for all j (they are most of the cost of the
    error norms, evaluated at every quadrature point of the mesh).
    """
    s, c, w = _sines(x, k)
    amplitude = np.asarray(A, dtype=float)[None, :]
    gradient = np.empty(s.shape)
    for j in range(x.shape[1]):
        factors = s.copy()
        factors[:, :, j] = w[None, :, j] * c[:, :, j]
        gradient[:, :, j] = amplitude * factors.prod(axis=2)
    return gradient


def sine_body_force(x: np.ndarray, *, A, k, lam: float, mu: float) -> np.ndarray:
    """f = −div σ(u) = −μ Δu − (λ + μ) ∇(div u), for u = ``sine_displacement``: (n, dim)."""
    dim = x.shape[1]
    # second[:, i, a, b] = ∂_a ∂_b u_i
    second = np.empty((len(x), dim, dim, dim))
    for a in range(dim):
        for b in range(dim):
            orders = np.zeros(dim, dtype=int)
            orders[a] += 1
            orders[b] += 1
            second[:, :, a, b] = _derivative(x, A, k, orders)
    laplacian = np.trace(second, axis1=2, axis2=3)  # Δu_i
    grad_div = np.einsum("njij->ni", second)  # ∂_i Σ_j ∂_j u_j
    return -(mu * laplacian + (lam + mu) * grad_div)


def _manufactured_problem(name: str, level: int, mesh: Mesh, material: Material, A, k
                          ) -> Problem:
    dim = mesh.dim
    if np.shape(A) != (dim,) or np.shape(k) != (dim, dim):
        raise CaseError(f"case {name!r}: A must have shape ({dim},) and k ({dim}, {dim}); "
                        f"got {np.shape(A)} and {np.shape(k)}")
    if not np.all(np.equal(np.mod(k, 1), 0)) or np.any(np.asarray(k) == 0):
        raise CaseError(f"case {name!r}: wavenumbers k = {k} must be nonzero integers so "
                        "that u vanishes on the boundary of the unit box")
    lam, mu = lame(material.E, material.nu, material.plane)
    exact = ExactSolution(partial(sine_displacement, A=A, k=k),
                          partial(sine_gradient, A=A, k=k))
    return Problem(
        name=name, level=level, mesh=mesh, material=material,
        dirichlet=(Dirichlet("boundary", tuple(range(dim))),),
        body_forces=(BodyForce(sine_body_force(mesh.points, A=A, k=k, lam=lam, mu=mu)),),
        exact=exact,
        description=f"manufactured u_i = A_i Π sin(k_ij π x_j) on the unit "
                    f"{'square' if dim == 2 else 'cube'}, {mesh.n_cells} simplices, "
                    f"f = −div σ(u) as P1 field",
    )



def _cells(n0: int, level: int) -> int:
    if not isinstance(n0, int) or n0 < 1:
        raise CaseError(f"parameter n0 = {n0!r} must be an integer ≥ 1 (cells per side at "
                        "level 0)")
    return n0 * 2**level


@case("manufactured2d", dims=2, levels=(0, 1, 2, 3, 4), has_exact=True,
      description="2D manufactured sine solution on the unit square, zero Dirichlet")
def manufactured2d(level: int, *, E: float = 1.0, nu: float = 0.3, plane: str = "strain",
                   diagonal: str = "right", perturb: float = 0.0, seed: int = 0,
                   A: tuple = (1.0, 0.5), k: tuple = ((1, 1), (2, 1)), n0: int = 4) -> Problem:
    """Level ℓ: n0·2^ℓ × n0·2^ℓ cells."""
    n = _cells(n0, level)
    mesh = perturbed(with_groups(rectangle(n, n, diagonal=diagonal), boundary="boundary"),
                     perturb, seed)
    return _manufactured_problem("manufactured2d", level, mesh,
                                 Material(E=E, nu=nu, plane=plane), A, k)


@case("manufactured3d", dims=3, levels=(0, 1, 2, 3), has_exact=True,
      description="3D manufactured sine solution on the unit cube, zero Dirichlet")
def manufactured3d(level: int, *, E: float = 1.0, nu: float = 0.3, pattern: str = "kuhn",
                   perturb: float = 0.0, seed: int = 0, A: tuple = (1.0, 0.5, 0.75),
                   k: tuple = ((1, 1, 1), (1, 1, 1), (1, 1, 1)), n0: int = 2) -> Problem:
    """Level ℓ: (n0·2^ℓ)³ cubes split by ``pattern``."""
    n = _cells(n0, level)
    mesh = perturbed(with_groups(box(n, n, n, pattern=pattern), boundary="boundary"),
                     perturb, seed)
    return _manufactured_problem("manufactured3d", level, mesh, Material(E=E, nu=nu), A, k)
