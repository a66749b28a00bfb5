"""Element quality and its effect on the error: the sliver / high-aspect-ratio study.

Quality measures (vectorised over all simplices):

- ``radius_ratio``: d·r/R (r the inradius, R the circumradius; 1 for the equilateral
  triangle / regular tetrahedron, → 0 for any degenerate shape, slivers included);
- ``simplex_angles``: the interior angles of triangles (3 per cell) or the dihedral
  angles of tetrahedra (6 per cell), from the barycentric gradients: the angle between
  the facets opposite vertices k and l is arccos(−∇λ_k·∇λ_l / |∇λ_k||∇λ_l|).

The study solves the 2D manufactured sine problem on mesh families whose quality degrades
in different ways, to show which measure predicts the error (Babuška & Aziz 1976: it is the
*maximum* angle, not the aspect ratio):

- "perturbed": the unit-square mesh with random interior node moves (cases.meshes.perturb);
- "stretched": n × (r·n) cells, right triangles of aspect ratio r (maximum angle 90°);
- "caps": the same rows of nodes, every other row shifted by half a cell, so the triangles
  between two rows are isosceles caps with apex angle 2·atan(r/2) → 180°;
- "tets": the 3D manufactured problem on Kuhn and five-tet cubes, perturbed (dihedral angles).

The radius ratio flags both "stretched" and "caps"; only the maximum angle separates them
(the numbers that showed it are in docs/decisions.md).
"""

from __future__ import annotations

from functools import partial
from itertools import combinations

import numpy as np
import pandas as pd

from femcheck.contracts.problem import BodyForce, Dirichlet, ExactSolution, Material, Mesh, Problem

# The manufactured field of cases.manufactured2d's defaults (A, k), reused on other meshes.
SINE_A = (1.0, 0.5)
SINE_K = ((1, 1), (2, 1))


