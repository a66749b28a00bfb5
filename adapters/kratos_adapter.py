"""Kratos adapter (KratosMultiphysics 10.4 + StructuralMechanicsApplication): Kratos
assembles with its block builder and solves with its own linear solvers.

Node i of the Problem is Kratos node i+1 (Kratos ids start at 1); its dofs are the
equation ids of DISPLACEMENT_X/Y(/Z), and its coordinates are checked. Elements are
SmallDisplacementElement2D3N/3D4N with Kratos' linear elastic laws (plane stress/strain by
law); INTEGRATION_ORDER makes the body force (a P1 nodal VOLUME_ACCELERATION, density 1)
exact, as LineLoad/SurfaceLoad conditions already are for P1 nodal loads (LINE_LOAD is
per length of line: the traction times the thickness). A node may lie
on two traction groups with different values while a nodal variable holds one, so each
load is assembled on its own (the others inactive) and the load vector summed. The
solve is Kratos': the builder's Dirichlet rows on K, right-hand side f − K ū, and
Skyline LU, Eigen's SparseLU, its CG + Jacobi, or AMGCL's CG (whose Kratos wrapper
reports no iteration count). Kratos' banner is captured, its log kept to warnings. The
dynamics' mass is Kratos' own (the eigensolver scheme's mass build). The hyperelastic
laws: total Lagrangian elements and ConstitutiveLaws' laws (adapters/kratos_nonlinear.py)
under the shared Newton loop.
"""

from __future__ import annotations

import functools
import json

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
from .lame import thickness
from .node_major import FrameworkMatrices, OwnMatrices
from .quiet import captured_stdout

#: Kratos' elements, load conditions and laws by dimension (version-specific names)
ELEMENT = {2: "SmallDisplacementElement2D3N", 3: "SmallDisplacementElement3D4N"}
FACET_LOAD = {2: ("LineLoadCondition2D2N", "LINE_LOAD"),
              3: ("SurfaceLoadCondition3D3N", "SURFACE_LOAD")}
POINT_LOAD = {2: "PointLoadCondition2D1N", 3: "PointLoadCondition3D1N"}
LAW = {"stress": "LinearElasticPlaneStress2DLaw", "strain": "LinearElasticPlaneStrain2DLaw",
       3: "LinearElastic3DLaw"}
COMPONENTS = ("DISPLACEMENT_X", "DISPLACEMENT_Y", "DISPLACEMENT_Z")
#: quadrature for the P1 × P1 body force. Not 2 in 3D: Kratos' 4-point tetrahedron rule
#: (GI_GAUSS_2) has its points to 8 digits (0.58541020, 0.13819660), so it integrates
#: quadratics only to ~1e-8; its 8-point rule (GI_GAUSS_3) has them to 20 digits.
INTEGRATION_ORDER = {2: 2, 3: 3}


@functools.lru_cache(maxsize=None)
def kratos():
    """(KratosMultiphysics, StructuralMechanicsApplication), imported with the banner
    captured and Kratos' log limited to warnings and errors."""
    with captured_stdout():
        import KratosMultiphysics as KM
        import KratosMultiphysics.LinearSolversApplication  # noqa: F401 (registers sparse_lu)
        import KratosMultiphysics.StructuralMechanicsApplication as SMA
    KM.Logger.GetDefaultOutput().SetSeverity(KM.Logger.Severity.WARNING)
    KM.ParallelUtilities.SetNumThreads(1)  # serial, like the other adapters: timings compare
    return KM, SMA


