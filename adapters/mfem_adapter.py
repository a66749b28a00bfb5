"""PyMFEM adapter (serial wheel, mfem 4.7.0.1): MFEM assembles, scipy or MFEM's CG solves.

The mesh is built vertex by vertex from the Problem's arrays (``AddVertex``, then
``AddTriangle``/``AddTet``); each boundary group becomes one boundary attribute, so a
traction is the group's boundary mass matrix times the P1 field. MFEM keeps the vertex
order, and with ``Ordering.byVDIM`` node i, component c is vertex dof i's vdof c; both are
checked. mfem ≥ 4.8 needs numpy ≥ 2, hence the pin; the serial wheel has no direct solver
and no AMG (hypre is in the parallel build only): the direct solve hands MFEM's K to
scipy's SuperLU, the iterative one is MFEM's CG with a symmetric Gauss-Seidel smoother.
The dynamics' mass is MFEM's VectorMassIntegrator with ρh. The hyperelastic laws: MFEM's
NonlinearForm with a Python integrator (adapters/mfem_nonlinear.py; MFEM's own models are
other laws) under the shared Newton loop.
"""

from __future__ import annotations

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
from .base import (
    HYPERELASTIC_LAWS,
    LINEAR_ELASTICITY,
    Adapter,
    distribution_version,
    module_available,
)
from .lame import lame_parameters, thickness
from .node_major import FrameworkMatrices, OwnMatrices, own_linear_system
from .skfem_adapter import solve_direct

#: MFEM's CG stops on the preconditioned residual √(rᵀBr); the Euclidean one is checked
#: after each run and the tolerance tightened by this factor until it holds.
TIGHTEN = 0.1
MAX_RESTARTS = 4


def mfem_mesh(problem: Problem):
    """An mfem.Mesh of the Problem's vertices and cells; boundary group k is attribute k+1."""
    import mfem.ser as mfem

    dim, mesh_data = problem.dim, problem.mesh
    groups = list(mesh_data.boundaries)
    n_boundary = sum(len(mesh_data.boundaries[g]) for g in groups)
    mesh = mfem.Mesh(dim, mesh_data.n_nodes, mesh_data.n_cells, n_boundary, dim)
    for point in mesh_data.points:
        mesh.AddVertex([float(x) for x in point])
    add_cell = mesh.AddTriangle if dim == 2 else mesh.AddTet
    add_facet = mesh.AddBdrSegment if dim == 2 else mesh.AddBdrTriangle
    for cell in mesh_data.cells:
        add_cell([int(v) for v in cell], 1)
    for attribute, group in enumerate(groups, start=1):
        for facet in mesh_data.boundaries[group]:
            add_facet([int(v) for v in facet], attribute)
    # (generate edges, no refinement, fix orientation): the vertex numbering is kept
    (mesh.FinalizeTriMesh if dim == 2 else mesh.FinalizeTetMesh)(1, 0, True)
    return mesh, groups


def as_scipy(matrix) -> sp.csr_matrix:
    """A copy of an mfem.SparseMatrix as scipy CSR (MFEM owns the arrays it exposes)."""
    return sp.csr_matrix((matrix.GetDataArray().copy(), matrix.GetJArray().copy(),
                          matrix.GetIArray().copy()),
                         shape=(matrix.Height(), matrix.Width()))


def assembled_matrix(space, integrator, boundary_marker=None) -> sp.csr_matrix:
    """One bilinear form (a domain integrator, or a boundary one on the marked attributes)."""
    import mfem.ser as mfem

    form = mfem.BilinearForm(space)
    if boundary_marker is None:
        form.AddDomainIntegrator(integrator)
    else:
        form.AddBoundaryIntegrator(integrator, boundary_marker)
    form.Assemble()
    form.Finalize()
    return as_scipy(form.SpMat())


def vertex_dofs(mesh, space, problem: Problem) -> np.ndarray:
    """(n_nodes, dim) MFEM vdofs of each node, after checking vertex i is node i."""
    n_nodes, dim = problem.mesh.n_nodes, problem.dim
    if mesh.GetNV() != n_nodes:
        raise ValueError(f"mfem: the mesh has {mesh.GetNV()} vertices, the Problem {n_nodes} nodes")
    coordinates = np.array([mesh.GetVertexArray(i) for i in range(n_nodes)])
    check_node_coordinates(coordinates, problem, "mfem")
    scalar = np.array([space.GetVertexDofs(i)[0] for i in range(n_nodes)])
    return np.array([[space.DofToVDof(int(d), c) for c in range(dim)] for d in scalar])


