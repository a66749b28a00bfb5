"""Write the mesh families of the benchmark examples (gmsh 2.2 files via meshio).

    .venv/bin/python examples/make_meshes.py        # rewrites examples/*/*.msh

Each mesh is a P1 simplex mesh with named boundary groups (gmsh physical lines or
triangles) for the conditions of its case file; no group holds single facets: pressures
are stated in the case files. Level ℓ doubles the divisions of level ℓ − 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import Delaunay

from femcheck.cases.mesh_writer import write_gmsh

HERE = Path(__file__).resolve().parent


def mapped_quadrilateral(n_s: int, n_t: int, corner) -> tuple[np.ndarray, np.ndarray,
                                                              dict[str, np.ndarray]]:
    """Triangles of the image of [0, 1]² under ``corner(s, t) -> (x, y)``, n_s × n_t cells
    (each cut along alternating diagonals), and its sides s0, s1, t0, t1 as line groups."""
    s, t = np.meshgrid(np.linspace(0, 1, n_s + 1), np.linspace(0, 1, n_t + 1), indexing="ij")
    points = np.column_stack(corner(s.ravel(), t.ravel()))
    node = np.arange((n_s + 1) * (n_t + 1)).reshape(n_s + 1, n_t + 1)
    a, b = node[:-1, :-1].ravel(), node[1:, :-1].ravel()
    c, d = node[1:, 1:].ravel(), node[:-1, 1:].ravel()
    flip = ((np.arange(n_s)[:, None] + np.arange(n_t)[None, :]) % 2).ravel() == 1
    first = np.where(flip[:, None], np.column_stack([a, b, d]), np.column_stack([a, b, c]))
    second = np.where(flip[:, None], np.column_stack([b, c, d]), np.column_stack([a, c, d]))
    cells = np.vstack([first, second])
    area = np.cross(points[cells[:, 1]] - points[cells[:, 0]],
                    points[cells[:, 2]] - points[cells[:, 0]])
    cells[area < 0] = cells[area < 0][:, [0, 2, 1]]
    sides = {"s0": node[0, :], "s1": node[-1, :], "t0": node[:, 0], "t1": node[:, -1]}
    groups = {name: np.column_stack([line[:-1], line[1:]]) for name, line in sides.items()}
    return points, cells, groups


def lame_cylinder(level: int, folder: Path = HERE) -> None:
    """A quarter of the thick cylinder a = 0.1 ≤ r ≤ b = 0.2 (polar grid: 2·2^ℓ radial ×
    6·2^ℓ angular cells); groups inner, outer, xsym (x = 0), ysym (y = 0)."""
    a, b = 0.1, 0.2
    n_r = 2 * 2**level

    def corner(s, t):
        radius, angle = a + (b - a) * s, 0.5 * np.pi * t
        x, y = radius * np.cos(angle), radius * np.sin(angle)
        return np.where(np.abs(x) < 1e-15, 0.0, x), y

    points, cells, sides = mapped_quadrilateral(n_r, 3 * n_r, corner)
    groups = {"inner": sides["s0"], "outer": sides["s1"], "ysym": sides["t0"],
              "xsym": sides["t1"]}
    write_gmsh(folder / "lame_cylinder" / f"cylinder_{level}.msh", points, cells, groups)


def nafems_le1(level: int, folder: Path = HERE) -> None:
    """NAFEMS LE1's quarter elliptic membrane between (x/2)² + y² = 1 and
    (x/3.25)² + (y/2.75)² = 1, in metres × ... as in the benchmark (lengths in m, stresses
    in MPa); each ray θ joins the two ellipses (3·2^ℓ × 6·2^ℓ cells); groups inner, outer,
    ab (y = 0) and cd (x = 0)."""
    n_r = 3 * 2**level

    def corner(s, t):
        angle = 0.5 * np.pi * t
        inner = np.array([2.0 * np.cos(angle), 1.0 * np.sin(angle)])
        outer = np.array([3.25 * np.cos(angle), 2.75 * np.sin(angle)])
        x, y = inner + s * (outer - inner)
        return np.where(np.abs(x) < 1e-15, 0.0, x), y

    points, cells, sides = mapped_quadrilateral(n_r, 2 * n_r, corner)
    groups = {"inner": sides["s0"], "outer": sides["s1"], "ab": sides["t0"], "cd": sides["t1"]}
    # binary: the finest levels are 1e4-1e5 nodes (the stress at D converges at order 1)
    write_gmsh(folder / "nafems_le1" / f"le1_{level}.msh", points, cells, groups, binary=True)


def timoshenko_cantilever(level: int, folder: Path = HERE) -> None:
    """The Timoshenko–Goodier beam [0, 48] × [−6, 6] (4·n × n cells, n = 2·2^ℓ); groups
    clamped (x = 0) and tip (x = 48)."""
    n = 2 * 2**level
    points, cells, sides = mapped_quadrilateral(4 * n, n, lambda s, t: (48.0 * s, 12.0 * t - 6.0))
    groups = {"clamped": sides["s0"], "tip": sides["s1"]}
    write_gmsh(folder / "timoshenko_cantilever" / f"beam_{level}.msh", points, cells, groups)


# MacNeal & Harder (1985), the unit-cube version of their 3D patch test: the eight inner
# nodes (as in e.g. Altair's and Abaqus' verification manuals).
MACNEAL_HARDER_INNER = np.array([
    [0.249, 0.342, 0.192], [0.826, 0.288, 0.288], [0.850, 0.649, 0.263],
    [0.273, 0.750, 0.230], [0.320, 0.186, 0.643], [0.677, 0.305, 0.683],
    [0.788, 0.693, 0.644], [0.165, 0.745, 0.702],
])


def macneal_harder_patch(folder: Path = HERE) -> None:
    """The unit cube's 8 corners and 8 irregular inner nodes, tetrahedralised (Delaunay);
    its faces are the group "boundary"."""
    corners = np.array([[x, y, z] for z in (0.0, 1.0) for y in (0.0, 1.0) for x in (0.0, 1.0)])
    points = np.vstack([corners, MACNEAL_HARDER_INNER])
    cells = Delaunay(points).simplices
    edges = points[cells[:, 1:]] - points[cells[:, :1]]
    volume = np.linalg.det(edges) / 6.0
    cells = cells[np.abs(volume) > 1e-12]  # Qhull's flat slivers on the cube's faces, if any
    volume = volume[np.abs(volume) > 1e-12]
    cells[volume < 0] = cells[volume < 0][:, [0, 2, 1, 3]]
    if not np.isclose(np.abs(volume).sum(), 1.0, rtol=1e-12):
        raise RuntimeError(f"the tetrahedra fill {np.abs(volume).sum()} of the unit cube")
    faces = np.sort(np.vstack([cells[:, [1, 2, 3]], cells[:, [0, 2, 3]], cells[:, [0, 1, 3]],
                               cells[:, [0, 1, 2]]]), axis=1)
    unique, counts = np.unique(faces, axis=0, return_counts=True)
    write_gmsh(folder / "macneal_harder" / "patch.msh", points, cells,
               {"faces": unique[counts == 1]})


def main(folder: Path = HERE) -> None:
    """Every mesh of the examples, into ``folder``/<example>/ (default: examples/)."""
    for level in range(5):
        lame_cylinder(level, folder)
        timoshenko_cantilever(level, folder)
    for level in range(6):
        nafems_le1(level, folder)
    macneal_harder_patch(folder)


if __name__ == "__main__":
    main()