def model_part(model, problem: Problem, plane: str | None, element: str | None = None,
               law=None):
    """A ModelPart with the Problem's nodes (id i+1), elements and load conditions (each
    condition's load group in ``condition_groups``); every node has DISPLACEMENT_X/Y/Z dofs.
    ``element`` and ``law`` (a constitutive law object) replace the linear ones of ELEMENT
    and LAW (the hyperelastic path, adapters/kratos_nonlinear.py)."""
    KM, SMA = kratos()
    dim, mesh = problem.dim, problem.mesh
    part = model.CreateModelPart("femcheck")
    part.ProcessInfo[KM.DOMAIN_SIZE] = dim
    facet_name, facet_variable = FACET_LOAD[dim]
    for variable in (KM.DISPLACEMENT, KM.REACTION, KM.VOLUME_ACCELERATION,
                     getattr(SMA, facet_variable)):
        part.AddNodalSolutionStepVariable(variable)
    points = np.zeros((mesh.n_nodes, 3))
    points[:, :dim] = mesh.points
    for node, (x, y, z) in enumerate(points, start=1):
        part.CreateNewNode(node, x, y, z)

    material = problem.material
    properties = part.GetProperties()[1]
    properties.SetValue(KM.YOUNG_MODULUS, material.E)
    properties.SetValue(KM.POISSON_RATIO, material.nu)
    properties.SetValue(KM.DENSITY, 1.0)  # body force = ρ · VOLUME_ACCELERATION with ρ = 1
    properties.SetValue(SMA.INTEGRATION_ORDER, INTEGRATION_ORDER[dim])
    if dim == 2:
        properties.SetValue(KM.THICKNESS, material.thickness)
    if law is None:
        law = getattr(SMA, LAW[plane or material.plane if dim == 2 else 3])()
    properties.SetValue(KM.CONSTITUTIVE_LAW, law)
    for index, cell in enumerate(mesh.cells, start=1):
        part.CreateNewElement(element or ELEMENT[dim], index, [int(v) + 1 for v in cell],
                              properties)

    condition_groups = {}
    for group, facets in mesh.boundaries.items():
        for facet in facets:
            condition = part.CreateNewCondition(facet_name, len(condition_groups) + 1,
                                                [int(v) + 1 for v in facet], properties)
            condition_groups[condition.Id] = ("traction", group)
    for index, point in enumerate(problem.point_loads):
        condition = part.CreateNewCondition(POINT_LOAD[dim], len(condition_groups) + 1,
                                            [point.node + 1], properties)
        condition.SetValue(SMA.POINT_LOAD,
                           [*np.asarray(point.force, dtype=float), *[0.0] * (3 - dim)])
        condition_groups[condition.Id] = ("point", index)
    for component in COMPONENTS:
        reaction = getattr(KM, component.replace("DISPLACEMENT", "REACTION"))
        KM.VariableUtils().AddDof(getattr(KM, component), reaction, part)
    if dim == 2:  # the 2D elements have no z dof; fixing it keeps it out of the system
        for node in part.Nodes:
            node.Fix(KM.DISPLACEMENT_Z)
    return part, condition_groups


def linear_solver(name: str, rtol: float, maxiter: int, dim: int):
    """A Kratos linear solver by femcheck name (AMGCL with ``dim`` dofs per node as blocks)."""
    KM, _ = kratos()
    from KratosMultiphysics import python_linear_solver_factory

    settings = {"skyline-lu": {"solver_type": "skyline_lu_factorization"},
                "sparse-lu": {"solver_type": "sparse_lu"},
                "cg+jacobi": {"solver_type": "cg", "preconditioner_type": "diagonal",
                              "tolerance": rtol, "max_iteration": maxiter},
                "cg+amgcl": {"solver_type": "amgcl", "krylov_type": "cg", "tolerance": rtol,
                             "max_iteration": maxiter, "verbosity": 0, "block_size": dim,
                             "use_block_matrices_if_possible": True}}[name]
    return python_linear_solver_factory.ConstructSolver(KM.Parameters(json.dumps(settings)))


