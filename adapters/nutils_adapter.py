"""Nutils adapter: the Problem's mesh as a Nutils simplex topology, K from the strain energy.

``nutils.mesh.simplex`` wants each cell's vertices sorted (Nutils orients by itself) and a
boundary group as (element, edge) pairs, edge j being the face without the element's
vertex j. The 'std' degree-1 basis numbers its functions by vertex: checked element by
element (its functions must be its Problem nodes, its vertices their points). The displacement
argument is one flat vector, node by node (dof of node i, component c = dim·i + c). K is
the second derivative of ∫½σ:ε h, f the derivative of the load integrals of the P1
fields (degree 2: exact). Solved with Nutils' own matrix solvers (scipy backend), the
constrained dofs passed as Nutils constraints: direct, or CG + Jacobi ("diag"; Nutils'
"spilu" is not symmetric, so not a CG preconditioner). The dynamics' mass is the second
derivative of ∫½ρh u·u.
"""

from __future__ import annotations

import functools
import operator
import time

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem, nodal_field
from femcheck.contracts.solution import Solution, SolverInfo

from .assembled_system import (
    LinearSystem,
    linear_system,
    relative_residual,
    timed_solve,
)
from .base import (
    HYPERELASTIC_LAWS,
    LINEAR_ELASTICITY,
    Adapter,
    distribution_version,
    module_available,
)
from .lame import lame_parameters, thickness
from .mesh_maps import locate_facets
from .node_major import FrameworkMatrices, OwnMatrices

#: P1 × P1 products (load fields times test functions) are degree 2: degree 2 is exact.
LOAD_DEGREE = 2


def nutils_topology(problem: Problem, groups: dict[str, str]):
    """(topology, geometry) of the Problem's mesh, with ``groups`` as boundary groups.

    The only version-specific call of this adapter (``nutils.mesh.simplex``'s arguments).
    """
    from nutils import mesh

    nodes = np.sort(problem.mesh.cells, axis=1)
    dim = problem.dim
    # face j of element e: its sorted vertices without vertex j
    faces = np.stack([np.delete(nodes, j, axis=1) for j in range(dim + 1)], axis=1)  # (e, j, dim)
    candidates = faces.reshape(-1, dim)
    btags = {}
    for group, tag in groups.items():
        found = locate_facets(candidates, problem.mesh.boundaries[group], problem.mesh.n_nodes,
                              group)
        btags[tag] = np.column_stack(np.divmod(found, dim + 1))
    return mesh.simplex(nodes, nodes, np.asarray(problem.mesh.points, float), {}, btags, {})


def check_basis_order(problem: Problem, topology, geometry, basis) -> None:
    """Raise naming the first Problem node whose basis function or coordinates differ.

    Element e's basis functions must be its sorted Problem nodes (function i belongs to
    node i), and the geometry at its vertices their points (per element: cheap at any size).
    """
    nodes = np.sort(problem.mesh.cells, axis=1)
    dofs = np.array([basis.get_dofs(element) for element in range(len(nodes))])
    if dofs.shape != nodes.shape or len(basis) != problem.mesh.n_nodes:
        raise ValueError(f"nutils: {len(basis)} basis functions for {problem.mesh.n_nodes} nodes")
    wrong = np.argwhere(dofs != nodes)
    if len(wrong):
        element, vertex = wrong[0]
        raise ValueError(f"nutils: node order mismatch: in element {element} Problem node "
                         f"{nodes[element, vertex]} has basis function {dofs[element, vertex]}")
    vertices = topology.sample("bezier", 2).eval(geometry).reshape(nodes.shape + (problem.dim,))
    wrong = np.argwhere(np.any(vertices != problem.mesh.points[nodes], axis=2))
    if len(wrong):
        node = nodes[tuple(wrong[0])]
        raise ValueError(f"nutils: node order mismatch: Problem node {node} is at "
                         f"{problem.mesh.points[node].tolist()}, "
                         f"Nutils puts it at {vertices[tuple(wrong[0])].tolist()}")


def nutils_model(problem: Problem) -> dict:
    """Topology, geometry, degree-1 basis (order checked) and boundary tags of the Problem."""
    groups = {t.boundary: f"group{i}" for i, t in enumerate(problem.tractions)}
    topology, geometry = nutils_topology(problem, groups)
    basis = topology.basis("std", degree=1)
    check_basis_order(problem, topology, geometry, basis)
    return {"topology": topology, "geometry": geometry, "basis": basis, "groups": groups}


def nutils_forms(problem: Problem, model: dict, plane: str | None, with_mass: bool):
    """(K as {"nutils", "scipy"}, M = ∂²/∂u² ∫½ρh u·u or None, f = ∂/∂u of the load integrals)."""
    from nutils import function

    topology, geometry, basis = (model[k] for k in ("topology", "geometry", "basis"))
    n, dim = problem.mesh.n_nodes, problem.dim
    argument = function.Argument("u", (n * dim,))
    u = basis @ np.reshape(argument, (n, dim))
    h = thickness(problem.material, dim)
    K = stiffness(problem, u, geometry, topology, h, plane)
    f = load_vector(problem, model)
    M = None
    if with_mass:
        kinetic = topology.integral(0.5 * problem.material.rho * h * (u @ u)
                                    * function.J(geometry), degree=LOAD_DEGREE)
        mass = function.derivative(function.derivative(kinetic, "u"), "u").eval(legacy=True)
        M = sp.csr_matrix(mass.export("csr"))
    return K, M, f


