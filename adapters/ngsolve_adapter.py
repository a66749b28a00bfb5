"""NGSolve adapter: the Problem's mesh as a netgen Mesh, P1 VectorH1, NGSolve's own solvers.

The mesh is built from the Problem's arrays (netgen vertex i = Problem node i, checked);
VectorH1 groups its dofs by component (dof of node i, component c = c·n_nodes + i, checked
through ``GetDofNrs``). Only the boundary groups that a load or a Dirichlet condition
names become boundary regions (under generated names: NGSolve reads region names as
regular expressions); a facet in two groups is added once per group. Dirichlet components
are the space's ``dirichletx/y/z`` regions, checked against the Problem's constrained dofs.
Loads are P1 GridFunctions; NGSolve integrates a linear form at twice the test
functions' order, 2, exact for P1×P1. Direct: NGSolve's
sparse Cholesky; iterative: NGSolve's CG with its Jacobi ("local") preconditioner — its
"h1amg" rejects VectorH1 elasticity ("CalcLU: matrix singular") and at order 1 "bddc"
is a direct solve in disguise, so neither is offered as an iterative solver. The
dynamics' mass is the BilinearForm ρh u·v dx. The hyperelastic laws: NGSolve's symbolic
energy (adapters/ngsolve_nonlinear.py) under the shared Newton loop.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem, nodal_field
from femcheck.contracts.solution import Solution, SolverInfo

from .assembled_system import (
    LinearSystem,
    check_node_coordinates,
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
from .node_major import FrameworkMatrices, OwnMatrices

#: restarts of CG when its (preconditioned-norm) stop left the true residual above rtol
CG_RESTARTS = 5


def region_names(problem: Problem) -> dict[str, str]:
    """Problem boundary group -> NGSolve region name, for the groups loads or conditions use."""
    used = sorted({t.boundary for t in problem.tractions} | {d.boundary for d in problem.dirichlet})
    return {group: f"group{i}" for i, group in enumerate(used)}


def netgen_mesh(problem: Problem, regions: dict[str, str]):
    """The ngsolve.Mesh of the Problem's points and cells, with the named boundary regions.

    The only version-specific calls of this adapter (netgen's numpy mesh interface).
    """
    import netgen.meshing as meshing
    import ngsolve

    dim, points = problem.dim, problem.mesh.points
    padded = np.zeros((len(points), 3))
    padded[:, :dim] = points
    mesh = meshing.Mesh(dim=dim)
    mesh.AddPoints(padded)
    domain = mesh.AddRegion("domain", dim=dim)
    cells = np.ascontiguousarray(problem.mesh.cells, np.int32)
    mesh.AddElements(dim=dim, index=domain, data=cells, base=0)
    for group, region in regions.items():
        index = mesh.AddRegion(region, dim=dim - 1)
        facets = np.ascontiguousarray(problem.mesh.boundaries[group], np.int32)
        mesh.AddElements(dim=dim - 1, index=index, data=facets, base=0)
    return ngsolve.Mesh(mesh)


def vector_space(problem: Problem, mesh, regions: dict[str, str]):
    """VectorH1 order 1 with each component's Dirichlet regions."""
    import ngsolve

    per_component = {c: [] for c in range(problem.dim)}
    for bc in problem.dirichlet:
        for c in bc.components:
            per_component[c].append(regions[bc.boundary])
    flags = {f"dirichlet{'xyz'[c]}": "|".join(names) for c, names in per_component.items() if names}
    return ngsolve.VectorH1(mesh, order=1, **flags)


def dof_map(problem: Problem, mesh, space) -> np.ndarray:
    """(n_nodes, dim) dof of node i, component c, after checking vertices and dof numbers."""
    import ngsolve

    check_node_coordinates(np.array([v.point for v in mesh.vertices]), problem, "ngsolve")
    n, dim = problem.mesh.n_nodes, problem.dim
    dof_of_node = np.arange(n)[:, None] + n * np.arange(dim)[None, :]
    if space.ndof != n * dim:
        raise ValueError(f"ngsolve: VectorH1 has {space.ndof} dofs, expected {n * dim}")
    for node in range(n):
        dofs = tuple(space.GetDofNrs(ngsolve.NodeId(ngsolve.VERTEX, node)))
        if dofs != tuple(dof_of_node[node]):
            raise ValueError(f"ngsolve: node {node} has dofs {dofs}, "
                             f"expected {tuple(dof_of_node[node])}")
    return dof_of_node


def check_free_dofs(space, constrained: np.ndarray) -> None:
    """NGSolve's Dirichlet dofs (from the regions) must be exactly the Problem's
    (``constrained``, sorted)."""
    free = np.array(list(space.FreeDofs()), dtype=bool)
    own = np.flatnonzero(~free)
    if not np.array_equal(own, constrained):
        differing = np.setxor1d(own, constrained)
        raise ValueError(f"ngsolve: Dirichlet dofs differ from the Problem's, "
                         f"first at dof {differing[0]}")


def p1_field(space, values: np.ndarray, problem: Problem, dof_of_node: np.ndarray):
    """A GridFunction holding the nodal field ``values`` (constant or (n_nodes, dim))."""
    import ngsolve

    field = ngsolve.GridFunction(space)
    vector = np.zeros(space.ndof)
    vector[dof_of_node] = nodal_field(values, problem.mesh.n_nodes, problem.dim)
    field.vec.FV().NumPy()[:] = vector
    return field


class NgsolveAdapter(FrameworkMatrices, Adapter):
    """NGSolve 6.2 with its sparse Cholesky or CG + Jacobi."""

    name = "ngsolve"
    direct_solvers = ("ngsolve-sparsecholesky",)
    iterative_solvers = ("ngsolve-cg+jacobi",)
    distributions = ("ngsolve", "netgen-mesher", "numpy", "scipy")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        return module_available("ngsolve", "NGSolve")

    def solve(self, problem: Problem, options: dict) -> Solution:
        import ngsolve

        ngsolve.SetNumThreads(1)  # serial, like the other adapters: timings compare side by side

        def build():
            regions = region_names(problem)
            mesh = netgen_mesh(problem, regions)
            space = vector_space(problem, mesh, regions)
            return regions, mesh, space, dof_map(problem, mesh, space)

        if problem.nonlinear:
            return self.solve_hyperelastic(problem, options, build)
        solver = self.choose_solver(options, problem.n_dofs, problem.dim)
        form = preconditioner = None  # NGSolve's own K and Jacobi, which its solvers take

        def assemble(model) -> LinearSystem:
            nonlocal form, preconditioner
            regions, mesh, space, dof_of_node = model
            form, f = self.assemble(problem, mesh, space, regions, dof_of_node,
                                    options.get("plane"))
            if solver in self.iterative_solvers:
                preconditioner = ngsolve.Preconditioner(form, "local")
            form.Assemble()
            system = linear_system(problem, sp.csr_matrix(form.mat.CSR()), f, dof_of_node)
            check_free_dofs(space, system.constrained)
            return system

        def solve_free(model, system, A, b, free):
            # Solve K du = f − K g for the correction du, zero on the Dirichlet dofs.
            rhs = form.mat.CreateColVector()
            rhs.FV().NumPy()[:] = system.f - system.K @ system.prescribed
            correction = form.mat.CreateColVector()
            if preconditioner is None:
                inverse = form.mat.Inverse(model[2].FreeDofs(), inverse="sparsecholesky")
                correction.data = inverse * rhs
                du = correction.FV().NumPy().copy()
                info = SolverInfo(name=solver, residual=relative_residual(A, b, du[free]))
            else:
                du, info = self.cg(form, preconditioner, rhs, correction, A, b, free,
                                   float(options.get("rtol", 1e-10)),
                                   int(options.get("maxiter", 20000)))
            return du[free], info

        return timed_solve(self.name, problem, build, assemble, solve_free,
                           lambda: {"ngsolve": ngsolve.__version__,
                                    **{d: distribution_version(d) for d in ("numpy", "scipy")}})

    def solve_hyperelastic(self, problem: Problem, options: dict, build) -> Solution:
        """Newton on NGSolve's symbolic energy (adapters.ngsolve_nonlinear), same load
        steps and stopping rule as every code (adapters.hyperelastic_newton); ``build()``
        the linear path's (regions, mesh, space, dof_of_node)."""
        import ngsolve

        from .hyperelastic_newton import timed_hyperelastic_solve
        from .ngsolve_nonlinear import hyperelastic_forms

        def loads(model):
            regions, mesh, space, dof_of_node = model
            return self.assemble(problem, mesh, space, regions, dof_of_node, None)[1], dof_of_node

        return timed_hyperelastic_solve(
            self.name, problem, options, build, loads,
            lambda model, law: hyperelastic_forms(problem, model[2], law.law, law.lam, law.mu,
                                                  law.h),
            lambda: {"ngsolve": ngsolve.__version__,
                     **{d: distribution_version(d) for d in ("numpy", "scipy")}},
            check=lambda model, system: check_free_dofs(model[2], system.constrained))

    def assemble(self, problem: Problem, mesh, space, regions: dict[str, str],
                 dof_of_node: np.ndarray, plane: str | None):
        """(BilinearForm, not yet assembled, and f): elasticity form and loads with NGSolve."""
        import ngsolve
        from ngsolve import Grad, InnerProduct, Sym, div, ds, dx

        lam, mu = lame_parameters(problem.material, problem.dim, plane)
        h = thickness(problem.material, problem.dim)
        u, v = space.TnT()

        def strain(w):
            return Sym(Grad(w))

        form = ngsolve.BilinearForm(space, symmetric=False)  # full storage: K leaves as CSR
        form += h * (2 * mu * InnerProduct(strain(u), strain(v)) + lam * div(u) * div(v)) * dx

        loads = ngsolve.LinearForm(space)
        for body in problem.body_forces:
            g = p1_field(space, body.values, problem, dof_of_node)
            loads += h * InnerProduct(g, v) * dx
        for traction in problem.tractions:
            t = p1_field(space, traction.values, problem, dof_of_node)
            loads += h * InnerProduct(t, v) * ds(regions[traction.boundary])
        loads.Assemble()
        f = loads.vec.FV().NumPy().copy()
        for point in problem.point_loads:
            f[dof_of_node[point.node]] += np.asarray(point.force, dtype=float)
        return form, f

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        """K and f of ``assemble``, M = ∫ρh u·v as an NGSolve BilinearForm (integrated at
        order 2, exact for P1 × P1), in NGSolve's dofs."""
        import ngsolve
        from ngsolve import InnerProduct, dx

        ngsolve.SetNumThreads(1)
        regions = region_names(problem)
        mesh = netgen_mesh(problem, regions)
        space = vector_space(problem, mesh, regions)
        dof_of_node = dof_map(problem, mesh, space)
        form, f = self.assemble(problem, mesh, space, regions, dof_of_node, None)
        form.Assemble()
        M = None
        if with_mass:
            u, v = space.TnT()
            h = thickness(problem.material, problem.dim)
            mass = ngsolve.BilinearForm(space, symmetric=False)
            mass += problem.material.rho * h * InnerProduct(u, v) * dx
            mass.Assemble()
            M = sp.csr_matrix(mass.mat.CSR()).copy()  # NGSolve owns the arrays CSR() exposes
        return OwnMatrices(sp.csr_matrix(form.mat.CSR()).copy(), M, f, dof_of_node)

    @staticmethod
    def cg(form, preconditioner, rhs, correction, A, b, free, rtol: float, maxiter: int):
        """NGSolve's CG until the true residual ‖b − K_ff u_f‖/‖b‖ is below rtol.

        NGSolve's CG stops on the preconditioned residual norm, which can sit below rtol
        while the Euclidean one does not: it is restarted from its result with a tolerance
        scaled by the remaining residual, at most CG_RESTARTS times.
        """
        from ngsolve.krylovspace import CGSolver

        iterations, call_tol, residual = 0, rtol, np.inf
        for attempt in range(CG_RESTARTS):
            cg = CGSolver(form.mat, preconditioner.mat, tol=call_tol, maxiter=maxiter,
                          printrates=False)
            cg.Solve(rhs=rhs, sol=correction, initialize=attempt == 0)
            iterations += cg.iterations
            du = correction.FV().NumPy().copy()
            residual = relative_residual(A, b, du[free])
            if residual <= rtol:
                break
            call_tol = min(0.5 * rtol / residual, 0.5)
        return du, SolverInfo(name="ngsolve-cg+jacobi", iterations=iterations, residual=residual,
                              converged=bool(residual <= rtol), rtol=rtol)
