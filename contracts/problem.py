"""The Problem: one elasticity problem (linear or hyperelastic) as plain data.

Every solver in femcheck (the reference oracle and every framework adapter) receives the
identical Problem, so their results can be compared node by node. A Problem holds only
arrays and numbers (plus an optional exact solution used by the harness for error norms):

- a P1 simplex mesh: ``points`` (n_nodes, dim) and ``cells`` (n_cells, dim+1), with named
  boundary facet groups given as explicit facets (edges in 2D, triangles in 3D, single
  nodes in 1D);
- a Material (E, ν, 2D plane mode, thickness h, density ρ, strain-energy law);
- Dirichlet conditions on boundary groups, per component, with nodal values;
- loads: tractions on boundary groups and body forces, both as P1 nodal fields (so every
  code integrates the identical load exactly), and point loads at nodes;
- what the case asks to compute, and optional probes (a named component of u, ε or σ at a
  node or at any point of the mesh, e.g. the tip deflection);
- for a hyperelastic law, the load steps (load factors) of its Newton solve.

Loads and prescribed values are nodal (P1-interpolated) fields rather than callables:
that makes a Problem picklable, comparable and exactly reproducible by every framework.
"""

from __future__ import annotations

import importlib
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable, Literal, Sequence

import numpy as np

from femcheck.contracts.geometry import max_edge_length
from femcheck.contracts.reference_values import ExpectedOrder, ReferenceValue

PlaneMode = Literal["strain", "stress"]
MaterialLaw = Literal["linear", "stvk", "neo_hookean"]
MATERIAL_LAWS = ("linear", "stvk", "neo_hookean")

