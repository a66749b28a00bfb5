"""A case file's values as P1 nodal fields: numbers, expressions, pressures, exact solutions.

Every load and prescribed value becomes a nodal field (the P1 decision of the Problem
contract): an expression of x, y, z (``cases.expressions``) is evaluated at the nodes, so
every code gets the same interpolated field and integrates it exactly.

A pressure p (a number or an expression) on a boundary group is the traction t = −p n,
n the outward unit normal: p > 0 pushes on the surface (a pressurised vessel's inside), p < 0
pulls. n is taken at the nodes as the (length/area-weighted) average of the normals of the
group's facets around each node, which on a polygon inscribed in a curved surface is the
normal of that surface to second order. A group with a corner (two facets meeting at a node
at more than ``CORNER_DEGREES``) has no normal there, and is refused: split it into groups
without corners.

In a case file with a ``[dynamics]`` table, loads and prescribed values may use time ``t``:
the functions below then take the ``time`` to evaluate at (None: a static value, where t
is an error naming the key).

Faults raise ``FieldError(key, message)``; ``cases.mesh_file`` adds the file's name.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Mapping

import numpy as np

from femcheck.cases.expressions import Expression, ExpressionError, parse_expression
from femcheck.contracts.geometry import cell_facets, facet_keys
from femcheck.contracts.problem import ExactSolution, Mesh

# Facet normals at a node further apart than this make a corner: no pressure direction.
CORNER_DEGREES = 30.0


class FieldError(ValueError):
    """A value that cannot become a field; ``key`` is its key path in the description."""

    def __init__(self, key: str, message: str, token: str | None = None):
        super().__init__(message)
        self.key, self.token = key, token


def expression(text: str, constants: Mapping[str, float], key: str,
               time: bool = False) -> Expression:
    """``text`` parsed (``t`` a name iff ``time``), or FieldError naming ``key`` and the
    offending token."""
    try:
        return _parsed(text, tuple(sorted(constants.items())), time)
    except ExpressionError as error:
        raise FieldError(key, str(error), error.token) from None


@lru_cache(maxsize=1024)
def _parsed(text: str, constants: tuple[tuple[str, float], ...], time: bool) -> Expression:
    """parse_expression, kept: a load of t is evaluated again at every time step."""
    return parse_expression(text, dict(constants), time=time)


def scalar_field(value: float | str, points: np.ndarray, constants: Mapping[str, float],
                 key: str, time: float | None = None, order: int = 0) -> np.ndarray:
    """A number or an expression at every point (at ``time``; its ``order``-th time
    derivative): (n,), finite, else FieldError."""
    if not isinstance(value, str):
        return np.full(len(points), float(value) if order == 0 else 0.0)
    parsed = expression(value, constants, key, time is not None)
    if order:
        parsed = parsed.time_derivative(order)
    try:
        values = parsed.values(points, time)
    except ExpressionError as error:
        raise FieldError(key, str(error)) from None
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        when = "" if time is None else f" at t = {time:g}"
        raise FieldError(key, f"{value!r} is not finite at the point {points[bad[0]].tolist()} "
                         f"(node {bad[0]}; {bad.size} such nodes){when}")
    return values


def vector_field(values: list[Any], points: np.ndarray, constants: Mapping[str, float],
                 key: str, time: float | None = None, order: int = 0) -> np.ndarray:
    """One number or expression per component at every point: (n, len(values))."""
    return np.column_stack([scalar_field(value, points, constants, f"{key}[{k}]", time, order)
                            for k, value in enumerate(values)])


def outward_normals(mesh: Mesh, facets: np.ndarray) -> np.ndarray:
    """Unit outward normals (n_facets, dim) of boundary facets, each away from its cell."""
    dim, points = mesh.dim, mesh.points
    keys = facet_keys(cell_facets(mesh.cells), mesh.n_nodes)
    order = np.argsort(keys)
    found = np.searchsorted(keys[order], facet_keys(facets, mesh.n_nodes))
    cell = order[np.minimum(found, len(order) - 1)] // (dim + 1)
    corners = points[facets]
    if dim == 2:
        edge = corners[:, 1] - corners[:, 0]
        normal = np.column_stack([edge[:, 1], -edge[:, 0]])
    else:
        normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    away = corners.mean(axis=1) - points[mesh.cells[cell]].mean(axis=1)
    normal *= np.sign(np.einsum("ij,ij->i", normal, away))[:, None]
    return normal / np.linalg.norm(normal, axis=1)[:, None]


def pressure_traction(pressure: float | str, mesh: Mesh, group: str,
                      constants: Mapping[str, float], key: str,
                      time: float | None = None) -> np.ndarray:
    """The traction field −p n (n_nodes, dim) of a pressure on ``group`` (module docstring)."""
    facets = mesh.boundaries[group]
    normals = outward_normals(mesh, facets)
    corners = mesh.points[facets]
    measure = (np.linalg.norm(corners[:, 1] - corners[:, 0], axis=1) if mesh.dim == 2
               else 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                                  corners[:, 2] - corners[:, 0]), axis=1))
    nodal = np.zeros((mesh.n_nodes, mesh.dim))
    for column in range(facets.shape[1]):
        np.add.at(nodal, facets[:, column], measure[:, None] * normals)
    length = np.linalg.norm(nodal, axis=1)
    used = np.unique(facets)
    nodal[used] /= length[used, None]
    # a corner: some facet at a node is further than CORNER_DEGREES from the node's normal
    spread = np.einsum("fkj,fj->fk", nodal[facets], normals)
    worst = np.unravel_index(np.argmin(spread), spread.shape)
    if spread[worst] < np.cos(np.radians(CORNER_DEGREES)):
        node = int(facets[worst])
        angle = np.degrees(np.arccos(np.clip(spread[worst], -1.0, 1.0)))
        raise FieldError(key, f"boundary group {group!r} has a corner at node {node} "
                         f"({mesh.points[node].tolist()}: a facet normal {angle:.0f}° from the "
                         f"averaged normal, more than {CORNER_DEGREES:.0f}°), where a pressure "
                         "has no direction; split the group at its corners")
    p = scalar_field(pressure, mesh.points, constants, key, time)
    return -p[:, None] * nodal


def exact_solution(table: dict, dim: int, constants: Mapping[str, float],
                   key: str = "exact") -> ExactSolution:
    """The exact displacement (and gradient) given as expressions; without a ``gradient``,
    the expressions' exact derivatives (forward-mode, ``Expression.gradient``)."""
    components = table["displacement"]
    if len(components) != dim:
        raise FieldError(f"{key}.displacement", f"expected {dim} expressions (the mesh is "
                         f"{dim}D); got {len(components)}")
    parsed = [expression(str(text), constants, f"{key}.displacement[{i}]")
              for i, text in enumerate(components)]
    gradient_rows = table.get("gradient")
    if gradient_rows is not None:
        if len(gradient_rows) != dim or any(len(row) != dim for row in gradient_rows):
            raise FieldError(f"{key}.gradient", f"expected {dim} rows of {dim} expressions "
                             "(gradient[i][j] = ∂u_i/∂x_j)")
        given = [[expression(str(text), constants, f"{key}.gradient[{i}][{j}]")
                  for j, text in enumerate(row)] for i, row in enumerate(gradient_rows)]
    for i, item in enumerate(parsed):  # a wrong coordinate (z in 2D) fails here, not in a norm
        try:
            item.values(np.zeros((1, dim)))
        except ExpressionError as error:
            raise FieldError(f"{key}.displacement[{i}]", str(error)) from None

    def displacement(x: np.ndarray) -> np.ndarray:
        return np.column_stack([item.values(x) for item in parsed])

    def gradient(x: np.ndarray) -> np.ndarray:
        if gradient_rows is None:
            return np.stack([item.gradient(x) for item in parsed], axis=1)
        return np.stack([np.column_stack([g.values(x) for g in row]) for row in given], axis=1)

    return ExactSolution(displacement, gradient)
