"""Structured simplex meshes, their perturbation, orientation and boundary facet groups.

- ``rectangle``: an nx × ny grid of a rectangle, each cell split into triangles by a stated
  diagonal pattern. On coarse meshes the pattern changes results by up to a factor 2, so it
  is always a parameter and is recorded in ``Mesh.diagonal``. The names follow dolfinx's
  ``create_rectangle``: "right" splits each cell along the diagonal from its lower-left to
  its upper-right corner (/), "left" along the other one (\\, the slides' pattern),
  "alternating" switches between them in a checkerboard, "crossed" adds a centre node and
  cuts each cell into 4 triangles.
- ``box``: an nx × ny × nz grid of a box, each hexahedron split into tetrahedra: "kuhn" (6
  tets around the main diagonal, Kuhn/Freudenthal; conforming because every cube uses the
  same diagonal direction) or "five" (a central tet plus 4 corner tets, mirrored from cube
  to cube so that the face diagonals of neighbours match; conforming because the central
  tet always uses the vertices of even global parity i+j+k).
- ``perturb``: seeded random displacement of interior nodes, shrunk where an element would
  lose (or come close to losing) its positive orientation.
- ``orient``, ``group_facets``, ``side_groups``: orientation fixing and boundary facet
  groups selected by predicates on facet midpoints.

- ``BoxRecipe`` / ``recipe_box``: a box mesh described by its extents, divisions, split and
  side groups, so that a framework can build the identical mesh natively in parallel
  instead of receiving arrays. dolfinx's ``create_box`` (0.5.2) splits every cube into the
  six Kuhn tetrahedra with the same node numbering (x fastest): pattern "kuhn" reproduces
  it exactly (tests/test_scale.py compares the two meshes' tets as coordinate sets).

Boundary groups of the structured meshes are named "xmin", "xmax", "ymin", "ymax", "zmin",
"zmax" (one per side) and "boundary" (all boundary facets).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations
from typing import Callable

import numpy as np

from femcheck.contracts.geometry import boundary_facets, signed_measures
from femcheck.contracts.problem import Mesh

DIAGONALS = ("right", "left", "alternating", "crossed")
TET_PATTERNS = ("kuhn", "five")

Predicate = Callable[[np.ndarray], np.ndarray]


def orient(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Cells reordered to positive signed area/volume (counter-clockwise / right-handed).

    Swapping the last two vertices flips the sign of a simplex's measure. Each cell is
    fixed on its own: a consistently reversed mesh and one written with an arbitrary
    vertex order per cell are both valid and load. A folded (tangled) mesh also comes out
    positively oriented, which is why ``contracts.validation`` rejects overlapping cells
    (``TangledMesh``) after orientation, by the geometry of shared facets.
    """
    cells = np.array(cells, copy=True)
    if points.shape[1] == 1:
        return cells
    negative = signed_measures(points, cells) < 0
    cells[np.ix_(negative, [-2, -1])] = cells[np.ix_(negative, [-1, -2])]
    return cells


def group_facets(points: np.ndarray, facets: np.ndarray,
                 predicates: dict[str, Predicate]) -> dict[str, np.ndarray]:
    """Named facet groups: the facets whose midpoints satisfy each predicate.

    A predicate maps midpoints (n, dim) to a boolean mask (n,).
    """
    midpoints = points[facets].mean(axis=1)
    return {name: facets[np.asarray(rule(midpoints), dtype=bool)]
            for name, rule in predicates.items()}