def load_vector(problem: Problem, model: dict) -> np.ndarray:
    """f = ∂/∂u of the load integrals of the P1 fields (degree 2: exact) plus point loads."""
    from nutils import function

    topology, geometry, basis, groups = (model[k] for k in ("topology", "geometry", "basis",
                                                            "groups"))
    n, dim = problem.mesh.n_nodes, problem.dim
    argument = function.Argument("u", (n * dim,))
    u = basis @ np.reshape(argument, (n, dim))
    h = thickness(problem.material, dim)

    def nodal(values):  # a P1 field
        return basis @ nodal_field(values, n, dim)

    loads = [topology.integral(h * (nodal(b.values) @ u) * function.J(geometry),
                               degree=LOAD_DEGREE)
             for b in problem.body_forces]
    loads += [topology.boundary[groups[t.boundary]].integral(
        h * (nodal(t.values) @ u) * function.J(geometry), degree=LOAD_DEGREE)
        for t in problem.tractions]
    f = np.zeros(n * dim)
    if loads:
        f += function.derivative(functools.reduce(operator.add, loads), "u").eval()
    for point in problem.point_loads:
        f[point.node * dim:(point.node + 1) * dim] += np.asarray(point.force, dtype=float)
    return f


def stiffness(problem: Problem, u, geometry, topology, h: float, plane: str | None) -> dict:
    """K = ∂²/∂u² ∫½σ:ε h, as the Nutils matrix and as scipy CSR."""
    from nutils import function

    lam, mu = lame_parameters(problem.material, problem.dim, plane)
    gradient = function.grad(u, geometry)
    strain = 0.5 * (gradient + np.transpose(gradient))
    stress = lam * np.trace(strain) * np.eye(problem.dim) + 2 * mu * strain
    density = 0.5 * h * np.sum(stress * strain)
    energy = topology.integral(density * function.J(geometry), degree=2)
    matrix = function.derivative(function.derivative(energy, "u"), "u").eval(legacy=True)
    return {"nutils": matrix, "scipy": sp.csr_matrix(matrix.export("csr"))}


class NutilsAdapter(FrameworkMatrices, Adapter):
    """Nutils 9 with its direct or CG + Jacobi matrix solvers (scipy backend)."""

    name = "nutils"
    direct_solvers = ("nutils-direct",)
    iterative_solvers = ("nutils-cg+diag",)
    distributions = ("nutils", "numpy", "scipy")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        return module_available("nutils", "Nutils")

    def solve(self, problem: Problem, options: dict) -> Solution:
        n, dim = problem.mesh.n_nodes, problem.dim
        if problem.nonlinear:  # Newton on ψ (adapters.nutils_nonlinear)
            from .nutils_nonlinear import solve_hyperelastic

            start = time.perf_counter()
            model = nutils_model(problem)
            mesh_time = time.perf_counter() - start
            solution = solve_hyperelastic(problem, options, self.name, model,
                                          load_vector(problem, model))
            solution.timings = {"mesh": mesh_time, **solution.timings}
            return solution
        solver = self.choose_solver(options, problem.n_dofs, dim)
        matrix = None  # Nutils' own K, which its solvers take

        def assemble(model) -> LinearSystem:
            nonlocal matrix
            K, _, f = nutils_forms(problem, model, options.get("plane"), with_mass=False)
            matrix = K["nutils"]
            return linear_system(problem, K["scipy"], f, np.arange(n * dim).reshape(n, dim))

        def solve_free(model, system, A, b, free):
            constrain = np.full(n * dim, np.nan)
            constrain[system.constrained] = system.prescribed[system.constrained]
            if solver in self.direct_solvers:
                solution_vector = matrix.solve(system.f, constrain=constrain, solver="direct")
                info = SolverInfo(name=solver)
            else:
                solution_vector, info = self.cg(matrix, system.f, constrain,
                                                float(options.get("rtol", 1e-10)),
                                                int(options.get("maxiter", 20000)))
            if solution_vector is None:  # no iterate comes back from a failed Nutils solve
                return None, info
            info.residual = relative_residual(A, b, solution_vector[free])
            return solution_vector[free], info

        return timed_solve(self.name, problem, lambda: nutils_model(problem), assemble,
                           solve_free,
                           lambda: {d: distribution_version(d) for d in self.distributions})

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        K, M, f = nutils_forms(problem, nutils_model(problem), None, with_mass)
        n, dim = problem.mesh.n_nodes, problem.dim
        return OwnMatrices(K["scipy"], M, f, np.arange(n * dim).reshape(n, dim))

    @staticmethod
    def cg(matrix, f: np.ndarray, constrain: np.ndarray, rtol: float, maxiter: int):
        """Nutils' CG with Jacobi to ‖b − Au‖ ≤ rtol‖b‖ on the constrained system."""
        from nutils.matrix import MatrixError, ToleranceNotReached

        residuals: list[float] = []
        info = SolverInfo(name="nutils-cg+diag", rtol=rtol)
        try:
            x = matrix.solve(f, constrain=constrain, solver="cg", precon="diag", rtol=rtol,
                             maxiter=maxiter, callback=residuals.append)
        except ToleranceNotReached:
            x, info.converged = None, False
        except MatrixError as error:  # scipy's cg stopping at maxiter: "... error: status N"
            if "status" not in str(error):
                raise
            x, info.converged = None, False
        info.iterations = len(residuals)
        return x, info