def barycentric_gradients(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """∇λ_i of every simplex, (n_cells, dim+1, dim): the rows of J⁻¹ and minus their sum."""
    vertices = points[cells]
    jacobian = np.swapaxes(vertices[:, 1:] - vertices[:, :1], 1, 2)  # columns = edges
    inverse = np.linalg.inv(jacobian)  # rows = ∇λ_1..∇λ_d
    return np.concatenate([-inverse.sum(axis=1, keepdims=True), inverse], axis=1)


def simplex_angles(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Interior (2D) or dihedral (3D) angles in degrees, (n_cells, 3 or 6)."""
    gradients = barycentric_gradients(points, cells)
    unit = gradients / np.linalg.norm(gradients, axis=2, keepdims=True)
    pairs = list(combinations(range(cells.shape[1]), 2))
    cosines = np.stack([-np.einsum("nd,nd->n", unit[:, i], unit[:, j]) for i, j in pairs], axis=1)
    return np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)))


def radius_ratio(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """d·r/R per simplex (1 regular, → 0 degenerate; exactly 0 for a zero-measure one)."""
    with np.errstate(divide="ignore", invalid="ignore"):  # degenerate: R = ∞ (or 0/0)
        return np.nan_to_num(_radius_ratio(points, cells), nan=0.0)


def _radius_ratio(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    dim = points.shape[1]
    vertices = points[cells]
    if dim == 2:
        a, b, c = (np.linalg.norm(vertices[:, i] - vertices[:, j], axis=1)
                   for i, j in ((1, 2), (2, 0), (0, 1)))
        s = 0.5 * (a + b + c)
        area = np.sqrt(np.clip(s * (s - a) * (s - b) * (s - c), 0.0, None))  # Heron
        inradius, circumradius = area / s, a * b * c / (4.0 * area)
        return 2.0 * inradius / circumradius
    if dim != 3:
        raise ValueError(f"radius_ratio: simplices of dim 2 or 3, got {dim}")
    e = vertices[:, 1:] - vertices[:, :1]  # edges from vertex 0: a, b, c
    volume = np.abs(np.einsum("nd,nd->n", e[:, 0], np.cross(e[:, 1], e[:, 2]))) / 6.0
    faces = [np.cross(vertices[:, j] - vertices[:, i], vertices[:, k] - vertices[:, i])
             for i, j, k in combinations(range(4), 3)]
    surface = 0.5 * sum(np.linalg.norm(f, axis=1) for f in faces)
    squared = np.einsum("nkd,nkd->nk", e, e)
    # R = |a²(b×c) + b²(c×a) + c²(a×b)| / (12 V), edges a, b, c from one vertex
    numerator = (squared[:, 0, None] * np.cross(e[:, 1], e[:, 2])
                 + squared[:, 1, None] * np.cross(e[:, 2], e[:, 0])
                 + squared[:, 2, None] * np.cross(e[:, 0], e[:, 1]))
    circumradius = np.linalg.norm(numerator, axis=1) / (12.0 * volume)
    return 3.0 * (3.0 * volume / surface) / circumradius


def quality_summary(mesh: Mesh) -> dict[str, float]:
    """The worst radius ratio and the extreme angles of a mesh."""
    angles = simplex_angles(mesh.points, mesh.cells)
    return {"min_radius_ratio": float(radius_ratio(mesh.points, mesh.cells).min()),
            "min_angle_deg": float(angles.min()), "max_angle_deg": float(angles.max())}


# ------------------------------------------------------------------ mesh families


def stretched_mesh(n: int, ratio: int) -> Mesh:
    """n × (ratio·n) cells of the unit square: right triangles of aspect ratio ``ratio``."""
    from femcheck.cases.meshes import rectangle, with_groups

    return with_groups(rectangle(n, ratio * n, diagonal="right"), boundary="boundary")


def _zipper(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Triangles (local indices; upper row numbered after the lower one) of the strip
    between two rows of nodes sorted by x: advance along whichever row's next node comes
    first (on a tie, the row that lags behind), one triangle per step. The pattern is
    computed once per kind of strip."""
    i = j = 0
    triangles = []
    while i < len(lower) - 1 or j < len(upper) - 1:  # ~2n steps along one strip
        if j == len(upper) - 1 or (i < len(lower) - 1 and (
                lower[i + 1] < upper[j + 1]
                or (lower[i + 1] == upper[j + 1] and lower[i] <= upper[j]))):
            triangles.append((i, i + 1, len(lower) + j))
            i += 1
        else:
            triangles.append((i, len(lower) + j + 1, len(lower) + j))
            j += 1
    return np.array(triangles)


def cap_mesh(n: int, ratio: int) -> Mesh:
    """The rows of ``stretched_mesh`` with every other row shifted by half a cell width
    (plus its two end nodes), each strip between two rows cut into isosceles caps of
    base 1/n, height 1/(ratio·n) and apex angle 2·atan(ratio/2)."""
    from femcheck.cases.meshes import orient, side_groups

    rows = ratio * n
    even = np.linspace(0.0, 1.0, n + 1)
    odd = np.concatenate([[0.0], (np.arange(n) + 0.5) / n, [1.0]])
    sizes = np.where(np.arange(rows + 1) % 2, odd.size, even.size)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    x = np.concatenate([odd if j % 2 else even for j in range(rows + 1)])
    y = np.repeat(np.linspace(0.0, 1.0, rows + 1), sizes)
    points = np.column_stack([x, y])
    cells = []
    for parity, (low, high) in enumerate(((even, odd), (odd, even))):
        strips = np.arange(parity, rows, 2)  # the strips whose lower row has this parity
        local = _zipper(low, high)
        upper_start = starts[strips + 1, None, None] - starts[strips, None, None]
        offset = np.where(local < low.size, 0, upper_start - low.size)
        cells.append((starts[strips, None, None] + local[None] + offset).reshape(-1, 3))
    cells = orient(points, np.vstack(cells))
    return Mesh(points, cells, {"boundary": side_groups(points, cells)["boundary"]}, "caps")


def sine_problem(mesh: Mesh, *, E: float = 1.0, nu: float = 0.3, plane: str | None = "strain",
                 name: str = "manufactured-sine") -> Problem:
    """cases.manufactured's sine solution (zero on the boundary of the unit box) on ``mesh``."""
    from femcheck.cases.elasticity import lame
    from femcheck.cases.manufactured import sine_body_force, sine_displacement, sine_gradient

    dim = mesh.dim
    A = SINE_A if dim == 2 else (1.0, 0.5, 0.75)
    k = SINE_K if dim == 2 else ((1, 1, 1),) * 3
    plane = plane if dim == 2 else None
    lam, mu = lame(E, nu, plane)
    return Problem(
        name=name, level=0, mesh=mesh, material=Material(E=E, nu=nu, plane=plane),
        dirichlet=(Dirichlet("boundary", tuple(range(dim))),),
        body_forces=(BodyForce(sine_body_force(mesh.points, A=A, k=k, lam=lam, mu=mu)),),
        exact=ExactSolution(partial(sine_displacement, A=A, k=k), partial(sine_gradient, A=A, k=k)),
        description=f"manufactured sine solution on a {mesh.diagonal} mesh of {mesh.n_cells} cells")


def relative_errors(problem: Problem) -> dict[str, float]:
    """The oracle's L2 and H1 relative errors against the exact solution, and the H1 error
    of the nodal interpolant of the exact solution (what the maximum-angle condition is about)."""
    from femcheck import reference

    solution = reference.solve(problem)
    norms = reference.error_norms(problem, solution.displacement)
    interpolant = reference.error_norms(problem, problem.exact.displacement(problem.mesh.points))
    return {"l2_rel_error": norms["l2"] / norms["l2_exact"],
            "h1_rel_error": norms["h1"] / norms["h1_exact"],
            "h1_interp_rel_error": interpolant["h1"] / interpolant["h1_exact"]}


def _row(family: str, parameter: float, mesh: Mesh) -> dict:
    from femcheck.contracts.validation import validate

    problem = sine_problem(mesh)
    validate(problem)  # a family that produced a degenerate element stops here, named
    return {"family": family, "parameter": parameter, "n_cells": mesh.n_cells,
            "h_max": problem.h, **quality_summary(mesh), **relative_errors(problem)}


def quality_study(n: int = 8, ratios=(1, 2, 4, 8, 16), perturbations=(0.0, 0.15, 0.3, 0.45),
                  tet_level: int = 1) -> pd.DataFrame:
    """One row per mesh: family, its parameter (ratio or perturbation), quality, errors."""
    from femcheck.cases import build

    rows = []
    for fraction in perturbations:
        mesh = build("manufactured2d", 1, n0=n // 2, perturb=fraction, seed=3).mesh
        rows.append(_row("perturbed", fraction, mesh))
    for ratio in ratios:
        rows.append(_row("stretched", ratio, stretched_mesh(n, ratio)))
        rows.append(_row("caps", ratio, cap_mesh(n, ratio)))
    for pattern in ("kuhn", "five"):
        for fraction in perturbations:
            mesh = build("manufactured3d", tet_level, pattern=pattern, perturb=fraction,
                         seed=3).mesh
            rows.append(_row(f"tets-{pattern}", fraction, mesh))
    return pd.DataFrame(rows)
