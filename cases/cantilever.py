"""Cantilever beams: the 2D Timoshenko–Goodier beam (exact solution) and a 3D box beam.

``cantilever`` — Timoshenko & Goodier, Theory of Elasticity, §21: a beam of length L, depth
D and unit thickness, y measured from the neutral axis (y ∈ [−D/2, D/2]), I = D³/12, loaded
by a parabolic end shear of resultant P. In PLANE STRESS the exact field is

    u_x = −(P y / 6EI) [(6L − 3x) x + (2 + ν)(y² − D²/4)]
    u_y =  (P / 6EI) [3ν y² (L − x) + (4 + 5ν) D² x / 4 + (3L − x) x²]

with stresses σ_xx = −P (L − x) y / I, σ_yy = 0, σ_xy = (P / 2I)(D²/4 − y²) (derived from
this u, so the sign of the end shear is the one of this field: on x = L, n = (1, 0) and
t = σ·n = (0, (P/2I)(D²/4 − y²)), resultant +P in y, tip deflection upwards). The exact u
is prescribed (both components, nodal values) on x = 0 (group "clamped"), the traction t on
x = L (group "tip") as a P1 nodal field; y = ±D/2 are traction free, as in the exact field.
Tip deflection u_y(L, 0) = PL³/(3EI) + (4 + 5ν) P D² L / (24 E I). In plane strain the same
formulas hold with E → E/(1−ν²), ν → ν/(1−ν), which the case uses when plane="strain".
Defaults are the classic numbers of Augarde & Deeks (2008): L = 48, D = 12, E = 3e7,
ν = 0.3, P = 1000. Level ℓ: (4·ny0·2^ℓ) × (ny0·2^ℓ) square cells (ny0 even, so there is a
node on the neutral axis for the probe "tip_uy").

``cantilever3d`` — a box beam [0, L] × [−W/2, W/2] × [−H/2, H/2] of tetrahedra, clamped at
x = 0 (all components zero, group "clamped"), with a uniform shear traction P/(W·H) in +z on
x = L (group "tip"); probe "tip_uz" at the tip centre. No exact solution (the clamped end
and the uniform traction are not a beam-theory state); Timoshenko beam theory
δ ≈ PL³/(3EI) + PL/(κGA), κ = 5/6, is given by ``beam_theory_tip_deflection`` and in the
description only as a sanity bound.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from femcheck.cases.meshes import BoxRecipe, node_at, recipe_box, rectangle, with_groups
from femcheck.cases.meshes import perturb as perturbed
from femcheck.cases.registry import CaseError, case, positive
from femcheck.contracts.problem import (
    Dirichlet,
    ExactSolution,
    Material,
    Mesh,
    Probe,
    Problem,
    Traction,
)


def _plane_stress_constants(E: float, nu: float, plane: str) -> tuple[float, float]:
    """(E, ν) to put into the plane-stress formulas: plane strain maps to E/(1−ν²), ν/(1−ν)."""
    if plane == "strain":
        return E / (1.0 - nu**2), nu / (1.0 - nu)
    return E, nu


def timoshenko_displacement(x: np.ndarray, *, L: float, D: float, E: float, nu: float,
                            P: float) -> np.ndarray:
    """Exact plane-stress displacement (n, 2) of the end-loaded cantilever."""
    I = D**3 / 12.0
    X, Y = x[:, 0], x[:, 1]
    ux = -P * Y / (6 * E * I) * ((6 * L - 3 * X) * X + (2 + nu) * (Y**2 - D**2 / 4))
    uy = P / (6 * E * I) * (3 * nu * Y**2 * (L - X) + (4 + 5 * nu) * D**2 * X / 4
                            + (3 * L - X) * X**2)
    return np.stack([ux, uy], axis=1)


def timoshenko_gradient(x: np.ndarray, *, L: float, D: float, E: float, nu: float,
                        P: float) -> np.ndarray:
    """∂u_i/∂x_j (n, 2, 2) of ``timoshenko_displacement``."""
    I = D**3 / 12.0
    X, Y = x[:, 0], x[:, 1]
    c = P / (6 * E * I)
    gradient = np.empty((len(x), 2, 2))
    gradient[:, 0, 0] = -c * Y * (6 * L - 6 * X)
    gradient[:, 0, 1] = -c * ((6 * L - 3 * X) * X + (2 + nu) * (3 * Y**2 - D**2 / 4))
    gradient[:, 1, 0] = c * (-3 * nu * Y**2 + (4 + 5 * nu) * D**2 / 4 + 6 * L * X - 3 * X**2)
    gradient[:, 1, 1] = c * 6 * nu * Y * (L - X)
    return gradient


def end_shear(x: np.ndarray, *, D: float, P: float) -> np.ndarray:
    """Traction t = σ·n on the tip x = L: (0, (P/2I)(D²/4 − y²)), resultant P."""
    I = D**3 / 12.0
    t = np.zeros((len(x), 2))
    t[:, 1] = P / (2 * I) * (D**2 / 4 - x[:, 1] ** 2)
    return t


def tip_deflection(*, L: float, D: float, E: float, nu: float, P: float,
                   plane: str = "stress") -> float:
    """Exact u_y(L, 0) = PL³/(3EI) + (4+5ν)PD²L/(24EI) (per unit thickness)."""
    E, nu = _plane_stress_constants(E, nu, plane)
    I = D**3 / 12.0
    return P * L**3 / (3 * E * I) + (4 + 5 * nu) * P * D**2 * L / (24 * E * I)


def beam_rectangle(level: int, L: float, D: float, ny0: int,
                   diagonal: str) -> tuple[Mesh, int, int]:
    """[0, L] × [−D/2, D/2] with ny = ny0·2^ℓ cells across the depth, round(L/D·ny) along;
    returns (mesh, nx, ny).

    ny0 must be even, so that a row of nodes lies on the neutral axis (the tip probe).
    """
    if not isinstance(ny0, int) or ny0 < 2 or ny0 % 2:
        raise CaseError(f"parameter ny0 = {ny0!r} must be an even integer ≥ 2 (a node on "
                        "the neutral axis carries the tip probe)")
    ny = ny0 * 2**level
    nx = max(1, round(L / D * ny))
    return rectangle(nx, ny, 0.0, L, -D / 2, D / 2, diagonal=diagonal), nx, ny


@case("cantilever", dims=2, levels=(0, 1, 2, 3, 4), has_exact=True,
      description="Timoshenko–Goodier end-loaded cantilever, exact solution, plane stress")
def cantilever(level: int, *, L: float = 48.0, D: float = 12.0, E: float = 3e7,
               nu: float = 0.3, P: float = 1000.0, plane: str = "stress",
               diagonal: str = "right", ny0: int = 2, perturb: float = 0.0,
               seed: int = 0) -> Problem:
    """Level ℓ: round(L/D · ny) × ny cells with ny = ny0·2^ℓ across the depth."""
    positive(L=L, D=D)
    grid, nx, ny = beam_rectangle(level, L, D, ny0, diagonal)
    mesh = perturbed(with_groups(grid, clamped="xmin", tip="xmax"), perturb, seed)
    E_eff, nu_eff = _plane_stress_constants(E, nu, plane)
    field = dict(L=L, D=D, E=E_eff, nu=nu_eff, P=P)
    exact = ExactSolution(partial(timoshenko_displacement, **field),
                          partial(timoshenko_gradient, **field))
    tip = node_at(mesh.points, (L, 0.0))
    deflection = tip_deflection(L=L, D=D, E=E, nu=nu, P=P, plane=plane)
    return Problem(
        name="cantilever", level=level, mesh=mesh,
        material=Material(E=E, nu=nu, plane=plane, thickness=1.0),
        dirichlet=(Dirichlet("clamped", (0, 1), exact.displacement(mesh.points)),),
        tractions=(Traction("tip", end_shear(mesh.points, D=D, P=P)),),
        exact=exact,
        probes={"tip_uy": Probe(tip, 1)},
        description=f"Timoshenko beam L={L}, D={D}, P={P}, plane {plane}, {nx}×{ny} cells "
                    f"({diagonal}); exact tip u_y = {deflection:.6g}",
    )


def beam_theory_tip_deflection(*, L: float, W: float, H: float, E: float, nu: float,
                               P: float) -> float:
    """Timoshenko beam theory δ = PL³/(3EI) + PL/(κGA), κ = 5/6: a sanity bound only."""
    I = W * H**3 / 12.0
    G = E / (2 * (1 + nu))
    return P * L**3 / (3 * E * I) + P * L / (5.0 / 6.0 * G * W * H)


@case("cantilever3d", dims=3, levels=(0, 1, 2), has_exact=False,
      description="3D box cantilever of tetrahedra, clamped at x=0, uniform end shear in z")
def cantilever3d(level: int, *, L: float = 5.0, W: float = 1.0, H: float = 1.0,
                 E: float = 1000.0, nu: float = 0.3, P: float = 1.0, pattern: str = "kuhn",
                 n0: int = 2, perturb: float = 0.0, seed: int = 0) -> Problem:
    """Level ℓ: nz = n0·2^ℓ cells across the height, ny and nx in proportion.

    Unperturbed, the mesh carries its BoxRecipe (box, divisions, split, "clamped" = side
    xmin, "tip" = side xmax): FEniCSx then builds the identical mesh natively with
    ``create_box`` (option native_mesh, automatic above a size; pattern "kuhn" only, the
    split create_box uses) and maps its nodes back by coordinates. Perturbed, or with
    pattern "five", every code receives the arrays. dofs = 3 (nx+1)(ny+1)(nz+1): n0 = 2
    gives 1e4 dofs at level 2 and 5.3e5 at level 4, n0 = 10 gives 1.0e6 at level 2.
    """
    positive(L=L, W=W, H=H)
    if not isinstance(n0, int) or n0 < 2 or n0 % 2:
        raise CaseError(f"parameter n0 = {n0!r} must be an even integer ≥ 2 (a node at the "
                        "tip centre carries the probe)")
    nz = n0 * 2**level
    ny = max(2, 2 * round(W / H * nz / 2))
    nx = max(1, round(L / H * nz))
    recipe = BoxRecipe((0.0, -W / 2, -H / 2), (L, W / 2, H / 2), (nx, ny, nz), pattern,
                       sides=(("clamped", "xmin"), ("tip", "xmax")),
                       probes=(("tip_uz", (L, 0.0, 0.0), 2),))
    # perturbed() returns a plain Mesh: a perturbed grid has no recipe and runs from arrays
    mesh = perturbed(recipe_box(recipe), perturb, seed)
    bound = beam_theory_tip_deflection(L=L, W=W, H=H, E=E, nu=nu, P=P)
    return Problem(
        name="cantilever3d", level=level, mesh=mesh,
        material=Material(E=E, nu=nu),
        dirichlet=(Dirichlet("clamped", (0, 1, 2)),),
        tractions=(Traction("tip", np.array([0.0, 0.0, P / (W * H)])),),
        probes={name: Probe(node_at(mesh.points, point), component)
                for name, point, component in recipe.probes},
        description=f"3D cantilever {L}×{W}×{H}, {mesh.n_cells} tets ({pattern}), end shear "
                    f"P={P} in z; beam theory (sanity bound, not exact) tip u_z ≈ {bound:.6g}",
    )
