"""The single tetrahedron of the slides (Hirai, slides 44-58) and the cube it generalises to.

Level 0 is one unit right tetrahedron P0=(0,0,0), P1=(1,0,0), P2=(0,1,0), P3=(0,0,1) (positive
volume 1/6). Its three faces on the coordinate planes are on rollers: the normal component
is fixed on x = 0 (group "xmin", nodes P0 P2 P3), y = 0 ("ymin", P0 P1 P3) and z = 0 ("zmin",
P0 P1 P2). That removes all six rigid-body motions (it contains the classic 3-2-1
constraint: P0 fixed in x, y, z, P1 in y, z, P2 in z) and leaves the element free to
expand. A uniform pressure p acts on the oblique face P1P2P3 (group "loaded", traction −p n
with n = (1, 1, 1)/√3).

Levels ℓ ≥ 1 mesh the unit cube with n = 2^(ℓ−1) cubes per side: rollers on x = 0, y = 0,
z = 0 and the pressure p on x = 1, y = 1, z = 1 (groups "xmax", "ymax", "zmax").

In both, the stress is hydrostatic, σ = −p I, and the exact displacement is the linear
field u = −p (1 − 2ν)/E · x, which P1 elements reproduce exactly: a solver must match it to
round-off on every mesh (probe "apex_uz" at (0, 0, 1)).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from femcheck.cases.meshes import box, node_at, with_groups
from femcheck.cases.meshes import perturb as perturbed
from femcheck.cases.patch import linear_displacement, linear_gradient
from femcheck.cases.registry import case, positive
from femcheck.contracts.problem import (
    Dirichlet,
    ExactSolution,
    Material,
    Mesh,
    Probe,
    Problem,
    Traction,
)


def unit_tetrahedron() -> Mesh:
    """One right tetrahedron with its four faces as groups xmin, ymin, zmin, loaded."""
    points = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    faces = {"xmin": [[0, 2, 3]], "ymin": [[0, 1, 3]], "zmin": [[0, 1, 2]],
             "loaded": [[1, 2, 3]]}
    return Mesh(points, np.array([[0, 1, 2, 3]]),
                {k: np.array(v) for k, v in faces.items()}, diagonal=None)


@case("tetrahedron", dims=3, levels=(0, 1, 2, 3), has_exact=True,
      description="the slides' single tetrahedron (cube of tets at level ≥ 1) on rollers "
                  "under pressure; exact linear solution")
def tetrahedron(level: int, *, E: float = 1.0, nu: float = 0.3, pressure: float = 1.0,
                pattern: str = "kuhn", perturb: float = 0.0, seed: int = 0) -> Problem:
    """Level 0: one tetrahedron; level ℓ ≥ 1: unit cube of 2^(ℓ−1) cubes per side."""
    positive(pressure=pressure)
    if level == 0:
        mesh = unit_tetrahedron()
        normals = {"loaded": np.ones(3) / np.sqrt(3.0)}
    else:
        n = 2 ** (level - 1)
        grid = box(n, n, n, pattern=pattern)
        sides = ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax")
        mesh = perturbed(with_groups(grid, **{side: side for side in sides}), perturb, seed)
        normals = {"xmax": np.eye(3)[0], "ymax": np.eye(3)[1], "zmax": np.eye(3)[2]}
    strain = -pressure * (1.0 - 2.0 * nu) / E
    field = dict(c=(0.0, 0.0, 0.0), G=tuple(map(tuple, strain * np.eye(3))))
    return Problem(
        name="tetrahedron", level=level, mesh=mesh, material=Material(E=E, nu=nu),
        dirichlet=tuple(Dirichlet(side, (axis,)) for axis, side in
                        enumerate(("xmin", "ymin", "zmin"))),
        tractions=tuple(Traction(name, -pressure * n) for name, n in normals.items()),
        exact=ExactSolution(partial(linear_displacement, **field),
                            partial(linear_gradient, **field)),
        probes={"apex_uz": Probe(node_at(mesh.points, (0.0, 0.0, 1.0)), 2)},
        description=f"{mesh.n_cells} tetrahedra on rollers, pressure {pressure}; exact "
                    f"u = {strain:.6g}·x",
    )
