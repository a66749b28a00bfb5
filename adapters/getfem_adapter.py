"""GetFEM adapter (Debian's python3-getfem 5.4): GetFEM assembles and solves.

``gf.Mesh('ptND', points, cells)`` keeps the point and cell numbering, but the dofs of a
P1 vector MeshFem are numbered cell by cell, not by point: node i's dofs are found through
each cell's point ids and dof ids (``pid_from_cvid``/``basic_dof_from_cv``) and then
checked against ``basic_dof_nodes``. A boundary group is a mesh region of (cell, face)
pairs; face f of a GetFEM simplex is the one opposite its local vertex f (checked per
group with ``pid_in_faces``). Solvers: GetFEM's MUMPS on the condensed ``Spmat``, or
its CG with an incomplete LDLᵀ preconditioner (GetFEM has no AMG). Its SuperLU is not
offered: in Debian 12's build it crashes on every matrix. The dynamics' mass is GetFEM's
``asm_mass_matrix`` times ρh. The hyperelastic laws: GetFEM's own finite-strain
potentials (adapters/getfem_nonlinear.py) under the shared Newton loop.
"""

from __future__ import annotations

import re

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution, SolverInfo

from .assembled_system import (
    check_node_coordinates,
    load_vector,
    relative_residual,
    timed_solve,
)
from .base import HYPERELASTIC_LAWS, LINEAR_ELASTICITY, Adapter, module_available
from .lame import lame_parameters, thickness
from .mesh_maps import locate_facets
from .node_major import FrameworkMatrices, OwnMatrices, own_linear_system
from .quiet import captured_stdout

INTEGRATION = {2: "IM_TRIANGLE(2)", 3: "IM_TETRAHEDRON(2)"}  # exact for P1 × P1 loads


#: the Debian packages whose code shapes GetFEM's results (its solver library included)
DEBIAN_PACKAGES = ("python3-getfem", "libgetfem5", "libmumps-seq-5.5")


def cell_vertices(mesh, n_cells: int, dim: int) -> np.ndarray:
    """(n_cells, dim+1) point ids of each GetFEM convex, in GetFEM's local vertex order."""
    pids, _ = mesh.pid_from_cvid(np.arange(n_cells))
    return np.asarray(pids).reshape(n_cells, dim + 1)


def dof_map(mesh, space, problem: Problem) -> np.ndarray:
    """(n_nodes, dim) GetFEM dofs of each node, checked against GetFEM's dof coordinates."""
    n_nodes, n_cells, dim = problem.mesh.n_nodes, problem.mesh.n_cells, problem.dim
    check_node_coordinates(mesh.pts().T, problem, "getfem")
    dofs, _ = space.basic_dof_from_cvid(np.arange(n_cells))
    # a P1 vector dof per (vertex, component)
    dofs = np.asarray(dofs).reshape(n_cells, dim + 1, dim)
    dof_of_node = np.full((n_nodes, dim), -1)
    dof_of_node[cell_vertices(mesh, n_cells, dim).ravel()] = dofs.reshape(-1, dim)
    if (dof_of_node < 0).any():
        orphan = int(np.flatnonzero(dof_of_node[:, 0] < 0)[0])
        raise ValueError(f"getfem: node {orphan} belongs to no cell")
    if len(np.unique(dof_of_node)) != space.nbdof():
        raise ValueError(f"getfem: the {space.nbdof()} dofs are not one per node and component")
    coordinates = space.basic_dof_nodes().T
    for component in range(dim):
        check_node_coordinates(coordinates[dof_of_node[:, component]], problem, "getfem")
    return dof_of_node


def mark_boundaries(mesh, problem: Problem) -> dict[str, int]:
    """Each boundary group as a GetFEM region of its (cell, face) pairs; name → region id."""
    dim, n_nodes = problem.dim, problem.mesh.n_nodes
    outer = np.asarray(mesh.outer_faces())  # (2, n): convex id, face number
    vertices = cell_vertices(mesh, problem.mesh.n_cells, dim)[outer[0]]
    keep = np.arange(dim + 1)[None, :] != outer[1][:, None]  # face f omits local vertex f
    faces = vertices[keep].reshape(-1, dim)
    regions = {}
    for region, (group, facets) in enumerate(problem.mesh.boundaries.items(), start=1):
        chosen = outer[:, locate_facets(faces, facets, n_nodes, group)]
        mesh.set_region(region, chosen)
        found = np.unique(mesh.pid_in_faces(chosen)) if chosen.size else np.zeros(0, int)
        if not np.array_equal(found, np.unique(facets)):
            raise ValueError(f"getfem: region of boundary group {group!r} "
                             f"holds nodes other than the group's")
        regions[group] = region
    return regions


def as_scipy(matrix) -> sp.csr_matrix:
    """A GetFEM Spmat as scipy CSR."""
    columns, rows = matrix.csc_ind()
    n_rows, n_columns = matrix.size()
    return sp.csc_matrix((matrix.csc_val(), rows, columns), shape=(n_rows, n_columns)).tocsr()