#: Marks a field added after content hashes were first stored: while it holds its default
#: it is left out of the hash (femcheck.cache), so older Problems keep their cache keys.
HASHED_UNLESS_DEFAULT = {"hashed_unless_default": True}


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic material.

    ``plane`` is required in 2D ("strain" or "stress") and must be None in 1D/3D.
    ``thickness`` is the slides' h (2D only; 1D uses it as the cross-section area A).
    ``law`` is the strain energy (FORMULATION §6): "linear" (Cauchy strain), "stvk"
    (St. Venant–Kirchhoff, Green strain) or "neo_hookean"; E and ν give its λ, μ.
    """

    E: float
    nu: float
    plane: PlaneMode | None = None
    thickness: float = 1.0
    rho: float = 1.0
    law: MaterialLaw = field(default="linear", metadata=HASHED_UNLESS_DEFAULT)


@dataclass(frozen=True)
class Mesh:
    """A P1 simplex mesh with named boundary facet groups.

    points: (n_nodes, dim) float64 coordinates.
    cells: (n_cells, dim+1) node indices; triangles counter-clockwise, tetrahedra with
        positive signed volume (the validator rejects inverted ones).
    boundaries: name -> (n_facets, dim) node indices of the facets in that group.
    diagonal: the diagonal pattern of a structured mesh ("right", "left", "crossed",
        "union-jack", ...) or None; kept because on coarse meshes it changes results.
    """

    points: np.ndarray
    cells: np.ndarray
    boundaries: dict[str, np.ndarray] = field(default_factory=dict)
    diagonal: str | None = None

    @property
    def dim(self) -> int:
        return int(self.points.shape[1])

    @property
    def n_nodes(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])

    def boundary_nodes(self, name: str) -> np.ndarray:
        """Sorted unique node indices of a boundary group."""
        return np.unique(self.boundaries[name])


@dataclass(frozen=True)
class Dirichlet:
    """Prescribed displacement components on a boundary group.

    components: which displacement components are fixed (0=x, 1=y, 2=z).
    values: (n_nodes, dim) nodal values (only the group's nodes are read), or None for
        zero displacement.
    """

    boundary: str
    components: tuple[int, ...]
    values: np.ndarray | None = None


@dataclass(frozen=True)
class Traction:
    """Surface traction t (force per unit area; per unit length × thickness in 2D).

    values: a constant vector (dim,) or a P1 nodal field (n_nodes, dim); the load is
    ∫_Γ N_i t h ds with t interpolated linearly on each facet, integrated exactly.
    For a constant t this is the slides' |edge|·h/2 per node.
    """

    boundary: str
    values: np.ndarray


@dataclass(frozen=True)
class BodyForce:
    """Body force f (force per unit volume) as a constant (dim,) or P1 nodal field
    (n_nodes, dim); the load is ∫_Ω N_i f h dx, integrated exactly."""

    values: np.ndarray


@dataclass(frozen=True)
class PointLoad:
    """A concentrated force (dim,) at one node."""

    node: int
    force: np.ndarray


ProbeQuantity = Literal["displacement", "strain", "stress"]
ProbeAverage = Literal["nodal", "element"]

# The components a strain or stress probe may name, per dimension: tensor components (not
# engineering shear), "zz" in 2D being the out-of-plane one (σ_zz in plane strain, ε_zz in
# plane stress); "von_mises" is the von Mises stress (stress probes only).
TENSOR_COMPONENTS = {1: ("xx",), 2: ("xx", "yy", "zz", "xy"),
                     3: ("xx", "yy", "zz", "yz", "xz", "xy")}
AXES = "xyz"


@dataclass(frozen=True)
class Probe:
    """A named point value of the displacement, the strain or the stress.

    Where: ``node`` (an index) or ``point`` (coordinates, located in the element that holds
    it and read through its P1 shape functions); exactly one of the two.
    quantity: "displacement" (the default), "strain" or "stress".
    component: for a displacement its index 0..dim-1 (or "x", "y", "z"); for a strain or
    stress a tensor component of TENSOR_COMPONENTS ("xx", "xy", ...; "yx" is "xy"), or
    "von_mises" for a stress.
    average: how a strain or stress, constant per P1 element, becomes a point value:
    "nodal" interpolates the nodal averages (each node's elements weighted by their
    measure), "element" takes the value of the element that holds the point (a point
    only: at a node or on a shared facet it is the lowest-numbered element's value).

    ``Probe(node, component)`` is the nodal displacement component of the built-in cases.
    """

    node: int | None = None
    component: int | str = 0
    quantity: ProbeQuantity = "displacement"
    point: tuple[float, ...] | None = None
    average: ProbeAverage = "nodal"

    def __post_init__(self) -> None:
        # one spelling per probe, so equal probes hash (and cache) equally
        if self.node is not None and isinstance(self.node, (int, np.integer)):
            object.__setattr__(self, "node", int(self.node))
        if self.point is not None:
            object.__setattr__(self, "point", tuple(float(c) for c in np.ravel(self.point)))
        component = self.component
        if isinstance(component, str):
            component = component.strip().lower()
            if self.quantity == "displacement" and component in tuple(AXES):
                component = AXES.index(component)
            elif len(component) == 2 and component in ("yx", "zy", "zx"):
                component = component[::-1]
        elif isinstance(component, np.integer):
            component = int(component)
        object.__setattr__(self, "component", component)

    @property
    def is_nodal_displacement(self) -> bool:
        """A displacement component at a node: one dof of the solution, read directly."""
        return self.quantity == "displacement" and self.node is not None

    def describe(self) -> str:
        """What the probe reads, for messages: ``stress yy at point (2.0, 0.0)``."""
        where = f"node {self.node}" if self.node is not None else f"point {self.point}"
        what = (f"u_{AXES[self.component]}" if self.quantity == "displacement"
                and isinstance(self.component, int) and 0 <= self.component < 3
                else f"{self.quantity} {self.component}")
        return f"{what} at {where}"


@dataclass(frozen=True)
class ExactSolution:
    """An exact displacement field, for error norms by quadrature.

    displacement(x): (n, dim) -> (n, dim); gradient(x): (n, dim) -> (n, dim, dim) with
    gradient[:, i, j] = ∂u_i/∂x_j.
    """

    displacement: Callable[[np.ndarray], np.ndarray]
    gradient: Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Problem:
    """One linear-elasticity problem, identical for every solver.

    name/level/params identify it: ``cases.build(name, level, **params)`` rebuilds the
    same Problem (deterministically), which is how it crosses process boundaries.
    h is the mesh size used for convergence studies (max element edge length).
    """

    name: str
    level: int
    mesh: Mesh
    material: Material
    dirichlet: tuple[Dirichlet, ...] = ()
    tractions: tuple[Traction, ...] = ()
    body_forces: tuple[BodyForce, ...] = ()
    point_loads: tuple[PointLoad, ...] = ()
    exact: ExactSolution | None = None
    probes: dict[str, Probe] = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    compute: tuple[str, ...] = ("displacement", "strain_energy")
    description: str = ""
    #: load factors of a nonlinear solve, increasing to 1.0: loads and prescribed values
    #: are scaled by each in turn and the equilibrium after each step is reported
    load_steps: tuple[float, ...] = field(default=(), metadata=HASHED_UNLESS_DEFAULT)
    # published values the harness checks (contracts.reference_values), never a solver's input
    published: tuple[ReferenceValue, ...] = ()
    # convergence orders the harness checks over the levels (a case file's [orders])
    expected_orders: tuple[ExpectedOrder, ...] = field(default=(),
                                                       metadata=HASHED_UNLESS_DEFAULT)

    @property
    def dim(self) -> int:
        return self.mesh.dim

    @property
    def n_dofs(self) -> int:
        return self.mesh.n_nodes * self.mesh.dim

    @property
    def nonlinear(self) -> bool:
        """True for a hyperelastic (large-deformation) Problem, solved by Newton's method."""
        return self.material.law != "linear"

    @cached_property
    def h(self) -> float:
        """Largest element edge length (computed once: ~1 s at two million tetrahedra, and
        every row of a case level reads it; a Problem's arrays never change once built)."""
        return max_edge_length(self.mesh.points, self.mesh.cells)

    def needs(self) -> set[str]:
        """Capabilities an adapter must have to solve this Problem (see adapters)."""
        needs = {f"dim{self.dim}"}
        if self.dim == 2:
            needs.add(f"plane_{self.material.plane}")
        if self.tractions:
            needs.add("traction")
        if self.body_forces:
            needs.add("body_force")
        if self.point_loads:
            needs.add("point_load")
        if any(d.values is not None and np.any(d.values != 0) for d in self.dirichlet):
            needs.add("nonzero_dirichlet")
        if "mass" in self.compute:
            needs.add("consistent_mass")
        if self.nonlinear:
            needs.add(self.material.law)
        return needs


#: True while build_problem runs the factory of a spec marked ``"validated": true``.
_PARENT_VALIDATED: ContextVar[bool] = ContextVar("femcheck_parent_validated", default=False)


def build_problem(spec: dict) -> "Problem":
    """The Problem a spec names: ``{"factory": "module:function", "args": [...], "kwargs": {...}}``.

    The harness and every isolated child (each MPI rank) make this same call, which is how
    they all hold the identical Problem. A spec with ``"validated": true`` comes from a
    harness that has already built and validated this very Problem (builds are
    deterministic): contracts.validation.validate then returns at once while the factory
    runs, so a child (and each of its ranks) does not check a large mesh again.
    """
    module_name, _, function_name = spec["factory"].partition(":")
    factory = getattr(importlib.import_module(module_name), function_name)
    token = _PARENT_VALIDATED.set(spec.get("validated") is True)
    try:
        return factory(*spec.get("args", ()), **spec.get("kwargs", {}))
    finally:
        _PARENT_VALIDATED.reset(token)


def validated_by_parent() -> bool:
    """Whether the Problem being built was validated by the harness that sent its spec."""
    return _PARENT_VALIDATED.get()


def nodal_field(values: np.ndarray | Sequence[float], n_nodes: int, dim: int) -> np.ndarray:
    """Expand a constant vector (dim,) or check a nodal field (n_nodes, dim)."""
    values = np.asarray(values, dtype=float)
    if values.shape == (dim,):
        return np.broadcast_to(values, (n_nodes, dim)).copy()
    if values.shape == (n_nodes, dim):
        return values
    raise ValueError(
        f"a load or prescribed value must have shape ({dim},) or ({n_nodes}, {dim}), "
        f"got {values.shape}"
    )
