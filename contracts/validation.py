"""Bad input stops at the door: ``validate(problem)`` checks a Problem before any solver sees it.

Every check raises a subclass of ``ProblemError`` (a ``ValueError``) whose message names the
culprit: the element, node, facet, boundary group or material parameter, and says what to
do. A solver handed an invalid Problem would otherwise return NaNs, a singular-matrix
traceback, or, worst, a plausible wrong answer (an inverted triangle silently flips the sign
of its load; a free rigid-body mode makes iterative solvers drift).

All checks are vectorised over elements, nodes and constrained dofs (docs/decisions.md
gives their cost on a large mesh). The mesh-topology primitives they use (signed measures,
element facets, boundary facets) are in ``contracts.geometry``.

Check order (the first failure is reported): array shapes → finite coordinates → cell
indices → unreferenced nodes → duplicate nodes → degenerate elements → inverted elements →
tangled (folded) elements → material → boundary groups → Dirichlet conditions, loads and
probes → E within the range double precision can solve with these loads → rigid-body
motion.
"""

from __future__ import annotations

import numbers

import numpy as np
from scipy.spatial import cKDTree

from femcheck.contracts.geometry import (
    boundary_facets,
    cell_facet,
    cell_facet_keys,
    facet_keys,
    facet_sides,
    longest_edges,
    signed_measures,
)
from femcheck.contracts.point_location import PointOutsideMesh, locate_point
from femcheck.contracts.problem import (
    MATERIAL_LAWS,
    TENSOR_COMPONENTS,
    Mesh,
    Probe,
    Problem,
    nodal_field,
    validated_by_parent,
)
from femcheck.contracts.rigid_modes import free_rigid_body_motions

# How many culprit indices a message lists before "…".
_SHOWN = 10

AXES = "xyz"


class ProblemError(ValueError):
    """A Problem that no solver should be given. ``indices`` lists the culprits."""

    def __init__(self, message: str, indices: tuple = ()):
        super().__init__(message)
        self.indices = tuple(indices)


class InvalidMeshShape(ProblemError):
    """points/cells/facets arrays of the wrong shape or dtype."""


class NonFiniteCoordinates(ProblemError):
    """A node coordinate is NaN or infinite."""


class MissingNode(ProblemError):
    """A cell indexes a node that does not exist."""


class UnreferencedNodes(ProblemError):
    """Nodes that belong to no cell (their dofs would have zero stiffness)."""


class DuplicateNodes(ProblemError):
    """Two nodes at the same coordinates (the mesh is cut apart along them)."""


class DegenerateElement(ProblemError):
    """An element with zero length/area/volume relative to its edge length."""


class InvertedElement(ProblemError):
    """An element with negative signed area/volume (clockwise / left-handed node order)."""


class TangledMesh(ProblemError):
    """Elements that overlap (a folded mesh): two cells on the same side of the facet they
    share, or a facet shared by more than two cells. ``indices`` lists the elements."""


class InvalidMaterial(ProblemError):
    """E, ν, thickness or density out of range. ``parameter`` names which."""

    def __init__(self, message: str, parameter: str):
        super().__init__(message)
        self.parameter = parameter


class InvalidPlaneMode(InvalidMaterial):
    """2D without plane="strain"/"stress", or a plane mode given in 1D/3D."""


class InvalidLoadSteps(ProblemError):
    """Load factors of a nonlinear Problem that do not increase to 1.0 (or a linear
    Problem given load steps it would ignore)."""


class UnknownBoundary(ProblemError):
    """A condition or load refers to a boundary group the mesh does not have."""


class EmptyBoundary(ProblemError):
    """A condition or load refers to a boundary group with no facets."""


class InvalidFacets(ProblemError):
    """A boundary group's facets index missing nodes or have the wrong shape."""


class NotBoundaryFacet(ProblemError):
    """A referenced boundary group holds facets that are not on the mesh boundary."""


class InvalidCondition(ProblemError):
    """A Dirichlet condition with invalid components."""


class ConflictingDirichlet(ProblemError):
    """One dof prescribed twice with different values (which one wins is solver-dependent)."""


class InvalidLoad(ProblemError):
    """A load or prescribed-value array of the wrong shape or with non-finite entries."""


class InvalidProbe(ProblemError):
    """A probe or point load at a node, point or component that does not exist (a point
    outside the mesh, a stress component the dimension lacks)."""


class RigidBodyMotion(ProblemError):
    """Dirichlet conditions leave a rigid-body motion of some mesh component free."""


# --------------------------------------------------------------------------------------
# The checks


