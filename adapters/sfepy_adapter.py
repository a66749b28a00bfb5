"""SfePy adapter (Debian's python3-sfepy 2021.4): SfePy assembles, its linear solvers solve.

``Mesh.from_data`` keeps the Problem's points and cells; the P1 vector field's dofs are
node by node (dof of node i, component c = dim·i + c), checked through the field's dof
coordinates and a rigid rotation that K must annihilate (a permuted dof order would not).
K is SfePy's ``dw_lin_elastic`` with (λ, μ) by ``stiffness_from_lame``, the loads the
framework's P1 mass matrices ``dw_dot`` (order 2: exact for P1 × P1) times the nodal
fields. A boundary group is a facet region of the group's vertices, checked to hold
exactly the group's facets. Solvers: SfePy's ``ls.scipy_direct`` (SuperLU here), or its
``ls.pyamg_krylov`` CG preconditioned by pyamg smoothed aggregation with the rigid-body
modes as near-null space. The dynamics' mass is ``dw_dot`` times ρh. The hyperelastic
laws: ours as SfePy total-Lagrangian terms (adapters/sfepy_nonlinear.py) under the shared
Newton loop.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.solution import Solution, SolverInfo

from .assembled_system import (
    check_node_coordinates,
    load_vector,
    relative_residual,
    timed_solve,
)
from .base import HYPERELASTIC_LAWS, LINEAR_ELASTICITY, Adapter, module_available
from .lame import lame_parameters, thickness
from .node_major import FrameworkMatrices, OwnMatrices, own_linear_system
from .skfem_adapter import AMG_SETTINGS_3D

#: P1 × P1 products (loads, mass) are degree 2: order 2 is exact.
QUADRATURE_ORDER = 2
#: SfePy's CG stops on its own residual; femcheck's rtol is checked after each run and
#: the tolerance tightened by this factor until it holds.
TIGHTEN = 0.1
MAX_RESTARTS = 4
#: a rigid rotation r: ‖K r‖ must stay at round-off of ‖K‖‖r‖ if the dof order is dim·i + c
ROTATION_ROUND_OFF = 1e-10
#: the Debian packages whose code shapes SfePy's results (its scipy is the venv's, pinned)
DEBIAN_PACKAGES = ("python3-sfepy",)


@functools.lru_cache(maxsize=None)
def sfepy():
    """The SfePy modules this adapter uses, imported once with SfePy's output silenced.

    The only version-specific calls of this adapter are made through these names.
    """
    from sfepy.base.base import output

    output.set_output(quiet=True)
    from sfepy.discrete import Equation, Equations, FieldVariable, Integral, Material
    from sfepy.discrete import Problem as SfepyProblem
    from sfepy.discrete.fem import FEDomain, Field, Mesh
    from sfepy.mechanics.matcoefs import stiffness_from_lame
    from sfepy.solvers.ls import PyAMGKrylovSolver, ScipyDirect
    from sfepy.terms import Term

    return dict(Equation=Equation, Equations=Equations, FieldVariable=FieldVariable,
                Integral=Integral, Material=Material, Problem=SfepyProblem, Field=Field,
                FEDomain=FEDomain, Mesh=Mesh, stiffness_from_lame=stiffness_from_lame,
                PyAMGKrylovSolver=PyAMGKrylovSolver, ScipyDirect=ScipyDirect, Term=Term)


class SfepyModel:
    """The Problem's mesh, its P1 vector field and the forms, assembled by SfePy."""

    def __init__(self, problem: Problem):
        s = sfepy()
        self.problem, dim = problem, problem.dim
        points, cells = problem.mesh.points, problem.mesh.cells
        mesh = s["Mesh"].from_data("femcheck", np.asarray(points, float),
                                   np.zeros(len(points), np.int32), [cells.astype(np.int32)],
                                   [np.zeros(len(cells), np.int32)], [f"{dim}_{dim + 1}"])
        self.domain = s["FEDomain"]("domain", mesh)
        self.omega = self.domain.create_region("Omega", "all")
        self.field = s["Field"].from_args("displacement", np.float64, "vector", self.omega,
                                          approx_order=1)
        self.u = s["FieldVariable"]("u", "unknown", self.field)
        self.v = s["FieldVariable"]("v", "test", self.field, primary_var_name="u")
        self.integral = s["Integral"]("i", order=QUADRATURE_ORDER)
        self.dof_of_node = dof_map(self.field, problem)
        self._regions: dict[str, object] = {}

    def assemble(self, term: str, region, **materials) -> sp.csr_matrix:
        """The matrix of one SfePy term over ``region``, all dofs (no conditions applied)."""
        s = sfepy()
        equations = s["Equations"]([s["Equation"]("form", s["Term"].new(
            term, self.integral, region, u=self.u, v=self.v, **materials))])
        sfepy_problem = s["Problem"]("femcheck", equations=equations, active_only=False)
        sfepy_problem.time_update()
        sfepy_problem.update_materials()
        graph = equations.create_matrix_graph(any_dof_conn=True, active_only=False,
                                              verbose=False)
        return sp.csr_matrix(equations.evaluate(mode="weak", dw_mode="matrix", asm_obj=graph))

    def stiffness(self, plane: str | None = None) -> sp.csr_matrix:
        """K = h ∫ ε(v) : D ε(u), D from SfePy's stiffness_from_lame."""
        problem = self.problem
        lam, mu = lame_parameters(problem.material, problem.dim, plane)
        h = thickness(problem.material, problem.dim)
        D = sfepy()["stiffness_from_lame"](problem.dim, h * lam, h * mu)
        material = sfepy()["Material"]("m", D=D)
        K = self.assemble("dw_lin_elastic(m.D, v, u)", self.omega, m=material)
        check_dof_order(K, problem)
        return K

    def mass(self, group: str | None = None) -> sp.csr_matrix:
        """∫ u·v over the cells (``group`` None) or over the group's facets (no factor)."""
        return self.assemble("dw_dot(v, u)", self.omega if group is None else self.region(group))

    def own_matrices(self, plane: str | None, with_mass: bool) -> OwnMatrices:
        """K, M = ρh ∫u·v and f (P1 loads through SfePy's mass matrices), SfePy's dofs."""
        problem = self.problem
        h = thickness(problem.material, problem.dim)
        M = problem.material.rho * h * self.mass() if with_mass else None
        return OwnMatrices(self.stiffness(plane), M, self.loads(), self.dof_of_node)

    def loads(self) -> np.ndarray:
        """f: the P1 loads through SfePy's mass matrices (times h), SfePy's dofs."""
        problem = self.problem
        h = thickness(problem.material, problem.dim)
        return load_vector(problem, self.dof_of_node, problem.n_dofs,
                           lambda: h * self.mass(), lambda group: h * self.mass(group))

    def region(self, group: str):
        """The facet region of boundary group ``group``, checked to be exactly its facets."""
        if group not in self._regions:
            facets = self.problem.mesh.boundaries[group]
            vertices = ", ".join(str(int(v)) for v in np.unique(facets))
            region = self.domain.create_region(f"G{len(self._regions)}", f"vertex {vertices}",
                                               kind="facet")
            check_region_facets(self.domain, region, facets, group, self.problem.dim)
            self._regions[group] = region
        return self._regions[group]


