"""The common half of the adapters whose framework hands over its assembled matrices.

The framework builds K (and, where asked, the P1 mass matrices of cells and boundary
facets) in its own dof numbering; ``dof_of_node[i, c]`` names the framework dof of node i,
component c. From there everything is framework-independent: the load vector (a P1
field g integrated exactly is M g, M the P1 mass matrix), the Dirichlet data, the
condensed system K_ff u_f = f_f − K_fc ū, its relative residual, and the Solution (energy
½uᵀKu, work fᵀu, reactions K u − f with the framework's own K). Node order is checked,
never assumed: ``check_node_coordinates``. ``timed_solve`` runs the four timed phases
(mesh, assembly, solve, postprocess) that every such adapter's ``solve`` shares, with the
framework's own parts passed in. Used by scikit-fem, NGSolve, FElupe, Nutils, MFEM, GetFEM,
Kratos and SfePy.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem, nodal_field
from femcheck.contracts.solution import Solution, SolverInfo, peak_memory_mb

Model = TypeVar("Model")


@dataclass
class LinearSystem:
    """The assembled, unconstrained system K u = f and its constraints, in the framework's
    dof order."""

    K: sp.csr_matrix
    f: np.ndarray  # tractions + body forces + point loads
    prescribed: np.ndarray  # full-length vector holding the Dirichlet values at `constrained`
    constrained: np.ndarray  # constrained dof indices (sorted, unique)
    dof_of_node: np.ndarray  # (n_nodes, dim): the dof of node i, component c


def check_node_coordinates(coordinates: np.ndarray, problem: Problem, framework: str) -> None:
    """Raise naming the first node whose framework coordinates are not the Problem's.

    The adapters map node i to the framework's vertex (or dof) i; a framework that
    renumbered them would otherwise give every displacement to the wrong node, silently.
    Coordinates beyond the Problem's dimension (a 2D mesh held in 3D) are ignored. The
    tolerance, 1e-12 × the mesh's size, allows for dof coordinates the framework computes
    (GetFEM maps them from the reference element) and is far below any two nodes' distance.
    """
    points = problem.mesh.points
    coordinates = np.asarray(coordinates, dtype=float)
    if coordinates.ndim == 2 and coordinates.shape[1] > problem.dim:
        coordinates = coordinates[:, :problem.dim]
    if coordinates.size != points.size:
        raise ValueError(f"{framework}: the framework holds {coordinates.size // problem.dim} "
                         f"nodes, the Problem {points.shape[0]}")
    coordinates = coordinates.reshape(points.shape)
    scale = max(float(np.abs(points).max()), 1.0)
    wrong = np.flatnonzero(np.abs(coordinates - points).max(axis=1) > 1e-12 * scale)
    if wrong.size:
        node = int(wrong[0])
        raise ValueError(f"{framework}: node {node} is at {coordinates[node].tolist()} "
                         f"in the framework's mesh, expected {points[node].tolist()} "
                         f"(node order not preserved)")


def load_vector(problem: Problem, dof_of_node: np.ndarray, n_dofs: int,
                cell_mass: Callable[[], sp.spmatrix],
                facet_mass: Callable[[str], sp.spmatrix]) -> np.ndarray:
    """Body forces, tractions and point loads as one vector in the framework's dof order.

    ``cell_mass()`` and ``facet_mass(group)`` return the framework's vector P1 mass
    matrices (∫ h u·v over the cells, over the group's facets); they are called only for
    the loads the Problem has, since assembling a mass matrix costs as much as K.
    """
    n_nodes, dim = problem.mesh.n_nodes, problem.dim

    def as_dofs(values: np.ndarray) -> np.ndarray:
        vector = np.zeros(n_dofs)
        vector[dof_of_node] = nodal_field(values, n_nodes, dim)
        return vector

    f = np.zeros(n_dofs)
    if problem.body_forces:
        f += cell_mass() @ sum(as_dofs(body.values) for body in problem.body_forces)
    for traction in problem.tractions:
        f += facet_mass(traction.boundary) @ as_dofs(traction.values)
    for point in problem.point_loads:
        f[dof_of_node[point.node]] += np.asarray(point.force, dtype=float)
    return f


def linear_system(problem: Problem, K: sp.spmatrix, f: np.ndarray,
                  dof_of_node: np.ndarray) -> LinearSystem:
    """K, f and the Dirichlet data (constrained dofs, prescribed values) in framework dofs."""
    n_nodes, dim = problem.mesh.n_nodes, problem.dim
    fixed, values = np.zeros((n_nodes, dim), bool), np.zeros((n_nodes, dim))
    for bc in problem.dirichlet:
        block = np.ix_(problem.mesh.boundary_nodes(bc.boundary), bc.components)
        fixed[block] = True
        if bc.values is not None:
            values[block] = nodal_field(bc.values, n_nodes, dim)[block]
    prescribed = np.zeros(len(f))
    prescribed[dof_of_node] = values
    constrained = np.sort(dof_of_node[fixed])
    return LinearSystem(sp.csr_matrix(K), f, prescribed, constrained, dof_of_node)


def condensed(system: LinearSystem) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """(K_ff, f_f − K_fc ū, free dofs): the system on the free dofs."""
    free = np.setdiff1d(np.arange(len(system.f)), system.constrained)
    rhs = system.f - system.K @ system.prescribed
    return system.K[free][:, free].tocsr(), rhs[free], free


def relative_residual(A: sp.spmatrix, b: np.ndarray, x: np.ndarray) -> float:
    """‖b − Ax‖/‖b‖ (‖b − Ax‖ when b = 0)."""
    norm_b = np.linalg.norm(b)
    return float(np.linalg.norm(b - A @ x) / (norm_b if norm_b > 0 else 1.0))


def solution_of(adapter: str, problem: Problem, system: LinearSystem, u_free: np.ndarray,
                free: np.ndarray, info: SolverInfo, versions: dict[str, str]) -> Solution:
    """The Solution in the Problem's node order, energies and reactions from the framework's K."""
    u = system.prescribed.copy()
    u[free] = u_free
    Ku = system.K @ u
    reactions = np.zeros_like(u)
    reactions[system.constrained] = (Ku - system.f)[system.constrained]
    return Solution(
        adapter=adapter, case=problem.name, level=problem.level,
        status="ok" if info.converged else "failed",
        reason="" if info.converged else f"{info.name} did not reach rtol {info.rtol}",
        displacement=u[system.dof_of_node],
        strain_energy=float(0.5 * u @ Ku),
        external_work=float(system.f @ u),
        reactions=reactions[system.dof_of_node],
        solver=info, n_dofs=problem.n_dofs, versions=versions,
        peak_memory_mb=peak_memory_mb(),
    )


#: The solve phase: (model, system, K_ff, f_f − K_fc ū, free dofs) → (u on the free dofs,
#: SolverInfo), or (None, info) when the framework returned no iterate (a failed solve).
SolveStep = Callable[[Model, LinearSystem, sp.csr_matrix, np.ndarray, np.ndarray],
                     tuple[np.ndarray | None, SolverInfo]]


def timed_solve(adapter: str, problem: Problem, build: Callable[[], Model],
                assemble: Callable[[Model], LinearSystem], solve: SolveStep,
                versions: Callable[[], dict[str, str]],
                condense: Callable[[LinearSystem], tuple[sp.csr_matrix, np.ndarray, np.ndarray]]
                = condensed) -> Solution:
    """The linear solve of an assembled adapter in its four timed phases.

    mesh: ``build()``, the framework's mesh, space and dof map (its model); assembly:
    ``assemble(model)``, the LinearSystem in the framework's dofs, then ``condense`` to the
    free dofs; solve: ``solve(...)``; postprocess: the Solution (``solution_of``, versions
    included). A solve that returns no iterate gives a failed Solution naming the solver,
    its rtol and its iterations, with the timings so far.
    """
    timings = {}
    start = time.perf_counter()
    model = build()
    timings["mesh"] = time.perf_counter() - start

    start = time.perf_counter()
    system = assemble(model)
    A, b, free = condense(system)
    timings["assembly"] = time.perf_counter() - start

    start = time.perf_counter()
    u_free, info = solve(model, system, A, b, free)
    timings["solve"] = time.perf_counter() - start
    if u_free is None:
        return Solution(adapter=adapter, case=problem.name, level=problem.level,
                        status="failed",
                        reason=f"{info.name} did not reach rtol {info.rtol} "
                               f"in {info.iterations} iterations",
                        solver=info, n_dofs=problem.n_dofs, timings=timings)

    start = time.perf_counter()
    solution = solution_of(adapter, problem, system, u_free, free, info, versions())
    timings["postprocess"] = time.perf_counter() - start
    solution.timings = timings
    return solution