def validate(
    problem: Problem, *, duplicate_rtol: float = 1e-10, degenerate_rtol: float = 1e-12
) -> None:
    """Raise a ProblemError subclass naming the culprit if ``problem`` is not solvable.

    duplicate_rtol: two nodes closer than this × the mesh's bounding-box diagonal are the
        same node (coordinates written to text files carry ~1e-16..1e-8 noise).
    degenerate_rtol: an element whose |measure| is below this × (its longest edge)^dim is
        degenerate (a collinear/coplanar simplex computed in floating point lands ~1e-16).

    Returns at once inside a child rebuilding a Problem its harness has validated
    (contracts.problem.build_problem of a spec marked "validated").
    """
    if validated_by_parent():
        return
    mesh = problem.mesh
    points, cells = _check_shapes(mesh.points, mesh.cells)
    _check_finite_coordinates(points)
    _check_cell_indices(cells, len(points))
    _check_unreferenced(cells, len(points))
    _check_duplicates(points, duplicate_rtol)
    measures, longest = _check_measures(points, cells, degenerate_rtol)
    boundary_keys = _check_tangled(points, cells)
    _check_material(problem)
    _check_boundaries(problem, cells, boundary_keys)
    _check_conditions_and_loads(problem)
    _check_float_range(problem, points, measures, longest)
    _check_rigid_body_motion(problem, points, cells)


def _listed(indices: np.ndarray) -> str:
    """The first few indices of a culprit list, as text."""
    indices = np.asarray(indices).ravel()
    shown = ", ".join(str(int(i)) for i in indices[:_SHOWN])
    return f"[{shown}{', …' if len(indices) > _SHOWN else ''}] ({len(indices)} in all)"