def dof_map(field, problem: Problem) -> np.ndarray:
    """(n_nodes, dim) dof of node i, component c (dim·i + c), after checking that the field's
    node i is at the Problem's node i (the order of the components: ``check_dof_order``)."""
    if field.n_components != problem.dim or field.n_nod != problem.mesh.n_nodes:
        raise ValueError(f"sfepy: the field has {field.n_nod} nodes of {field.n_components} "
                         f"components, the Problem {problem.mesh.n_nodes} of {problem.dim}")
    check_node_coordinates(field.get_coor(), problem, "sfepy")
    return np.arange(problem.n_dofs).reshape(-1, problem.dim)


def check_region_facets(domain, region, facets: np.ndarray, group: str, dim: int) -> None:
    """A facet region selected by vertices may hold facets that are not the group's (an
    interior facet whose vertices all lie on the group): refuse it rather than load them."""
    cmesh = domain.cmesh
    cmesh.setup_connectivity(dim - 1, 0)
    connectivity = cmesh.get_conn(dim - 1, 0)
    found = np.array([np.sort(connectivity.indices[connectivity.offsets[f]:
                                                   connectivity.offsets[f + 1]])
                      for f in region.facets]).reshape(-1, dim)
    expected = np.sort(np.asarray(facets), axis=1)
    if not np.array_equal(np.unique(found, axis=0), np.unique(expected, axis=0)):
        raise ValueError(f"sfepy: the facet region of boundary group {group!r} holds "
                         f"{len(found)} facets, the group {len(expected)}")