def solve_cg_gs(A: sp.csr_matrix, b: np.ndarray, rtol: float,
                maxiter: int) -> tuple[np.ndarray, SolverInfo]:
    """MFEM's CG preconditioned by symmetric Gauss-Seidel, until ‖b − Ax‖ ≤ rtol‖b‖."""
    import mfem.ser as mfem

    matrix = mfem.SparseMatrix(A)
    smoother = mfem.GSSmoother(matrix)
    cg = mfem.CGSolver()
    cg.SetOperator(matrix)
    cg.SetPreconditioner(smoother)
    cg.SetMaxIter(maxiter)
    cg.SetAbsTol(0.0)
    cg.SetPrintLevel(-1)
    cg.iterative_mode = True  # each restart continues from the last iterate
    x, rhs = mfem.Vector(np.zeros(len(b))), mfem.Vector(np.asarray(b, dtype=float))
    iterations, tolerance, residual = 0, rtol, np.inf
    for _ in range(MAX_RESTARTS + 1):
        cg.SetRelTol(tolerance)
        cg.Mult(rhs, x)
        iterations += cg.GetNumIterations()
        residual = relative_residual(A, b, x.GetDataArray())
        if residual <= rtol:
            break
        tolerance *= TIGHTEN
    return x.GetDataArray().copy(), SolverInfo(name="cg+gs-mfem", iterations=iterations,
                                               residual=residual,
                                               converged=bool(residual <= rtol), rtol=rtol)


class MfemModel:
    """The Problem's mesh and P1 vector space in MFEM, and MFEM's assembled forms on it."""

    def __init__(self, problem: Problem):
        import mfem.ser as mfem

        self.problem = problem
        self.mesh, self.groups = mfem_mesh(problem)
        self.collection = mfem.H1_FECollection(1, problem.dim)  # the space keeps a reference
        self.space = mfem.FiniteElementSpace(self.mesh, self.collection, problem.dim,
                                             mfem.Ordering.byVDIM)
        self.dof_of_node = vertex_dofs(self.mesh, self.space, problem)

    def load_vector(self) -> np.ndarray:
        """f: the P1 load fields times MFEM's VectorMassIntegrator matrices, point loads."""
        import mfem.ser as mfem

        space = self.space
        h = mfem.ConstantCoefficient(thickness(self.problem.material, self.problem.dim))

        def facet_mass(group: str) -> sp.csr_matrix:
            marker = mfem.intArray([int(g == group) for g in self.groups])
            return assembled_matrix(space, mfem.VectorMassIntegrator(h), marker)

        return load_vector(self.problem, self.dof_of_node, space.GetVSize(),
                           lambda: assembled_matrix(space, mfem.VectorMassIntegrator(h)),
                           facet_mass)

    def own_matrices(self, plane: str | None, with_mass: bool) -> OwnMatrices:
        """K (ElasticityIntegrator), M = ∫ρh u·v and f (VectorMassIntegrator times the P1
        load fields), in MFEM's vdofs."""
        import mfem.ser as mfem

        problem, space = self.problem, self.space
        lam, mu = lame_parameters(problem.material, problem.dim, plane)
        h = thickness(problem.material, problem.dim)
        lam_h, mu_h = (mfem.ConstantCoefficient(v) for v in (h * lam, h * mu))
        K = assembled_matrix(space, mfem.ElasticityIntegrator(lam_h, mu_h))

        f = self.load_vector()
        M = None
        if with_mass:
            density = mfem.ConstantCoefficient(problem.material.rho * h)
            M = assembled_matrix(space, mfem.VectorMassIntegrator(density))
        return OwnMatrices(K, M, f, self.dof_of_node)


class MfemAdapter(FrameworkMatrices, Adapter):
    """PyMFEM assembly; scipy SuperLU on MFEM's K, or MFEM's CG + Gauss-Seidel."""

    name = "mfem"
    direct_solvers = ("superlu-scipy",)
    iterative_solvers = ("cg+gs-mfem",)
    distributions = ("mfem", "numpy", "scipy")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        return module_available("mfem.ser", "PyMFEM")

    def solve(self, problem: Problem, options: dict) -> Solution:
        if problem.nonlinear:
            return self.solve_hyperelastic(problem, options)
        solver = self.choose_solver(options, problem.n_dofs, problem.dim)

        def solve_free(model, system, A, b, free):
            if solver == "superlu-scipy":
                u_free, info = solve_direct(A, b)
                info.name = solver
                return u_free, info
            return solve_cg_gs(A, b, float(options.get("rtol", 1e-10)),
                               int(options.get("maxiter", 20000)))

        return timed_solve(self.name, problem, lambda: MfemModel(problem),
                           lambda model: own_linear_system(problem, model.own_matrices(
                               options.get("plane"), with_mass=False)),
                           solve_free,
                           lambda: {"mfem": distribution_version("mfem"), "numpy": np.__version__,
                                    "scipy": distribution_version("scipy")})

    def solve_hyperelastic(self, problem: Problem, options: dict) -> Solution:
        """Newton on MFEM's NonlinearForm with a Python hyperelastic integrator
        (adapters.mfem_nonlinear), same load steps and stopping rule as every code
        (adapters.hyperelastic_newton)."""
        from .hyperelastic_newton import timed_hyperelastic_solve
        from .mfem_nonlinear import hyperelastic_forms

        return timed_hyperelastic_solve(
            self.name, problem, options, lambda: MfemModel(problem),
            lambda model: (model.load_vector(), model.dof_of_node),
            lambda model, law: hyperelastic_forms(problem, model.space, law.law, law.lam,
                                                  law.mu, law.h, as_scipy),
            lambda: {"mfem": distribution_version("mfem"), "numpy": np.__version__,
                     "scipy": distribution_version("scipy")})

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        return MfemModel(problem).own_matrices(None, with_mass)