class KratosSystem:
    """Kratos' builder, scheme and matrices for one ModelPart."""

    def __init__(self, part, solver):
        KM, _ = kratos()
        self.part, self.scheme = part, KM.ResidualBasedIncrementalUpdateStaticScheme()
        self.builder = KM.ResidualBasedBlockBuilderAndSolver(solver)
        self.strategy = KM.ResidualBasedLinearStrategy(part, self.scheme, self.builder,
                                                       False, False, False, False)
        self.strategy.Initialize()
        self.strategy.InitializeSolutionStep()
        self.A, self.b = self.strategy.GetSystemMatrix(), self.strategy.GetSystemVector()

    def build(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """(K, f − K u) at the nodes' current displacements, as scipy/numpy copies."""
        KM, _ = kratos()
        space = KM.UblasSparseSpace()
        space.SetToZeroMatrix(self.A)
        space.SetToZeroVector(self.b)
        self.builder.Build(self.scheme, self.part, self.A, self.b)
        from KratosMultiphysics.scipy_conversion_tools import to_csr

        return to_csr(self.A).copy(), np.array(self.b)

    def mass(self) -> sp.csr_matrix:
        """Kratos' own global mass matrix: the builder with StructuralMechanics' eigensolver
        scheme at BUILD_LEVEL 1 (mass), with the properties' DENSITY."""
        KM, SMA = kratos()
        from KratosMultiphysics.scipy_conversion_tools import to_csr

        space = KM.UblasSparseSpace()
        space.SetToZeroMatrix(self.A)
        space.SetToZeroVector(self.b)
        self.part.ProcessInfo[SMA.BUILD_LEVEL] = 1
        self.builder.Build(SMA.EigensolverDynamicScheme(), self.part, self.A, self.b)
        return to_csr(self.A).copy()

    def solve(self, rhs: np.ndarray, solver) -> np.ndarray:
        """Solve Kratos' system (K with its Dirichlet rows applied) for ``rhs``."""
        KM, _ = kratos()
        self.build()
        # the start vector zeroed: KM.Vector(n) is uninitialised memory, which Kratos' CG
        # took as its initial guess (a solve then failed or passed by chance)
        b, dx = KM.Vector(np.asarray(rhs, dtype=float)), KM.Vector(np.zeros(len(rhs)))
        self.builder.ApplyDirichletConditions(self.scheme, self.part, self.A, dx, b)
        solver.Solve(self.A, dx, b)
        return np.array(dx)


def dof_map(part, problem: Problem) -> np.ndarray:
    """(n_nodes, dim) Kratos equation ids, after checking node i+1 is at node i's point."""
    KM, _ = kratos()
    dim, nodes = problem.dim, [part.GetNode(i + 1) for i in range(problem.mesh.n_nodes)]
    coordinates = np.array([[node.X0, node.Y0, node.Z0] for node in nodes])[:, :dim]
    check_node_coordinates(coordinates, problem, "kratos")
    return np.array([[node.GetDof(getattr(KM, c)).EquationId for c in COMPONENTS[:dim]]
                     for node in nodes])


def load_vector(system: KratosSystem, problem: Problem, condition_groups: dict,
                dof_of_node: np.ndarray) -> np.ndarray:
    """f in Kratos dofs: body force, each traction and the point loads assembled apart
    (u = 0, only that load's conditions active) and summed."""
    KM, SMA = kratos()
    dim, n_nodes, part = problem.dim, problem.mesh.n_nodes, system.part
    facet_variable = getattr(SMA, FACET_LOAD[dim][1])

    def nodal(variable, values, scale: float = 1.0) -> None:
        field = np.zeros((n_nodes, 3))
        if values is not None:
            field[:, :dim] = scale * nodal_field(values, n_nodes, dim)
        for node, value in zip(part.Nodes, field):  # nodes are created in id order
            node.SetSolutionStepValue(variable, value.tolist())

    def assembled(active) -> np.ndarray:
        for condition in part.Conditions:
            condition.Set(KM.ACTIVE, active(condition_groups[condition.Id]))
        return system.build()[1]

    f = np.zeros(len(system.b))
    body_force = sum(body.values for body in problem.body_forces) if problem.body_forces else None
    nodal(KM.VOLUME_ACCELERATION, body_force)
    f += assembled(lambda load: load[0] == "point")
    nodal(KM.VOLUME_ACCELERATION, None)
    # Kratos' LINE_LOAD is a force per length of the 2D line: the traction times h
    for traction in problem.tractions:
        nodal(facet_variable, traction.values, thickness(problem.material, dim))
        f += assembled(lambda load: load == ("traction", traction.boundary))
        nodal(facet_variable, None)
    return f


#: Kratos' iterative solvers stop on the residual of their whole system (the Dirichlet
#: rows included); femcheck's rtol is on the condensed one: checked after each run, and
#: the tolerance tightened by this factor until it holds.
TIGHTEN = 0.1
MAX_RESTARTS = 4


def solve_kratos(system: KratosSystem, rhs: np.ndarray, A: sp.csr_matrix, b: np.ndarray,
                 free: np.ndarray, name: str, rtol: float, maxiter: int,
                 dim: int) -> tuple[np.ndarray, SolverInfo]:
    """Kratos' solve of the system for ``rhs``; the residual is ‖b − A x_f‖/‖b‖ on the condensed
    system (A, b). Iterative solves continue with a tighter tolerance until it is ≤ rtol."""
    direct = name in KratosAdapter.direct_solvers
    tolerance, iterations, best, best_residual = rtol, 0, np.zeros(len(rhs)), np.inf
    for _ in range(1 if direct else MAX_RESTARTS + 1):
        solver = linear_solver(name, tolerance, maxiter, dim)
        dx = system.solve(rhs, solver)
        residual = relative_residual(A, b, dx[free])
        if direct:
            return dx, SolverInfo(name=name, residual=residual)
        iterations += int(solver.GetIterationsNumber()) if name == "cg+jacobi" else 0
        if residual < best_residual:  # a restart that broke down (NaN) keeps the last good one
            best, best_residual = dx, residual
        if best_residual <= rtol:
            break
        tolerance *= TIGHTEN
    # Kratos' AMGCL wrapper keeps no iteration count (None: not reported)
    return best, SolverInfo(name=name, iterations=iterations if name == "cg+jacobi" else None,
                            residual=float(best_residual), converged=bool(best_residual <= rtol),
                            rtol=rtol)


class KratosAdapter(FrameworkMatrices, Adapter):
    """Kratos assembly and solvers: Eigen SparseLU, Skyline LU, CG + Jacobi, AMGCL CG.

    SparseLU (COLAMD ordering) is the direct default: Skyline LU keeps the band of the
    node numbering, a 23.3 s solve against 2.7-2.8 s on manufactured3d level 3 (14,739
    dofs; 24.6 s against 4.0 s with mesh and assembly), the default suite's longest solve,
    for the same solution (3.2e-14 and 2.7e-14 from the oracle's)."""

    name = "kratos"
    direct_solvers = ("sparse-lu", "skyline-lu")
    iterative_solvers = ("cg+jacobi", "cg+amgcl")
    distributions = ("KratosMultiphysics", "KratosStructuralMechanicsApplication",
                     "KratosLinearSolversApplication", "KratosConstitutiveLawsApplication",
                     "numpy", "scipy")
    linear_capabilities = LINEAR_ELASTICITY | {*direct_solvers, *iterative_solvers}

    @property
    def capabilities(self) -> frozenset[str]:
        """The hyperelastic laws only with ConstitutiveLawsApplication installed (a
        distribution of its own: without it the cases skip, they do not fail)."""
        if distribution_version("KratosConstitutiveLawsApplication") == "not installed":
            return self.linear_capabilities
        return self.linear_capabilities | HYPERELASTIC_LAWS

    def available(self) -> tuple[bool, str]:
        return module_available("KratosMultiphysics.StructuralMechanicsApplication", "Kratos")

    def solve(self, problem: Problem, options: dict) -> Solution:
        KM, _ = kratos()
        if problem.nonlinear:
            return self.solve_hyperelastic(problem, options)
        rtol, maxiter = float(options.get("rtol", 1e-10)), int(options.get("maxiter", 20000))
        solver_name = self.choose_solver(options, problem.n_dofs, problem.dim)
        kratos_model = KM.Model()  # owns the model part: kept alive through the solve

        def build():
            part, condition_groups = model_part(kratos_model, problem, options.get("plane"))
            system = KratosSystem(part, linear_solver("skyline-lu", rtol, maxiter, problem.dim))
            return part, condition_groups, system, dof_map(part, problem)

        def assemble(model) -> LinearSystem:
            part, condition_groups, system, dof_of_node = model
            f = load_vector(system, problem, condition_groups, dof_of_node)
            K, _ = system.build()
            linear = linear_system(problem, K, f, dof_of_node)
            for (node, component), fixed in np.ndenumerate(np.isin(dof_of_node,
                                                                   linear.constrained)):
                if fixed:
                    part.GetNode(node + 1).Fix(getattr(KM, COMPONENTS[component]))
            return linear

        def solve_free(model, linear, A, b, free):
            dx, info = solve_kratos(model[2], linear.f - linear.K @ linear.prescribed, A, b, free,
                                    solver_name, rtol, maxiter, problem.dim)
            return dx[free], info

        return timed_solve(self.name, problem, build, assemble, solve_free,
                           lambda: {name: distribution_version(name)
                                    for name in self.distributions})

    def solve_hyperelastic(self, problem: Problem, options: dict) -> Solution:
        """Newton on Kratos' total Lagrangian elements and hyperelastic laws
        (adapters.kratos_nonlinear), same load steps and stopping rule as every code
        (adapters.hyperelastic_newton)."""
        from .hyperelastic_newton import chosen_law, timed_hyperelastic_solve
        from .kratos_nonlinear import TOTAL_LAGRANGIAN, hyperelastic_forms, hyperelastic_law

        KM, _ = kratos()
        dim = problem.dim
        model = KM.Model()  # owns the model part: kept alive through the solve

        def build():
            part, condition_groups = model_part(model, problem, None, TOTAL_LAGRANGIAN[dim],
                                                hyperelastic_law(chosen_law(problem, options),
                                                                 dim))
            system = KratosSystem(part, linear_solver("skyline-lu", 1e-10, 1, dim))
            return condition_groups, system, dof_map(part, problem)

        def loads(parts):
            condition_groups, system, dof_of_node = parts
            return load_vector(system, problem, condition_groups, dof_of_node), dof_of_node

        return timed_hyperelastic_solve(
            self.name, problem, options, build, loads,
            lambda parts, law: hyperelastic_forms(problem, parts[1], parts[2], law.law,
                                                  law.lam, law.mu, law.h),
            lambda: {name: distribution_version(name) for name in self.distributions})

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        """K and f as ``solve`` builds them; M = ρ × Kratos' mass with DENSITY 1 (the density
        its body force is set up with: ρ is constant), in Kratos' equation ids."""
        KM, _ = kratos()
        model = KM.Model()
        part, condition_groups = model_part(model, problem, None)
        system = KratosSystem(part, linear_solver("skyline-lu", 1e-10, 1, problem.dim))
        dof_of_node = dof_map(part, problem)
        f = load_vector(system, problem, condition_groups, dof_of_node)
        K, _ = system.build()
        M = problem.material.rho * system.mass() if with_mass else None
        return OwnMatrices(K, M, f, dof_of_node)