def check_dof_order(K: sp.spmatrix, problem: Problem) -> None:
    """K annihilates the rigid motions only if its dofs are node-major (dim·i + c) in the
    Problem's node order: a rotation catches a swapped node or component."""
    modes = rigid_body_modes(problem.mesh.points)
    scale = abs(K).max() * np.abs(modes).max(axis=0)
    if np.any(np.abs(K @ modes).max(axis=0) > ROTATION_ROUND_OFF * len(modes) * scale):
        raise ValueError("sfepy: K does not annihilate the rigid motions in node-major "
                         "order: the field's dofs are not the Problem's nodes")


class SfepyAdapter(FrameworkMatrices, Adapter):
    """SfePy 2021.4 assembly with its scipy direct solver or pyamg CG + smoothed aggregation."""

    name = "sfepy"
    direct_solvers = ("sfepy-scipy-direct",)
    iterative_solvers = ("sfepy-pyamg-cg+sa",)
    distributions = ("numpy", "scipy", "pyamg")
    debian_packages = DEBIAN_PACKAGES  # python3-sfepy has no pip metadata
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        return module_available("sfepy.discrete.fem", "SfePy (Debian python3-sfepy)")

    def solve(self, problem: Problem, options: dict) -> Solution:
        if problem.nonlinear:
            return self.solve_hyperelastic(problem, options)
        solver = self.choose_solver(options, problem.n_dofs, problem.dim)

        def solve_free(model, system, A, b, free):
            if solver in self.direct_solvers:
                u_free = np.asarray(sfepy()["ScipyDirect"]({}, method="superlu")(b, mtx=A.tocsc()))
                return u_free, SolverInfo(name=solver, residual=relative_residual(A, b, u_free))
            near_null = rigid_body_modes(problem.mesh.points)[free]
            return solve_pyamg_cg(A, b, near_null, problem.dim, float(options.get("rtol", 1e-10)),
                                  int(options.get("maxiter", 2000)))

        return timed_solve(self.name, problem, lambda: SfepyModel(problem),
                           lambda model: own_linear_system(problem, model.own_matrices(
                               options.get("plane"), with_mass=False)),
                           solve_free, self.framework_versions)

    def solve_hyperelastic(self, problem: Problem, options: dict) -> Solution:
        """Newton on our laws as SfePy TL terms (adapters.sfepy_nonlinear), same load
        steps and stopping rule as every code (adapters.hyperelastic_newton)."""
        from .hyperelastic_newton import timed_hyperelastic_solve
        from .sfepy_nonlinear import hyperelastic_forms

        return timed_hyperelastic_solve(
            self.name, problem, options, lambda: SfepyModel(problem),
            lambda model: (model.loads(), model.dof_of_node),
            lambda model, law: hyperelastic_forms(model, sfepy(), law.law, law.lam, law.mu,
                                                  law.h),
            self.framework_versions, solver_name="newton+superlu(sfepy-tl)")

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        return SfepyModel(problem).own_matrices(None, with_mass)


def solve_pyamg_cg(A: sp.csr_matrix, b: np.ndarray, near_null: np.ndarray, dim: int,
                   rtol: float, maxiter: int) -> tuple[np.ndarray, SolverInfo]:
    """SfePy's ls.pyamg_krylov CG, preconditioned by pyamg smoothed aggregation with the
    rigid-body modes, restarted with a tighter tolerance until ‖b − Ax‖ ≤ rtol‖b‖."""
    import pyamg

    settings = AMG_SETTINGS_3D if dim == 3 else {}
    hierarchy = pyamg.smoothed_aggregation_solver(A, B=near_null, symmetry="hermitian",
                                                  **settings)
    preconditioner = hierarchy.aspreconditioner(cycle="V")
    x, iterations, tolerance, residual = np.zeros(len(b)), 0, rtol, np.inf
    for _ in range(MAX_RESTARTS + 1):
        cg = sfepy()["PyAMGKrylovSolver"]({"method": "cg", "eps_r": tolerance, "i_max": maxiter,
                                           "setup_precond": lambda mtx, context: preconditioner})
        status: dict = {}
        x = np.asarray(cg(b, x0=x, mtx=A, status=status))
        iterations += int(status["n_iter"])
        residual = relative_residual(A, b, x)
        if residual <= rtol:
            break
        tolerance *= TIGHTEN
    return x, SolverInfo(name="sfepy-pyamg-cg+sa", iterations=iterations, residual=residual,
                         converged=bool(residual <= rtol), rtol=rtol)