def side_groups(points: np.ndarray, cells: np.ndarray) -> dict[str, np.ndarray]:
    """The boundary facets of a box-shaped mesh grouped by side, plus "boundary" (all).

    Every point lies in the box [min, max] of the points, so a facet whose nodes all lie on
    one of its side planes has cells on one side only: it is a boundary facet (two would
    overlap), and every boundary facet of a box lies on a side. So the facets are found
    plane by plane from which nodes lie on it, without matching all facets of all cells
    (contracts.geometry.boundary_facets): the same facets, in the same order (cell order,
    nodes sorted), ~10× faster on a million-dof box.
    """
    dim, n_vertices = points.shape[1], cells.shape[1]
    low, high = points.min(axis=0), points.max(axis=0)
    tol = 1e-12 * float(np.max(high - low))
    sides = [(f"{'xyz'[axis]}{side}", axis, value) for axis in range(dim)
             for side, value in (("min", low[axis]), ("max", high[axis]))]
    planes = np.zeros(len(points), dtype=np.uint8)  # bit s: the node lies on side s
    for bit, (_, axis, value) in enumerate(sides):
        planes |= (np.abs(points[:, axis] - value) <= tol).astype(np.uint8) << bit
    vertex_planes = planes[cells]
    near = np.flatnonzero(vertex_planes.any(axis=1))  # cells touching the boundary
    vertex_planes = vertex_planes[near]
    groups: dict[str, np.ndarray] = {}
    positions = []  # c·(d+1) + k of each side facet: its place in boundary_facets' order
    for bit, (name, _, _) in enumerate(sides):
        on_plane = (vertex_planes >> bit) & 1 == 1
        chosen = np.flatnonzero(on_plane.sum(axis=1) == n_vertices - 1)
        cell = near[chosen]
        omitted = np.argmin(on_plane[chosen], axis=1)  # the one vertex off the plane
        keep = np.ones((len(cell), n_vertices), dtype=bool)
        keep[np.arange(len(cell)), omitted] = False
        groups[name] = np.sort(cells[cell][keep].reshape(len(cell), n_vertices - 1), axis=1)
        positions.append(cell * n_vertices + omitted)
    order = np.argsort(np.concatenate(positions), kind="stable")
    groups["boundary"] = np.concatenate(list(groups.values()))[order]
    return groups


def _grid_points(counts: tuple[int, ...], lower, upper) -> np.ndarray:
    """Grid nodes numbered with x fastest: index = i + (nx+1)·(j + (ny+1)·k)."""
    axes = [np.linspace(lo, hi, n + 1) for lo, hi, n in zip(lower, upper, counts)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel(order="F") for g in grids], axis=1)


def _check_counts(**counts: int) -> None:
    for name, value in counts.items():
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} = {value!r}: the number of cells must be an integer ≥ 1")


def rectangle(nx: int, ny: int, x0: float = 0.0, x1: float = 1.0, y0: float = 0.0,
              y1: float = 1.0, diagonal: str = "right") -> Mesh:
    """Triangulation of [x0, x1] × [y0, y1] with nx × ny cells cut by ``diagonal``.

    Cells are numbered row by row (x fastest), 2 (or 4 for "crossed") triangles per cell;
    "crossed" appends the cell centres after the grid nodes.
    """
    _check_counts(nx=nx, ny=ny)
    if diagonal not in DIAGONALS:
        raise ValueError(f"diagonal = {diagonal!r}; choose one of {DIAGONALS}")
    points = _grid_points((nx, ny), (x0, y0), (x1, y1))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    i, j = i.ravel(), j.ravel()
    v0 = j * (nx + 1) + i
    v1, v2 = v0 + 1, v0 + nx + 1
    v3 = v2 + 1
    right = np.stack([np.stack([v0, v1, v3], 1), np.stack([v0, v3, v2], 1)], axis=1)
    left = np.stack([np.stack([v0, v1, v2], 1), np.stack([v1, v3, v2], 1)], axis=1)
    if diagonal == "right":
        cells = right
    elif diagonal == "left":
        cells = left
    elif diagonal == "alternating":
        cells = np.where(((i + j) % 2 == 0)[:, None, None], right, left)
    else:  # crossed: a centre node per cell, 4 triangles around it
        centre = len(points) + np.arange(nx * ny)
        points = np.vstack([points, points[v0] + 0.5 * (points[v3] - points[v0])])
        cells = np.stack([np.stack(pair + (centre,), 1)
                          for pair in ((v0, v1), (v1, v3), (v3, v2), (v2, v0))], axis=1)
    cells = orient(points, cells.reshape(-1, 3))
    return Mesh(points=points, cells=cells, boundaries=side_groups(points, cells),
                diagonal=diagonal)


