"""Small hand-built Problems for the adapter tests (independent of cases/).

Each factory is deterministic, so ``"tests.adapter_problems:build"`` can rebuild the same
Problem in an isolated child process.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.problem import (
    BodyForce,
    Dirichlet,
    Material,
    Mesh,
    PointLoad,
    Problem,
    Traction,
)


def structured_triangles(nx: int, ny: int, length: float, height: float):
    """Points, counter-clockwise "right"-diagonal triangles and the four sides' edges."""
    x, y = np.meshgrid(np.linspace(0, length, nx + 1), np.linspace(0, height, ny + 1),
                       indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel()])
    node = np.arange(points.shape[0]).reshape(nx + 1, ny + 1)
    a, b = node[:-1, :-1].ravel(), node[1:, :-1].ravel()
    c, d = node[1:, 1:].ravel(), node[:-1, 1:].ravel()
    cells = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])

    def side(line: np.ndarray) -> np.ndarray:
        return np.column_stack([line[:-1], line[1:]])

    boundaries = {"left": side(node[0, :]), "right": side(node[-1, :]),
                  "bottom": side(node[:, 0]), "top": side(node[:, -1])}
    return points, cells, boundaries


def structured_tetrahedra(n: int, size: tuple[float, float, float]):
    """A box split into n³ cubes of 6 tetrahedra each (positively oriented), and its faces."""
    axes = [np.linspace(0, s, n + 1) for s in size]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    node = np.arange(points.shape[0]).reshape(n + 1, n + 1, n + 1)

    def corner(i: int, j: int, k: int) -> np.ndarray:
        return node[i:n + i, j:n + j, k:n + k].ravel()

    v = [corner(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)]  # v[4i+2j+k]
    paths = [(4, 6), (4, 5), (2, 6), (2, 3), (1, 5), (1, 3)]  # Kuhn: 0 → … → 7 through 2 corners
    cells = np.vstack([np.column_stack([v[0], v[p], v[q], v[7]]) for p, q in paths])
    e = points[cells[:, 1:]] - points[cells[:, :1]]
    inverted = np.linalg.det(e) < 0
    cells[inverted, 1], cells[inverted, 2] = cells[inverted, 2].copy(), cells[inverted, 1].copy()

    # Boundary facets: the cell faces seen once, grouped by the box face holding them.
    boundaries = {"x0": node[0], "x1": node[-1], "y0": node[:, 0], "y1": node[:, -1],
                  "z0": node[:, :, 0], "z1": node[:, :, -1]}
    all_faces = np.sort(np.vstack([cells[:, [1, 2, 3]], cells[:, [0, 2, 3]], cells[:, [0, 1, 3]],
                                   cells[:, [0, 1, 2]]]), axis=1)
    unique, counts = np.unique(all_faces, axis=0, return_counts=True)
    exterior = unique[counts == 1]
    groups = {}
    for name, square in boundaries.items():
        on_face = np.isin(exterior, square.ravel()).all(axis=1)
        groups[name] = exterior[on_face]
    return points, cells, groups


def plate(nx: int = 6, ny: int = 3, plane: str = "stress",
          prescribed_shift: float = 0.0) -> Problem:
    """A 2 × 1 plate: left edge clamped (optionally shifted in y), every load type present.

    Traction on the right edge (a varying P1 field), a body force, a point load at the
    top-right corner; with ``prescribed_shift`` the left edge's y is prescribed non-zero.
    """
    points, cells, boundaries = structured_triangles(nx, ny, 2.0, 1.0)
    n = len(points)
    traction = np.column_stack([0.3 + 0.1 * points[:, 1], -1.0 + 0.5 * points[:, 1] ** 2])
    shift = np.column_stack([np.zeros(n), prescribed_shift * (1.0 + points[:, 1])])
    corner = int(np.argmax(points[:, 0] + points[:, 1]))
    return Problem(
        name="plate", level=0,
        mesh=Mesh(points, cells, boundaries, diagonal="right"),
        material=Material(E=1000.0, nu=0.3, plane=plane, thickness=0.5),
        dirichlet=(Dirichlet("left", (0, 1), shift if prescribed_shift else None),),
        tractions=(Traction("right", traction),),
        body_forces=(BodyForce(np.array([0.0, -0.2])),),
        point_loads=(PointLoad(corner, np.array([0.5, 0.25])),),
        params={"nx": nx, "ny": ny, "plane": plane, "prescribed_shift": prescribed_shift},
    )


def box(n: int = 3, prescribed_shift: float = 0.0) -> Problem:
    """A 2 × 1 × 1 box, x0 face fixed (x0 face's z optionally prescribed), x1 face traction,
    gravity-like body force; also a roller on y0 in y only (a per-component condition)."""
    points, cells, boundaries = structured_tetrahedra(n, (2.0, 1.0, 1.0))
    nn = len(points)
    shift = np.column_stack([np.zeros(nn), np.zeros(nn), prescribed_shift * (1.0 + points[:, 1])])
    return Problem(
        name="box", level=0,
        mesh=Mesh(points, cells, boundaries),
        material=Material(E=200.0, nu=0.25),
        dirichlet=(Dirichlet("x0", (0, 1, 2), shift if prescribed_shift else None),
                   Dirichlet("y0", (1,))),
        tractions=(Traction("x1", np.array([0.0, 0.1, -0.5])),),
        body_forces=(BodyForce(np.column_stack([np.zeros(nn), np.zeros(nn),
                                                -0.3 * points[:, 0]])),),
        point_loads=(PointLoad(nn - 1, np.array([0.0, 0.0, -0.2])),),
        params={"n": n, "prescribed_shift": prescribed_shift},
    )


def permuted(problem: Problem, seed: int = 0) -> tuple[Problem, np.ndarray]:
    """The same Problem with its nodes renumbered (cells, facets, fields, loads with them).

    Returns the Problem and ``new_of_old`` (old node i is new node new_of_old[i]).
    """
    from dataclasses import replace

    rng = np.random.default_rng(seed)
    n = problem.mesh.n_nodes
    new_of_old = rng.permutation(n)
    old_of_new = np.argsort(new_of_old)

    def field(v):
        return v if v is None or np.ndim(v) == 1 else np.asarray(v)[old_of_new]

    mesh = problem.mesh
    cells = new_of_old[mesh.cells][rng.permutation(mesh.n_cells)]

    def shuffled_facets(facets: np.ndarray) -> np.ndarray:
        """Renumbered, reordered, and every other facet's node order reversed."""
        facets = new_of_old[facets][rng.permutation(len(facets))]
        facets[::2] = facets[::2, ::-1]
        return facets

    return replace(
        problem,
        mesh=Mesh(mesh.points[old_of_new], cells,
                  {k: shuffled_facets(f) for k, f in mesh.boundaries.items()},
                  mesh.diagonal),
        dirichlet=tuple(replace(d, values=field(d.values)) for d in problem.dirichlet),
        tractions=tuple(replace(t, values=field(t.values)) for t in problem.tractions),
        body_forces=tuple(replace(b, values=field(b.values)) for b in problem.body_forces),
        point_loads=tuple(replace(p, node=int(new_of_old[p.node])) for p in problem.point_loads),
        params={**problem.params, "permutation_seed": seed},
    ), new_of_old


PROBLEMS = {"plate": plate, "box": box}


def build(name: str, level: int = 0, **params) -> Problem:
    """The isolation factory: ``build("plate", 0, plane="strain")``; ``permute=seed`` renumbers."""
    seed = params.pop("permute", None)
    problem = PROBLEMS[name](**params)
    return problem if seed is None else permuted(problem, seed)[0]
