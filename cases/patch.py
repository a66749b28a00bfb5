"""Patch tests: a linear displacement u = c + G x prescribed on the whole boundary of an
irregular (perturbed) mesh, no loads.

A linear u has constant stress, so it solves the equations exactly with zero body force,
and P1 elements must reproduce it to round-off at every interior node, on any mesh: the
most basic consistency check of an element, an assembly and a Dirichlet treatment.
``patch2d`` (unit square, plane mode a parameter) and ``patch3d`` (unit cube); group
"boundary" carries all boundary facets, constrained in every component.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from femcheck.cases.meshes import box, rectangle, with_groups
from femcheck.cases.meshes import perturb as perturbed
from femcheck.cases.registry import CaseError, case
from femcheck.contracts.problem import Dirichlet, ExactSolution, Material, Mesh, Problem


def linear_displacement(x: np.ndarray, *, c, G) -> np.ndarray:
    """u(x) = c + G x for points x (n, dim)."""
    return np.asarray(c, dtype=float)[None, :] + x @ np.asarray(G, dtype=float).T


def linear_gradient(x: np.ndarray, *, c, G) -> np.ndarray:
    """∇u = G at every point: (n, dim, dim)."""
    return np.broadcast_to(np.asarray(G, dtype=float), (len(x),) + np.shape(G)).copy()


def _patch_problem(name: str, level: int, mesh: Mesh, material: Material, c, G) -> Problem:
    dim = mesh.dim
    if np.shape(c) != (dim,) or np.shape(G) != (dim, dim):
        raise CaseError(f"case {name!r}: c must have shape ({dim},) and G ({dim}, {dim}); "
                        f"got {np.shape(c)} and {np.shape(G)}")
    exact = ExactSolution(partial(linear_displacement, c=c, G=G),
                          partial(linear_gradient, c=c, G=G))
    return Problem(
        name=name, level=level, mesh=mesh, material=material,
        dirichlet=(Dirichlet("boundary", tuple(range(dim)), exact.displacement(mesh.points)),),
        exact=exact,
        description=f"patch test: u = c + G x on the boundary of {mesh.n_cells} perturbed "
                    "simplices; P1 must reproduce it exactly",
    )



@case("patch2d", dims=2, levels=(0, 1, 2), has_exact=True,
      description="2D patch test: linear field on a perturbed mesh of the unit square")
def patch2d(level: int, *, E: float = 1.0, nu: float = 0.3, plane: str = "strain",
            diagonal: str = "right", perturb: float = 0.25, seed: int = 0,
            c: tuple = (0.01, -0.02), G: tuple = ((0.01, 0.02), (-0.015, 0.03))) -> Problem:
    """Level ℓ: 4·2^ℓ × 4·2^ℓ cells, interior nodes perturbed."""
    n = 4 * 2**level
    mesh = perturbed(with_groups(rectangle(n, n, diagonal=diagonal), boundary="boundary"),
                     perturb, seed)
    return _patch_problem("patch2d", level, mesh, Material(E=E, nu=nu, plane=plane), c, G)


@case("patch3d", dims=3, levels=(0, 1, 2), has_exact=True,
      description="3D patch test: linear field on a perturbed mesh of the unit cube")
def patch3d(level: int, *, E: float = 1.0, nu: float = 0.3, pattern: str = "kuhn",
            perturb: float = 0.25, seed: int = 0, c: tuple = (0.01, -0.02, 0.005),
            G: tuple = ((0.01, 0.02, -0.01), (-0.015, 0.03, 0.005),
                        (0.02, -0.01, -0.025))) -> Problem:
    """Level ℓ: (3·2^ℓ)³ cubes split by ``pattern``, interior nodes perturbed."""
    n = 3 * 2**level
    mesh = perturbed(with_groups(box(n, n, n, pattern=pattern), boundary="boundary"),
                     perturb, seed)
    return _patch_problem("patch3d", level, mesh, Material(E=E, nu=nu), c, G)