def _check_shapes(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    points = np.asarray(points)
    cells = np.asarray(cells)
    if points.ndim != 2 or points.shape[1] not in (1, 2, 3) or len(points) == 0:
        raise InvalidMeshShape(
            f"mesh.points must have shape (n_nodes, dim) with dim 1, 2 or 3; got {points.shape}"
        )
    if not np.issubdtype(points.dtype, np.floating):
        raise InvalidMeshShape(f"mesh.points must be floating point; got dtype {points.dtype}")
    dim = points.shape[1]
    if cells.ndim != 2 or cells.shape[1] != dim + 1 or len(cells) == 0:
        raise InvalidMeshShape(
            f"mesh.cells must have shape (n_cells, {dim + 1}) for a {dim}D simplex mesh; "
            f"got {cells.shape}"
        )
    if not np.issubdtype(cells.dtype, np.integer):
        raise InvalidMeshShape(f"mesh.cells must be integers; got dtype {cells.dtype}")
    return points, cells


def _check_finite_coordinates(points: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if len(bad):
        raise NonFiniteCoordinates(
            f"node {bad[0]} has non-finite coordinates {points[bad[0]].tolist()}; "
            f"nodes with NaN/inf coordinates: {_listed(bad)}",
            bad,
        )


def _check_cell_indices(cells: np.ndarray, n_nodes: int) -> None:
    bad = (cells < 0) | (cells >= n_nodes)
    if bad.any():
        element, slot = np.argwhere(bad)[0]
        raise MissingNode(
            f"element {element} references node {cells[element, slot]} (vertex {slot}), "
            f"but nodes are numbered 0..{n_nodes - 1}; elements with missing nodes: "
            f"{_listed(np.flatnonzero(bad.any(axis=1)))}",
            np.flatnonzero(bad.any(axis=1)),
        )


def _check_unreferenced(cells: np.ndarray, n_nodes: int) -> None:
    unused = np.flatnonzero(np.bincount(cells.ravel(), minlength=n_nodes) == 0)
    if len(unused):
        raise UnreferencedNodes(
            f"nodes {_listed(unused)} belong to no element (their dofs would have no "
            "stiffness); remove them and renumber",
            unused,
        )


def _check_duplicates(points: np.ndarray, rtol: float) -> None:
    extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    pairs = cKDTree(points).query_pairs(r=rtol * max(extent, np.finfo(float).tiny),
                                        output_type="ndarray")
    if len(pairs):
        pairs = np.sort(pairs, axis=1)
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        i, j = pairs[0]
        raise DuplicateNodes(
            f"nodes {i} and {j} are at the same coordinates {points[i].tolist()} "
            f"(within {rtol:g} × the mesh size); {len(pairs)} duplicate pair(s) in all. "
            "Merge them: elements on either side are not connected",
            tuple(map(tuple, pairs[:_SHOWN])),
        )


def _check_measures(points: np.ndarray, cells: np.ndarray,
                    rtol: float) -> tuple[np.ndarray, np.ndarray]:
    """Reject degenerate and inverted elements; return the signed measures and longest
    edges (the float-range check reuses them)."""
    dim = points.shape[1]
    measure = signed_measures(points, cells)
    longest = longest_edges(points, cells)
    what = ("length", "area", "volume")[dim - 1]
    degenerate = np.flatnonzero(np.abs(measure) <= rtol * longest ** dim)
    if len(degenerate):
        e = degenerate[0]
        raise DegenerateElement(
            f"element {e} (nodes {cells[e].tolist()}) has zero {what} "
            f"({measure[e]:.3g}): its vertices are coincident or "
            f"{'collinear' if dim == 2 else 'coplanar' if dim == 3 else 'equal'}; "
            f"degenerate elements: {_listed(degenerate)}",
            degenerate,
        )
    inverted = np.flatnonzero(measure < 0) if dim > 1 else []  # 1D: no orientation rule
    if len(inverted):
        e = inverted[0]
        order = "clockwise" if dim == 2 else "left-handed"
        raise InvertedElement(
            f"element {e} (nodes {cells[e].tolist()}) is inverted: signed {what} "
            f"{measure[e]:.3g} < 0 ({order} node order); reorder its nodes (swap the last "
            f"two). Inverted elements: {_listed(inverted)}",
            inverted,
        )
    return measure, longest


def _check_tangled(points: np.ndarray, cells: np.ndarray) -> np.ndarray | None:
    """Reject a folded mesh: every interior facet must separate its two cells; return the
    sorted ``facet_keys`` of the boundary facets (those of one cell), which the boundary
    check reuses instead of sorting every facet again (None in 1D).

    Re-orienting inverted elements (as mesh-file loaders must, since node-order conventions
    differ) hides a fold: the flipped cell gets a positive measure but still overlaps its
    neighbour. In a valid mesh the vertices opposite a shared facet lie on opposite sides
    of it; with both cells positively oriented (checked before this) the sides follow from
    the vertex order alone (``facet_sides``), and equal sides mean the cells overlap. A
    facet shared by 3+ cells is also an overlap. Overlaps between parts of the mesh that
    share no facet are not detected.
    """
    dim = points.shape[1]
    if dim == 1:  # intervals: a fold shows up as an inverted (negative-length) element
        return None
    n_vertices = dim + 1
    keys = cell_facet_keys(cells, len(points))  # row c·(d+1) + k omits vertex k of cell c
    order = np.argsort(keys, kind="stable")
    keys = keys[order]  # sorted: one gather, not one per comparison
    same = keys[1:] == keys[:-1]  # rows order[i], order[i+1]: one facet
    crowded = np.flatnonzero(same[:-1] & same[1:])  # order[i..i+2]: one facet, 3+ cells
    if len(crowded):
        i = crowded[0]
        elements = np.unique(order[np.add.outer(crowded, np.arange(3))] // n_vertices)
        raise TangledMesh(
            f"facet (nodes {cell_facet(cells, order[i]).tolist()}) is shared by 3 or more "
            f"elements ({', '.join(str(c) for c in order[i:i + 3] // n_vertices)}, …): they "
            f"overlap. Elements on such facets: {_listed(elements)}", elements)
    first, second = order[:-1][same], order[1:][same]
    sides = facet_sides(cells).ravel()
    folded = sides[first] == sides[second]
    if folded.any():
        pairs = np.column_stack([first, second])[folded] // n_vertices
        elements = np.unique(pairs)
        a, b = pairs[0]
        raise TangledMesh(
            f"elements {a} and {b} overlap: both lie on the same side of their shared facet "
            f"(nodes {cell_facet(cells, first[folded][0]).tolist()}), so the mesh is folded "
            "(tangled); re-orienting elements cannot fix that, move the nodes. Overlapping "
            f"elements: {_listed(elements)}", elements)
    alone = np.ones(len(keys), dtype=bool)  # in sorted order: a facet of one cell only
    alone[1:] &= ~same
    alone[:-1] &= ~same
    return keys[alone]


def _check_material_types(problem: Problem) -> None:
    """E, ν, thickness and ρ must be real numbers: a string (``--param nu=abc``) or a bool
    would otherwise fail inside numpy with a message that names nothing."""
    material = problem.material
    for name in ("E", "nu", "thickness", "rho"):
        value = getattr(material, name)
        if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
            raise InvalidMaterial(f"material {name} = {value!r} ({type(value).__name__}) "
                                  "must be a real number", name)


def _check_material(problem: Problem) -> None:
    _check_material_types(problem)
    material, dim = problem.material, problem.dim

    def positive(name: str, value: float, meaning: str) -> None:
        if not (np.isfinite(value) and value > 0):
            raise InvalidMaterial(f"material {name} = {value!r} must be finite and > 0 "
                                  f"({meaning})", name)

    positive("E", material.E, "Young's modulus")
    if not (np.isfinite(material.nu) and -1.0 < material.nu < 0.5):
        raise InvalidMaterial(
            f"material nu = {material.nu!r} must lie in (-1, 0.5) (Poisson's ratio; at 0.5 "
            "λ = νE/((1+ν)(1−2ν)) is infinite)", "nu")
    if dim == 2:
        if material.plane not in ("strain", "stress"):
            raise InvalidPlaneMode(
                f"material plane = {material.plane!r}: a 2D problem must say plane='strain' "
                "or plane='stress' (the slides' λ is plane strain)", "plane")
        positive("thickness", material.thickness, "the 2D thickness h")
    else:
        if material.plane is not None:
            raise InvalidPlaneMode(
                f"material plane = {material.plane!r} given for a {dim}D problem; "
                "it must be None outside 2D", "plane")
        if dim == 1:
            positive("thickness", material.thickness, "the 1D cross-section area A")
    if "mass" in problem.compute:
        positive("rho", material.rho, "the density, needed for the mass matrix")
    elif not np.isfinite(material.rho):
        raise InvalidMaterial(f"material rho = {material.rho!r} must be finite", "rho")
    _check_material_law(problem)


def _check_material_law(problem: Problem) -> None:
    """A known law; a finite-strain one in 2D plane strain or 3D, with valid load steps."""
    law = problem.material.law
    if law not in MATERIAL_LAWS:
        raise InvalidMaterial(f"material law = {law!r} must be one of {MATERIAL_LAWS}", "law")
    if problem.nonlinear:
        if problem.dim == 1:
            raise InvalidMaterial(f"material law = {law!r} is defined in 2D and 3D only", "law")
        if problem.material.plane == "stress":
            raise InvalidPlaneMode(
                f"material law = {law!r} with plane='stress' is not supported: finite-strain "
                "plane stress needs the out-of-plane stretch solved per element; use "
                "plane='strain'", "plane")
        checked_load_steps(problem.load_steps)
    elif problem.load_steps:
        raise InvalidLoadSteps(f"load_steps = {problem.load_steps} given for the linear law, "
                               "which is solved in one step; set material law to 'stvk' or "
                               "'neo_hookean', or drop load_steps")


def checked_load_steps(steps) -> tuple[float, ...]:
    """The load factors as floats ((1.0,) when none are given): finite, positive,
    increasing, the last 1.0 (the full load); else InvalidLoadSteps naming the fault."""
    try:
        factors = tuple(float(step) for step in steps) or (1.0,)
    except (TypeError, ValueError):
        raise InvalidLoadSteps(f"load_steps = {steps!r} must be a sequence of numbers") from None
    if any(not np.isfinite(step) or step <= 0.0 for step in factors):
        raise InvalidLoadSteps(f"load_steps = {factors}: every load factor must be finite "
                               "and > 0")
    if any(b <= a for a, b in zip(factors, factors[1:])):
        raise InvalidLoadSteps(f"load_steps = {factors} must increase")
    if factors[-1] != 1.0:
        raise InvalidLoadSteps(f"load_steps = {factors}: the last load step must be 1.0 (the "
                               "full load)")
    return factors


def _referenced_boundaries(problem: Problem) -> dict[str, str]:
    """Boundary group name -> what refers to it (for messages)."""
    refs: dict[str, str] = {}
    for k, condition in enumerate(problem.dirichlet):
        refs.setdefault(condition.boundary, f"dirichlet[{k}]")
    for k, traction in enumerate(problem.tractions):
        refs.setdefault(traction.boundary, f"tractions[{k}]")
    return refs


def _check_boundaries(problem: Problem, cells: np.ndarray,
                      boundary_keys: np.ndarray | None = None) -> None:
    """Groups are integer facet arrays of existing nodes; every referenced group is made of
    boundary facets (``boundary_keys``: their sorted facet keys, if known already)."""
    mesh, dim = problem.mesh, problem.dim
    n_nodes = mesh.n_nodes
    for name, facets in mesh.boundaries.items():
        facets = np.asarray(facets)
        if facets.ndim != 2 or facets.shape[1] != dim or not (
            np.issubdtype(facets.dtype, np.integer) or facets.size == 0
        ):
            raise InvalidFacets(
                f"boundary group {name!r} must be an integer array (n_facets, {dim}); "
                f"got shape {facets.shape}, dtype {facets.dtype}")
        bad = np.flatnonzero(((facets < 0) | (facets >= n_nodes)).any(axis=1))
        if len(bad):
            raise InvalidFacets(
                f"boundary group {name!r}: facet {bad[0]} {facets[bad[0]].tolist()} indexes "
                f"a node outside 0..{n_nodes - 1}; bad facets: {_listed(bad)}", bad)

    referenced = _referenced_boundaries(problem)
    if not referenced:
        return
    on_boundary = boundary_keys
    for name, user in referenced.items():
        if name not in mesh.boundaries:
            raise UnknownBoundary(
                f"{user} refers to boundary group {name!r}, which the mesh does not have; "
                f"the mesh's groups are {sorted(mesh.boundaries)}")
        facets = np.asarray(mesh.boundaries[name])
        if len(facets) == 0:
            raise EmptyBoundary(f"{user} refers to boundary group {name!r}, which is empty")
        if on_boundary is None:  # computed once, only if some group is referenced
            on_boundary = facet_keys(boundary_facets(cells, n_nodes), n_nodes)
        outside = np.flatnonzero(~np.isin(facet_keys(facets, n_nodes), on_boundary))
        if len(outside):
            raise NotBoundaryFacet(
                f"boundary group {name!r} (used by {user}): facet {outside[0]} "
                f"{facets[outside[0]].tolist()} is not a facet on the mesh boundary (it is "
                f"interior or not a facet of any element); such facets: {_listed(outside)}",
                outside)


def _check_field(values, n_nodes: int, dim: int, what: str, nodal_only: bool = False) -> np.ndarray:
    """A constant (dim,) or nodal (n_nodes, dim) field as an (n_nodes, dim) array (shape
    checked here, finiteness by ``_non_finite_rows``)."""
    try:
        values = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidLoad(f"{what} is not a numeric array: {error}") from None
    shapes = [(n_nodes, dim)] if nodal_only else [(dim,), (n_nodes, dim)]
    if values.shape not in shapes:
        raise InvalidLoad(f"{what} must have shape {' or '.join(map(str, shapes))}; "
                          f"got {values.shape}")
    return np.broadcast_to(values, (n_nodes, dim))


def _non_finite_rows(values: np.ndarray, what: str, rows: np.ndarray | None = None) -> None:
    checked = values if rows is None else values[rows]
    bad = np.flatnonzero(~np.isfinite(checked).all(axis=1))
    if len(bad):
        nodes = bad if rows is None else rows[bad]
        raise InvalidLoad(f"{what} is not finite at node {nodes[0]} "
                          f"({values[nodes[0]].tolist()}); such nodes: {_listed(nodes)}", nodes)


def _check_conditions_and_loads(problem: Problem) -> None:
    mesh, dim, n_nodes = problem.mesh, problem.dim, problem.mesh.n_nodes
    for k, condition in enumerate(problem.dirichlet):
        components = tuple(condition.components)
        if (not components or len(set(components)) != len(components)
                or any(not isinstance(c, (int, np.integer)) or not 0 <= c < dim
                       for c in components)):
            raise InvalidCondition(
                f"dirichlet[{k}] on {condition.boundary!r}: components {components} must be "
                f"distinct integers in 0..{dim - 1}")
        if condition.values is not None:
            field = _check_field(condition.values, n_nodes, dim,
                                 f"dirichlet[{k}] values on {condition.boundary!r}",
                                 nodal_only=True)
            _non_finite_rows(field[:, components], f"dirichlet[{k}] values on "
                             f"{condition.boundary!r}", mesh.boundary_nodes(condition.boundary))
    constrained_dofs(problem)  # raises ConflictingDirichlet

    for k, traction in enumerate(problem.tractions):
        what = f"tractions[{k}] on {traction.boundary!r}"
        _non_finite_rows(_check_field(traction.values, n_nodes, dim, what), what)
    for k, body_force in enumerate(problem.body_forces):
        what = f"body_forces[{k}]"
        _non_finite_rows(_check_field(body_force.values, n_nodes, dim, what), what)
    for k, load in enumerate(problem.point_loads):
        if not 0 <= int(load.node) < n_nodes:
            raise InvalidProbe(f"point_loads[{k}] at node {load.node}, but nodes are "
                               f"numbered 0..{n_nodes - 1}", (load.node,))
        force = np.asarray(load.force, dtype=float)
        if force.shape != (dim,) or not np.isfinite(force).all():
            raise InvalidLoad(f"point_loads[{k}] force at node {load.node} must be a finite "
                              f"vector of shape ({dim},); got {force.tolist()}", (load.node,))
    for name, probe in problem.probes.items():
        _check_probe(name, probe, problem.mesh)


def _check_probe(name: str, probe: Probe, mesh: Mesh) -> None:
    """A probe names one place (a node that exists, or a point some element holds) and a
    component its quantity has in this dimension."""
    n_nodes, dim = mesh.n_nodes, mesh.dim
    what = f"probe {name!r} ({probe.describe()})"
    if probe.quantity not in ("displacement", "strain", "stress"):
        raise InvalidProbe(f"{what}: quantity must be 'displacement', 'strain' or 'stress', "
                           f"got {probe.quantity!r}")
    if (probe.node is None) == (probe.point is None):
        raise InvalidProbe(f"{what}: give exactly one of node and point")
    if probe.node is not None and (not isinstance(probe.node, numbers.Integral)
                                   or not 0 <= probe.node < n_nodes):
        raise InvalidProbe(f"{what} asks for node {probe.node}; nodes are "
                           f"0..{n_nodes - 1}", (probe.node,))
    if probe.quantity == "displacement":
        if not isinstance(probe.component, numbers.Integral) or not 0 <= probe.component < dim:
            raise InvalidProbe(f"{what} asks for component {probe.component!r}; a displacement "
                               f"has components 0..{dim - 1} ({', '.join(AXES[:dim])})",
                               () if probe.node is None else (probe.node,))
    else:
        allowed = TENSOR_COMPONENTS[dim] + (("von_mises",) if probe.quantity == "stress" else ())
        if probe.component not in allowed:
            raise InvalidProbe(f"{what} asks for component {probe.component!r}; a {dim}D "
                               f"{probe.quantity} has {', '.join(allowed)}")
    if probe.average not in ("nodal", "element"):
        raise InvalidProbe(f"{what}: average must be 'nodal' or 'element', "
                           f"got {probe.average!r}")
    if probe.average == "element" and probe.node is not None and probe.quantity != "displacement":
        raise InvalidProbe(f"{what}: an element value at a node is ambiguous (every element "
                           f"around it has its own); give a point, or average='nodal'")
    if probe.point is not None:
        if len(probe.point) != dim:
            raise InvalidProbe(f"{what}: a point in this {dim}D mesh needs {dim} coordinates, "
                               f"got {len(probe.point)}")
        try:
            locate_point(mesh.points, mesh.cells, probe.point)
        except (PointOutsideMesh, ValueError) as error:
            raise InvalidProbe(f"{what}: {error}") from None


def constrained_dofs(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique constrained dofs (node·dim + component) and their prescribed values.

    The one gathering of the Dirichlet conditions, for the validator and the oracle alike.
    A dof named by several conditions (a corner shared by two groups) is kept once; if they
    prescribe different values this raises ConflictingDirichlet, naming the node, the
    component and both conditions. Expects conditions whose components and value fields
    are well formed (``validate`` checks those first).
    """
    mesh, dim = problem.mesh, problem.dim
    dof_chunks, value_chunks, owner_chunks = [], [], []
    for k, condition in enumerate(problem.dirichlet):  # loops over conditions, not nodes
        nodes = mesh.boundary_nodes(condition.boundary)
        components = np.asarray(condition.components, dtype=np.int64)
        if condition.values is None:
            values = np.zeros((len(nodes), len(components)))
        else:
            field = nodal_field(condition.values, mesh.n_nodes, dim)
            values = field[np.ix_(nodes, components)]
        dof_chunks.append((nodes[:, None] * dim + components[None, :]).ravel())
        value_chunks.append(values.ravel())
        owner_chunks.append(np.full(values.size, k))
    if not dof_chunks:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    dofs, values = np.concatenate(dof_chunks), np.concatenate(value_chunks)
    owners = np.concatenate(owner_chunks)
    order = np.lexsort((values, dofs))
    dofs, values, owners = dofs[order], values[order], owners[order]
    same_dof = dofs[1:] == dofs[:-1]
    # relative to the values themselves: an absolute floor would hide a conflict between
    # two prescribed values of micrometre size (found by the scale-invariance study)
    scale = np.maximum(np.abs(values[1:]), np.abs(values[:-1]))
    differ = same_dof & (np.abs(values[1:] - values[:-1]) > 1e-12 * np.maximum(scale, 1e-300))
    if differ.any():
        i = np.flatnonzero(differ)[0]
        node, component = divmod(int(dofs[i]), dim)
        raise ConflictingDirichlet(
            f"conflicting Dirichlet values at node {node}, component {component} "
            f"({AXES[component]}): dirichlet[{owners[i]}] prescribes {values[i]:.6g} but "
            f"dirichlet[{owners[i + 1]}] prescribes {values[i + 1]:.6g}; make the prescribed "
            "values agree where boundary groups meet", (node,))
    first = np.concatenate([[True], ~same_dof])
    return dofs[first], values[first]


# --------------------------------------------------------------------------------------
# Float range: E, loads and prescribed values a double-precision solve can represent

# Every scale of the solve (K's entries, loads, displacements, reactions, energies) must
# have a normal square: the harness and the solvers form sums of squares (norms, error
# norms, energies). 1e10 is the allowance for what the order-of-magnitude estimates below
# leave out (slenderness, mesh-size ratios, sums over nodes).
SCALE_ALLOWANCE = 1e10
SMALLEST_SCALE = float(np.sqrt(np.finfo(float).tiny)) * SCALE_ALLOWANCE  # ≈ 1.5e-144
LARGEST_SCALE = float(np.sqrt(np.finfo(float).max)) / SCALE_ALLOWANCE   # ≈ 1.3e144


def _facet_measures(points: np.ndarray, facets: np.ndarray) -> np.ndarray:
    """Length (2D) or area (3D) of each facet; 1 for the point facets of 1D."""
    facets = np.asarray(facets, dtype=np.int64)
    if points.shape[1] == 1:
        return np.ones(len(facets))
    edges = points[facets[:, 1:]] - points[facets[:, :1]]
    if points.shape[1] == 2:
        return np.linalg.norm(edges[:, 0], axis=1)
    return 0.5 * np.linalg.norm(np.cross(edges[:, 0], edges[:, 1]), axis=1)


def _largest(values) -> float:
    values = np.abs(np.asarray(values, dtype=float))
    return float(values.max()) if values.size else 0.0


def solve_scales(problem: Problem, measures: np.ndarray | None = None,
                 longest: np.ndarray | None = None) -> dict[str, np.float64]:
    """Order-of-magnitude scales of the solve at the Problem's E (``measures`` and
    ``longest`` edges of the cells are computed unless given).

    K's entries are ~ (λ+2μ)·h^(d−2) (largest) and μ·h^(d−2) (smallest) per unit
    thickness; the applied force F (tractions × boundary measure, body forces × volume,
    point loads) gives displacements F/k and energies F²/k; prescribed values ū give
    reactions k·ū and energies k·ū². numpy floats: an overflow is inf, not an exception.
    """
    material, dim, mesh = problem.material, problem.dim, problem.mesh
    E, nu = np.float64(material.E), np.float64(material.nu)
    t = np.float64(material.thickness) if dim < 3 else 1.0  # 1D: the cross-section area
    points, cells = mesh.points, mesh.cells
    edges = longest_edges(points, cells) if longest is None else longest
    sizes = (edges.min() ** (dim - 2), edges.max() ** (dim - 2))
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    k_large, k_small = (lam + 2 * mu) * t * max(sizes), mu * t * min(sizes)
    n, on = mesh.n_nodes, mesh.boundary_nodes  # only a group's nodes are read from its field
    force = np.float64(sum(
        _largest(np.broadcast_to(tr.values, (n, dim))[on(tr.boundary)])
        * _facet_measures(points, mesh.boundaries[tr.boundary]).sum()
        for tr in problem.tractions) * t)
    volume = np.abs(signed_measures(points, cells) if measures is None else measures).sum()
    force += sum(_largest(b.values) for b in problem.body_forces) * volume * t
    force += sum(_largest(p.force) for p in problem.point_loads)
    prescribed = np.float64(max(
        (_largest(np.asarray(d.values)[np.ix_(on(d.boundary), list(d.components))])
         for d in problem.dirichlet if d.values is not None), default=0.0))
    return {
        "the stiffness matrix entries": k_large,
        "the smallest stiffness matrix entries": k_small,
        "the displacement under the applied loads": force / k_small,
        "the strain energy of the applied loads": force * force / k_small,
        "the reactions to the prescribed displacements": k_large * prescribed,
        "the strain energy of the prescribed displacements": k_large * prescribed**2,
        "the applied force": force,
        "the prescribed displacements": prescribed,
    }


# How each scale of ``solve_scales`` varies with E when the loads are fixed (E^power).
# Prescribed values are left out: a case may derive them from E (the cantilever's exact
# clamp displacement is ∝ 1/E), so their E-dependence is not known here.
E_POWERS = {"the stiffness matrix entries": 1, "the smallest stiffness matrix entries": 1,
            "the displacement under the applied loads": -1,
            "the strain energy of the applied loads": -1}


def _in_range(value: float) -> bool:
    return value == 0.0 or SMALLEST_SCALE <= value <= LARGEST_SCALE


def usable_E_range(problem: Problem) -> tuple[float, float]:
    """The Young's moduli for which the stiffness and the load-driven scales of
    ``solve_scales`` stay within [SMALLEST_SCALE, LARGEST_SCALE], loads fixed; (inf, 0)
    if none does."""
    low, high = 0.0, np.inf
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        scales = solve_scales(problem)
        for what, power in E_POWERS.items():
            per_unit_E = scales[what] / np.float64(problem.material.E) ** power
            if per_unit_E == 0.0:
                continue
            # per_unit_E · E^power within [smallest, largest] ⇔ E between these two
            ends = sorted([(SMALLEST_SCALE / per_unit_E) ** power,
                           (LARGEST_SCALE / per_unit_E) ** power])
            if not np.isfinite(per_unit_E):
                ends = [np.inf, 0.0]
            low, high = max(low, ends[0]), min(high, ends[1])
    return (float(low), float(high)) if low <= high else (np.inf, 0.0)


def _check_float_range(problem: Problem, points: np.ndarray, measures: np.ndarray,
                       longest: np.ndarray) -> None:
    """E (with these loads, prescribed values and this mesh) must give a solve whose
    numbers double precision represents: E = 1e-300 would overflow the displacements,
    E = 1e300 the stiffness. E is named before the prescribed values: a case may derive
    them from E (the cantilever's clamp)."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        scales = solve_scales(problem, measures, longest)
    E = float(problem.material.E)
    bounds = (f"[{SMALLEST_SCALE:.1e}, {LARGEST_SCALE:.1e}] (the scales whose squares are "
              "normal doubles)")
    force = scales["the applied force"]
    if not _in_range(force):  # no E can help: the loads themselves are out of range
        raise InvalidLoad(f"the applied force (~{force:.1e} in all) is outside {bounds}; "
                          "rescale the units")
    for what in E_POWERS:
        if not _in_range(scales[what]):
            low, high = usable_E_range(problem)
            usable = (f"Usable E with these loads: [{low:.1e}, {high:.1e}]" if low <= high
                      else "no E is usable with these loads")
            raise InvalidMaterial(
                f"material E = {E!r} is too {'small' if E < low else 'large'} for double "
                f"precision with these loads and this mesh: {what} would be "
                f"~{scales[what]:.1e}, outside {bounds}. {usable}; or rescale the units", "E")
    for what in ("the reactions to the prescribed displacements",
                 "the strain energy of the prescribed displacements"):
        if not _in_range(scales[what]):
            raise InvalidMaterial(
                f"material E = {E!r} with prescribed displacements up to "
                f"{scales['the prescribed displacements']:.1e}: {what} would be "
                f"~{scales[what]:.1e}, outside {bounds}; rescale the units", "E")
    prescribed = scales["the prescribed displacements"]
    if not _in_range(prescribed):
        raise InvalidLoad(f"the prescribed displacements (up to ~{prescribed:.1e}) are "
                          f"outside {bounds}; rescale the units")


def _check_rigid_body_motion(problem: Problem, points: np.ndarray, cells: np.ndarray) -> None:
    """Every connected mesh component must have its rigid-body modes fixed by Dirichlet dofs."""
    nodes, components = np.divmod(constrained_dofs(problem)[0], problem.dim)
    component, motions = free_rigid_body_motions(points, cells, nodes, components)
    if not motions:
        return
    n_components = int(component.max()) + 1
    parts = []
    for c, words in list(motions.items())[:_SHOWN]:
        where = (f"mesh component {c} ({int(np.sum(component == c))} nodes, containing "
                 f"node {int(np.argmax(component == c))})" if n_components > 1 else "the mesh")
        parts.append(f"{', '.join(words)} of {where}")
    raise RigidBodyMotion(
        "the Dirichlet conditions leave rigid-body motion free: " + "; ".join(parts)
        + f" ({len(nodes)} constrained dofs in all). The stiffness matrix is singular; "
        "constrain more components.", tuple(motions))



__all__ = [
    "ProblemError", "InvalidMeshShape", "NonFiniteCoordinates", "MissingNode",
    "UnreferencedNodes", "DuplicateNodes", "DegenerateElement", "InvertedElement",
    "TangledMesh", "InvalidMaterial", "InvalidPlaneMode", "UnknownBoundary", "EmptyBoundary",
    "InvalidFacets", "NotBoundaryFacet", "InvalidCondition", "ConflictingDirichlet",
    "InvalidLoad", "InvalidProbe", "RigidBodyMotion", "constrained_dofs", "validate",
    "usable_E_range",
    "solve_scales",
]