def solve_getfem(K, A: sp.csr_matrix, b: np.ndarray, free: np.ndarray, solver: str, rtol: float,
                 maxiter: int) -> tuple[np.ndarray, SolverInfo]:
    """Solve K_ff u_f = b (A = K_ff in scipy, for the residual) with a GetFEM solver on the
    condensed copy of GetFEM's own K."""
    import getfem as gf

    if free.size == 0:  # every dof prescribed: nothing to solve (MUMPS refuses N = 0, -16)
        return np.zeros(0), SolverInfo(name=solver, residual=0.0, converged=True, rtol=rtol)
    matrix = gf.Spmat("copy", K, free, free)
    if solver == "mumps":
        x = np.asarray(gf.linsolve("mumps", matrix, b)).ravel()
    else:
        preconditioner = gf.Precond("ildlt", matrix)
        with captured_stdout() as printed:  # 'noisy' prints one line per iteration
            x = np.asarray(gf.linsolve("cg", matrix, b, preconditioner, "noisy", "res", rtol,
                                       "maxiter", maxiter)).ravel()
        residual = relative_residual(A, b, x)
        return x, SolverInfo(name=solver, iterations=cg_iterations(printed[0]), residual=residual,
                             converged=bool(residual <= rtol), rtol=rtol)
    return x, SolverInfo(name=solver, residual=relative_residual(A, b, x))


def cg_iterations(noisy_output: str) -> int:
    """The iteration count from the output of GetFEM's noisy CG (it returns none)."""
    counts = [int(m) for m in re.findall(r"iter\s+(\d+)", noisy_output)]
    if not counts:
        raise RuntimeError(f"getfem: no iteration count in the CG output: {noisy_output[-200:]!r}")
    return max(counts)


class GetfemModel:
    """The Problem's mesh, P1 vector MeshFem, boundary regions and integration in GetFEM."""

    def __init__(self, problem: Problem):
        import getfem as gf

        gf.util("trace level", 0)  # GetFEM's warnings go to stderr otherwise
        self.problem = problem
        self.mesh = gf.Mesh("ptND", problem.mesh.points.T.astype(float),
                            problem.mesh.cells.T.astype(int))
        self.space = gf.MeshFem(self.mesh, problem.dim)
        self.space.set_classical_fem(1)
        self.dof_of_node = dof_map(self.mesh, self.space, problem)
        self.regions = mark_boundaries(self.mesh, problem)
        self.integration = gf.MeshIm(self.mesh, gf.Integ(INTEGRATION[problem.dim]))
        self.K_getfem = None  # GetFEM's own K (a Spmat), for its solvers

    def load_vector(self) -> np.ndarray:
        """f: the P1 load fields times GetFEM's mass matrices (asm_mass_matrix), point loads."""
        import getfem as gf

        integration, space = self.integration, self.space
        h = thickness(self.problem.material, self.problem.dim)
        return load_vector(self.problem, self.dof_of_node, space.nbdof(),
                           lambda: h * as_scipy(gf.asm_mass_matrix(integration, space)),
                           lambda group: h * as_scipy(gf.asm_mass_matrix(
                               integration, space, space, self.regions[group])))

    def own_matrices(self, plane: str | None, with_mass: bool) -> OwnMatrices:
        """K (asm_linear_elasticity), M = ρh ∫u·v and f (asm_mass_matrix times the P1 load
        fields), in GetFEM's dofs."""
        import getfem as gf

        problem, mesh, space, integration = self.problem, self.mesh, self.space, self.integration
        lam, mu = lame_parameters(problem.material, problem.dim, plane)
        h = thickness(problem.material, problem.dim)
        constants = gf.MeshFem(mesh, 1)
        constants.set_classical_fem(0)
        ones = np.ones(constants.nbdof())
        self.K_getfem = gf.asm_linear_elasticity(integration, space, constants,
                                                 h * lam * ones, h * mu * ones)
        f = self.load_vector()
        M = (problem.material.rho * h * as_scipy(gf.asm_mass_matrix(integration, space))
             if with_mass else None)
        return OwnMatrices(as_scipy(self.K_getfem), M, f, self.dof_of_node)


class GetfemAdapter(FrameworkMatrices, Adapter):
    """GetFEM assembly with its MUMPS or CG + ILDLᵀ."""

    name = "getfem"
    # not "superlu": Debian 12's GetFEM 5.4.2 crashes (SIGSEGV in libsuperlu5's dgssvx)
    # on any matrix, a 5 × 5 tridiagonal one included
    direct_solvers = ("mumps",)
    iterative_solvers = ("cg+ildlt",)
    distributions = ("numpy", "scipy")
    debian_packages = DEBIAN_PACKAGES  # python3-getfem has no pip metadata
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        return module_available("getfem", "GetFEM (Debian python3-getfem)")

    def solve(self, problem: Problem, options: dict) -> Solution:
        if problem.nonlinear:
            return self.solve_hyperelastic(problem, options)
        solver = self.choose_solver(options, problem.n_dofs, problem.dim)
        return timed_solve(self.name, problem, lambda: GetfemModel(problem),
                           lambda model: own_linear_system(problem, model.own_matrices(
                               options.get("plane"), with_mass=False)),
                           lambda model, system, A, b, free: solve_getfem(
                               model.K_getfem, A, b, free, solver,
                               float(options.get("rtol", 1e-10)),
                               int(options.get("maxiter", 20000))),
                           self.framework_versions)

    def solve_hyperelastic(self, problem: Problem, options: dict) -> Solution:
        """Newton on GetFEM's finite-strain potentials (adapters.getfem_nonlinear), same
        load steps and stopping rule as every code (adapters.hyperelastic_newton)."""
        from .getfem_nonlinear import hyperelastic_forms
        from .hyperelastic_newton import timed_hyperelastic_solve

        return timed_hyperelastic_solve(
            self.name, problem, options, lambda: GetfemModel(problem),
            lambda model: (model.load_vector(), model.dof_of_node),
            lambda model, law: hyperelastic_forms(problem, model.mesh, model.space, law.law,
                                                  law.lam, law.mu, law.h, as_scipy),
            self.framework_versions)

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        return GetfemModel(problem).own_matrices(None, with_mass)
