"""What the NGSolve, FElupe and Nutils adapters share once their framework has assembled K and f.

Each of them hands over the framework's own unconstrained K (scipy sparse), f and the map
``dof_of_node`` (node i, component c -> dof); from there the contract's quantities are the
same for all: ½uᵀKu, fᵀu, K u − f at the constrained dofs, in the Problem's node order.
Also here: the Dirichlet data as dof vectors, a dof map's check against the Problem, and
elimination of the constrained dofs for the adapters that solve with scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from contracts.problem import Problem, nodal_field
from contracts.solution import Solution, SolverInfo, peak_memory_mb


@dataclass
class Constraints:
    """Constrained dofs (sorted, unique) and a full-length vector holding their values."""

    dofs: np.ndarray
    values: np.ndarray


def dirichlet_dofs(problem: Problem, dof_of_node: np.ndarray, n_dofs: int) -> Constraints:
    """The Problem's Dirichlet conditions in a framework's dof numbering."""
    values = np.zeros(n_dofs)
    dofs = []
    for bc in problem.dirichlet:
        nodes = problem.mesh.boundary_nodes(bc.boundary)
        group = dof_of_node[np.ix_(nodes, bc.components)]
        if bc.values is not None:
            field = nodal_field(bc.values, problem.mesh.n_nodes, problem.dim)
            values[group] = field[np.ix_(nodes, bc.components)]
        dofs.append(group.ravel())
    return Constraints(np.unique(np.concatenate(dofs)) if dofs else np.zeros(0, int), values)


def check_node_coordinates(adapter: str, framework_points: np.ndarray, problem: Problem) -> None:
    """Raise naming the first node whose framework coordinates are not the Problem's.

    A framework that renumbered the nodes would otherwise return a silently permuted
    displacement; coordinates are copied, not computed, so they must agree exactly.
    """
    points = problem.mesh.points
    framework_points = np.asarray(framework_points, dtype=float)[:, :problem.dim]
    if framework_points.shape != points.shape:
        raise ValueError(f"{adapter}: the framework holds {framework_points.shape[0]} nodes, "
                         f"the Problem {points.shape[0]}")
    wrong = np.flatnonzero(np.any(framework_points != points, axis=1))
    if len(wrong):
        node = int(wrong[0])
        raise ValueError(f"{adapter}: node order mismatch: framework node {node} is at "
                         f"{framework_points[node].tolist()}, "
                         f"Problem node {node} at {points[node].tolist()}")


def condense(K: sp.spmatrix, f: np.ndarray, constraints: Constraints
             ) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """(K_ff, f_f − K_fc g_c, free dofs): elimination of the constrained dofs."""
    K = sp.csr_matrix(K)
    free = np.setdiff1d(np.arange(K.shape[0]), constraints.dofs)
    b = f - K @ constraints.values
    return K[free][:, free].tocsr(), b[free], free


def relative_residual(A: sp.spmatrix, b: np.ndarray, x: np.ndarray) -> float:
    """‖b − Ax‖/‖b‖ (‖b − Ax‖ when b = 0)."""
    norm_b = np.linalg.norm(b)
    return float(np.linalg.norm(b - A @ x) / (norm_b if norm_b > 0 else 1.0))


def linear_solution(adapter: str, problem: Problem, K: sp.spmatrix, f: np.ndarray, u: np.ndarray,
                    constraints: Constraints, dof_of_node: np.ndarray, info: SolverInfo,
                    versions: dict[str, str], timings: dict[str, float]) -> Solution:
    """The Solution of the contract from the framework's K, f and full dof vector u."""
    Ku = K @ u
    reactions = np.zeros_like(u)
    reactions[constraints.dofs] = (Ku - f)[constraints.dofs]
    solution = Solution(
        adapter=adapter, case=problem.name, level=problem.level,
        status="ok" if info.converged else "failed",
        reason="" if info.converged else f"{info.name} did not reach rtol {info.rtol}",
        displacement=u[dof_of_node], strain_energy=float(0.5 * u @ Ku),
        external_work=float(f @ u), reactions=reactions[dof_of_node],
        solver=info, n_dofs=problem.n_dofs, versions=versions,
    )
    solution.timings = timings
    solution.peak_memory_mb = peak_memory_mb()
    return solution
