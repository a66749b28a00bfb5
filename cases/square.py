"""The slides' worked example (Hirai, slides 23-37): a 2 × 1 plate fixed to a wall, pulled
by a uniform pressure on its opposite edge.

Level 0 is the slides' mesh exactly: nodes P0=(0,0), P1=(1,0), P2=(2,0), P3=(0,1),
P4=(1,1), P5=(2,1) in that order and triangles T0=P0P1P3, T1=P1P4P3, T2=P1P2P4, T3=P2P5P4
(the "left" diagonal pattern of ``cases.meshes.rectangle`` with 2 × 1 cells). Level ℓ ≥ 1
refines the same rectangle into 2·2^ℓ × 2^ℓ cells with the same diagonal pattern. Edge
P0P3 (x = 0, group "wall") is fixed in both components; the uniform pressure p = [p_ξ, p_η]
acts on edge P2P5 (x = 2, group "loaded"), i.e. nodal forces (|P2P5| h/2) p at P2 and P5.

The slides' Lamé constant λ = νE/((1+ν)(1−2ν)) is the 3D one, so the slides' model is
PLANE STRAIN; that is the default. The slides fix no material values for this example;
the defaults E = 30, ν = 0.35 are the ones of their viscoelastic example (slide 42). The
extracted text gives the thickness as "2" with digits possibly lost, so h is a parameter
(default 1). No exact solution: the checks are agreement between solvers and equilibrium
(the wall reactions balance the pressure load).
"""

from __future__ import annotations

import numpy as np

from femcheck.cases.meshes import node_at, rectangle, with_groups
from femcheck.cases.meshes import perturb as perturbed
from femcheck.cases.registry import case, positive
from femcheck.contracts.problem import Dirichlet, Material, Probe, Problem, Traction


@case("square", dims=2, levels=(0, 1, 2, 3), has_exact=False,
      description="the slides' 2×1 plate (4 triangles at level 0), wall at x=0, uniform "
                  "pressure on x=2; plane strain")
def square(level: int, *, E: float = 30.0, nu: float = 0.35, plane: str = "strain",
           thickness: float = 1.0, pressure: tuple[float, float] = (0.5, -1.0),
           diagonal: str = "left", perturb: float = 0.0, seed: int = 0) -> Problem:
    """The slides' example at level 0; 2·2^ℓ × 2^ℓ cells of the same rectangle at level ℓ."""
    positive(thickness=thickness)
    grid = rectangle(2 * 2**level, 2**level, 0.0, 2.0, 0.0, 1.0, diagonal=diagonal)
    mesh = perturbed(with_groups(grid, wall="xmin", loaded="xmax"), perturb, seed)
    corner = node_at(mesh.points, (2.0, 1.0))  # P5
    return Problem(
        name="square", level=level, mesh=mesh,
        material=Material(E=E, nu=nu, plane=plane, thickness=thickness),
        dirichlet=(Dirichlet("wall", (0, 1)),),
        tractions=(Traction("loaded", np.asarray(pressure, dtype=float)),),
        probes={"P5_ux": Probe(corner, 0), "P5_uy": Probe(corner, 1)},
        compute=("displacement", "strain_energy", "reactions"),
        description=f"slides' plate 2×1, {mesh.n_cells} triangles ({diagonal}), wall x=0, "
                    f"pressure {tuple(pressure)} on x=2, plane {plane}, h={thickness}",
    )