def _cube_vertices(nx: int, ny: int, nz: int) -> tuple[np.ndarray, np.ndarray]:
    """Node indices of the 8 corners of every cube, corner (a, b, c) at column a + 2b + 4c;
    and each cube's parity (i + j + k) % 2."""
    i, j, k = (g.ravel(order="F") for g in
               np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    base = i + (nx + 1) * (j + (ny + 1) * k)
    bits = np.array([[a, b, c] for c in (0, 1) for b in (0, 1) for a in (0, 1)])
    offsets = bits[:, 0] + (nx + 1) * (bits[:, 1] + (ny + 1) * bits[:, 2])
    return base[:, None] + offsets[None, :], (i + j + k) % 2


def _kuhn_table() -> np.ndarray:
    """6 tets per cube: the monotone paths from corner 0 to corner 7, one per axis order."""
    paths = []
    for order in permutations(range(3)):
        corner, path = 0, [0]
        for axis in order:
            corner += 1 << axis
            path.append(corner)
        paths.append(path)
    return np.array(paths)


def _five_table(parity: int) -> np.ndarray:
    """5 tets per cube: the central tet on the corners whose global parity is even, and a
    corner tet at each odd corner with its three axis neighbours."""
    corner_parity = np.array([(bin(c).count("1") + parity) % 2 for c in range(8)])
    central = np.flatnonzero(corner_parity == 0)
    corners = [[c, c ^ 1, c ^ 2, c ^ 4] for c in np.flatnonzero(corner_parity == 1)]
    return np.array([central.tolist()] + corners)


def _oriented(table: np.ndarray, flipped: bool) -> np.ndarray:
    """A table of tets on the cube's corners (corner (a, b, c) at a + 2b + 4c), each row
    ordered as ``orient`` orders it on the unit cube, or on a mirrored one (``flipped``)."""
    unit = np.array([[a, b, c] for c in (0, 1) for b in (0, 1) for a in (0, 1)], dtype=float)
    return orient(-unit if flipped else unit, table)


def box(nx: int, ny: int, nz: int, lower=(0.0, 0.0, 0.0), upper=(1.0, 1.0, 1.0),
        pattern: str = "kuhn") -> Mesh:
    """Tetrahedral mesh of the box [lower, upper] with nx × ny × nz cubes split by ``pattern``
    ("kuhn": 6 tets per cube; "five": 5 tets per cube, alternating)."""
    _check_counts(nx=nx, ny=ny, nz=nz)
    if pattern not in TET_PATTERNS:
        raise ValueError(f"pattern = {pattern!r}; choose one of {TET_PATTERNS}")
    points = _grid_points((nx, ny, nz), lower, upper)
    corners, parity = _cube_vertices(nx, ny, nz)
    # Every cube is the unit cube scaled by the grid spacings: its tets have the unit
    # cube's orientation times the sign of the spacings' product, so the tables are
    # oriented once on the unit cube instead of every tet (the cells ``orient`` gives,
    # without two million signed volumes).
    flipped = np.prod(np.sign(np.subtract(upper, lower, dtype=float))) < 0
    if pattern == "kuhn":
        cells = corners[:, _oriented(_kuhn_table(), flipped)]
    else:
        tables = np.stack([_oriented(_five_table(0), flipped),
                           _oriented(_five_table(1), flipped)])  # (2, 5, 4)
        cells = corners[np.arange(len(parity))[:, None, None], tables[parity]]
    cells = cells.reshape(-1, 4)
    return Mesh(points=points, cells=cells, boundaries=side_groups(points, cells),
                diagonal=pattern)


def node_sizes(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Local mesh size at each node: its shortest incident edge."""
    size = np.full(len(points), np.inf)
    n_vertices = cells.shape[1]
    for a in range(n_vertices):
        for b in range(a + 1, n_vertices):
            length = np.linalg.norm(points[cells[:, b]] - points[cells[:, a]], axis=1)
            np.minimum.at(size, cells[:, a], length)
            np.minimum.at(size, cells[:, b], length)
    return size


def perturb(mesh: Mesh, fraction: float, seed: int = 0, min_ratio: float = 0.1) -> Mesh:
    """Move each interior node by up to ``fraction`` × its local mesh size in each axis.

    Boundary nodes stay put, so boundary groups keep their exact geometry (x = 0 stays
    x = 0). The displacement is drawn from a seeded RNG (the same seed gives the same mesh);
    wherever an element's measure would fall below ``min_ratio`` × its unperturbed measure
    (inverting it, or nearly), the displacements of its nodes are halved until none does.
    """
    if not (np.isfinite(fraction) and 0.0 <= fraction < 0.5):
        raise ValueError(f"perturb = {fraction!r}: the perturbation must be a fraction of the "
                         "local mesh size in [0, 0.5)")
    if fraction == 0.0:
        return mesh
    points, cells = mesh.points, mesh.cells
    rng = np.random.default_rng(seed)
    largest_step = fraction * node_sizes(points, cells)
    step = rng.uniform(-1.0, 1.0, size=points.shape) * largest_step[:, None]
    step[np.unique(boundary_facets(cells, len(points)))] = 0.0
    original = signed_measures(points, cells)
    for _ in range(60):  # each pass halves the offending steps; 2^-60 is below round-off
        moved = points + step
        bad = signed_measures(moved, cells) < min_ratio * original
        if not bad.any():
            break
        step[np.unique(cells[bad])] *= 0.5
    else:
        moved = points
    return Mesh(points=moved, cells=cells, boundaries=mesh.boundaries, diagonal=mesh.diagonal)


def node_at(points: np.ndarray, x, rtol: float = 1e-9) -> int:
    """Index of the node at coordinates x (an error if there is none)."""
    x = np.asarray(x, dtype=float)
    distance = np.linalg.norm(points - x, axis=1)
    node = int(np.argmin(distance))
    extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    if distance[node] > rtol * extent:
        raise ValueError(f"the mesh has no node at {x.tolist()} (nearest: node {node} at "
                         f"{points[node].tolist()})")
    return node


def with_groups(mesh: Mesh, **groups: str) -> Mesh:
    """The mesh keeping only the named boundary groups: ``with_groups(m, wall="xmin")``
    renames side "xmin" to "wall" and drops the others (adapters tag every group, and
    overlapping groups would be ambiguous for them)."""
    return Mesh(mesh.points, mesh.cells, {new: mesh.boundaries[old] for new, old in
                                          groups.items()}, mesh.diagonal)


#: the tet split of each framework's native box generator, in this module's pattern names
NATIVE_BOX_PATTERNS = {"dolfinx": "kuhn"}


@dataclass(frozen=True)
class BoxRecipe:
    """How to build a structured box mesh anywhere: extents, divisions, split, side groups.

    sides: (group name, side) pairs, side one of "xmin", "xmax", ..., "zmax": the group is
    every boundary facet on that plane, so a framework finds it by geometry alone.
    probes: (probe name, point, component) triples: the node at that point.
    """

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    counts: tuple[int, int, int]
    pattern: str = "kuhn"
    sides: tuple[tuple[str, str], ...] = ()
    probes: tuple[tuple[str, tuple[float, float, float], int], ...] = ()

    @property
    def groups(self) -> dict[str, str]:
        return dict(self.sides)

    @property
    def n_nodes(self) -> int:
        return int(np.prod(np.asarray(self.counts) + 1))

    def side_plane(self, side: str) -> tuple[int, float]:
        """(axis, coordinate) of the plane of side "xmin" ... "zmax"."""
        if len(side) != 4 or side[0] not in "xyz" or side[1:] not in ("min", "max"):
            raise ValueError(f"side = {side!r}; choose one of xmin, xmax, ymin, ymax, zmin, zmax")
        axis = "xyz".index(side[0])
        return axis, float((self.lower if side[1:] == "min" else self.upper)[axis])

    def node_index(self, x: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
        """The node number (x fastest, as ``box``) of each grid point in x (n, 3), found by
        rounding to the grid; an error names the first point that is not a grid node."""
        lower, upper = np.asarray(self.lower, float), np.asarray(self.upper, float)
        counts = np.asarray(self.counts)
        grid = (np.asarray(x, dtype=float)[:, :3] - lower) / (upper - lower) * counts
        ijk = np.rint(grid).astype(np.int64)
        bad = (np.abs(grid - ijk) > rtol * counts).any(axis=1) | (ijk < 0).any(axis=1) \
            | (ijk > counts).any(axis=1)
        if bad.any():
            first = int(np.argmax(bad))
            grid = "×".join(map(str, self.counts))
            raise ValueError(f"point {np.asarray(x)[first].tolist()} is not a node of the "
                             f"{grid} grid of box {self.lower}–{self.upper}")
        return ijk[:, 0] + (counts[0] + 1) * (ijk[:, 1] + (counts[1] + 1) * ijk[:, 2])


@dataclass(frozen=True)
class RecipeMesh(Mesh):
    """A Mesh that also carries the recipe it was built from (None: arrays only)."""

    recipe: BoxRecipe | None = None


def recipe_box(recipe: BoxRecipe) -> RecipeMesh:
    """The mesh ``recipe`` describes, keeping only its side groups, with the recipe attached."""
    mesh = with_groups(box(*recipe.counts, recipe.lower, recipe.upper, pattern=recipe.pattern),
                       **recipe.groups)
    return RecipeMesh(mesh.points, mesh.cells, mesh.boundaries, mesh.diagonal, recipe=recipe)
