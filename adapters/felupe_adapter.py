"""FElupe adapter: the Problem's mesh as a felupe Mesh, its linear-elastic SolidBody's K.

FElupe keeps the points as given (checked) and numbers the dofs of a vector Field node by
node (dof of node i, component c = dim·i + c, checked against the Field's own indices).
Plane strain is FElupe's LinearElastic on a 2D field, plane stress its
LinearElasticPlaneStress; the thickness scales K and the loads. Body forces are FElupe
integral forms of the interpolated P1 field, on a region whose rule is exact for P1×P1
(see LOAD_QUADRATURE_ORDER: FElupe's own order-2 rule for tetrahedra is not). FElupe has
no boundary regions for simplices, so tractions are the exact nodal loads of a P1 field
on each facet (facet mass matrix, hand-written here). FElupe has no linear solver of its
own (its ``solve`` calls scipy): direct is SuperLU on FElupe's K, iterative CG + pyamg
smoothed aggregation on FElupe's K, both named so. The dynamics' mass is FElupe's
SolidBody mass matrix (density ρh) on the exact region.
"""

from __future__ import annotations

import time

import numpy as np

from femcheck.contracts.problem import Problem, nodal_field
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.solution import Solution

from .assembled_system import (
    LinearSystem,
    check_node_coordinates,
    linear_system,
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
from .skfem_adapter import node_blocks, solve_cg_amg, solve_direct

#: Rules for the P1 × P1 (degree 2) load integrals, per dimension. Triangles: FElupe's
#: order 2, exact. Tetrahedra: order 5, because FElupe 11.3's order-2 rule has its points
#: cut to 8 digits (0.13819660 for (5 − √5)/20: quadratics off by 7.5e-9 relative) and
#: its order-3 rule has a point outside the tetrahedron (even ∫x is off by 60 %).
LOAD_QUADRATURE_ORDER = {2: 2, 3: 5}
CELL_TYPES = {2: "triangle", 3: "tetra"}


def felupe_mesh(problem: Problem):
    """felupe Mesh of the Problem's points and cells (same node numbering)."""
    import felupe

    return felupe.Mesh(np.array(problem.mesh.points, dtype=float),
                       np.array(problem.mesh.cells, dtype=np.int64), CELL_TYPES[problem.dim])


def region(mesh, dim: int, order: int | None = None):
    """FElupe's P1 simplex region, with its default rule or an exact one of ``order``."""
    import felupe

    kind, rule = {2: (felupe.RegionTriangle, felupe.TriangleQuadrature),
                  3: (felupe.RegionTetra, felupe.TetrahedronQuadrature)}[dim]
    return kind(mesh) if order is None else kind(mesh, quadrature=rule(order=order))


def material_law(problem: Problem, plane: str | None):
    """FElupe's linear-elastic law for the Problem's dimension and 2D mode."""
    import felupe

    E, nu = problem.material.E, problem.material.nu
    mode = plane or problem.material.plane
    if problem.dim == 2 and mode == "stress":
        return felupe.LinearElasticPlaneStress(E=E, nu=nu)
    if problem.dim == 2 and mode != "strain":
        raise ValueError(f"2D material needs plane='strain' or 'stress', got {mode!r}")
    return felupe.LinearElastic(E=E, nu=nu)  # on a 2D field: plane strain (ε_zz = 0)


def dof_map(problem: Problem, mesh, field) -> np.ndarray:
    """(n_nodes, dim) dof of node i, component c, after checking points and dof indices."""
    check_node_coordinates(mesh.points, problem, "felupe")
    n, dim = problem.mesh.n_nodes, problem.dim
    dof_of_node = np.arange(n * dim).reshape(n, dim)
    framework = np.asarray(field[0].indices.dof).reshape(n, dim)
    wrong = np.flatnonzero(np.any(framework != dof_of_node, axis=1))
    if len(wrong):
        raise ValueError(f"felupe: node {wrong[0]} has dofs {framework[wrong[0]].tolist()}, "
                         f"expected {dof_of_node[wrong[0]].tolist()}")
    return dof_of_node


def body_force_vector(problem: Problem, mesh, h: float) -> np.ndarray:
    """∫ N_i b h dx of the P1 body-force fields, integrated by FElupe at order 2."""
    import felupe

    exact = region(mesh, problem.dim, LOAD_QUADRATURE_ORDER[problem.dim])
    total = sum(nodal_field(b.values, problem.mesh.n_nodes, problem.dim)
                for b in problem.body_forces)
    load = felupe.FieldContainer([felupe.Field(exact, dim=problem.dim, values=total)])
    test = felupe.FieldContainer([felupe.Field(exact, dim=problem.dim)])
    form = felupe.IntegralForm(fun=[h * load[0].interpolate()], v=test, dV=exact.dV, grad_v=[False])
    return np.asarray(form.assemble().todense()).ravel()


def traction_vector(problem: Problem, h: float) -> np.ndarray:
    """∫_Γ N_i t h ds of the P1 traction fields, exactly: the facet mass matrix.

    On a (d−1)-simplex with d nodes, ∫ N_i N_j = |F|(1 + δ_ij)/(d(d+1)).
    """
    n, dim = problem.mesh.n_nodes, problem.dim
    f = np.zeros((n, dim))
    points = problem.mesh.points
    mass = (np.ones((dim, dim)) + np.eye(dim)) / (dim * (dim + 1))
    for traction in problem.tractions:
        t = nodal_field(traction.values, n, dim)
        facets = problem.mesh.boundaries[traction.boundary]
        edges = points[facets[:, 1:]] - points[facets[:, :1]]  # (n_facets, d−1, dim)
        measure = np.sqrt(np.linalg.det(edges @ edges.transpose(0, 2, 1)))
        measure /= 1.0 if dim == 2 else 2.0  # |segment| or |triangle| = ½|a × b|
        for i in range(dim):
            load = np.einsum("j,fjc->fc", mass[i], t[facets])  # Σ_j M_ij t_j per facet
            np.add.at(f, facets[:, i], h * measure[:, None] * load)
    return f.ravel()


def load_vector(problem: Problem, mesh, dof_of_node: np.ndarray) -> np.ndarray:
    """Tractions, body forces and point loads in FElupe's dofs, exactly (see above)."""
    h = thickness(problem.material, problem.dim)
    f = traction_vector(problem, h)
    if problem.body_forces:
        f += body_force_vector(problem, mesh, h)
    for point in problem.point_loads:
        f[dof_of_node[point.node]] += np.asarray(point.force, dtype=float)
    return f


def felupe_matrices(problem: Problem, mesh, field, dof_of_node: np.ndarray, plane: str | None,
                    with_mass: bool):
    """(K, M = ∫ρh u·v or None, f): FElupe's linear-elastic SolidBody's K and its mass matrix
    on a region whose rule is exact for P1 × P1, the loads as in ``body_force_vector`` and
    ``traction_vector``."""
    import felupe

    h = thickness(problem.material, problem.dim)
    body = felupe.SolidBody(material_law(problem, plane), field)
    K = (h * body.assemble.matrix()).tocsr()
    f = load_vector(problem, mesh, dof_of_node)
    M = None
    if with_mass:
        exact = region(mesh, problem.dim, LOAD_QUADRATURE_ORDER[problem.dim])
        fields = felupe.FieldContainer([felupe.Field(exact, dim=problem.dim)])
        massive = felupe.SolidBody(material_law(problem, plane), fields,
                                   density=problem.material.rho * h)
        M = massive.assemble.mass().tocsr()
    return K, M, f


class FelupeAdapter(FrameworkMatrices, Adapter):
    """FElupe 11 for K and the body forces; scipy SuperLU or CG + pyamg on FElupe's K."""

    name = "felupe"
    direct_solvers = ("superlu(felupe-K)",)
    iterative_solvers = ("cg+pyamg-sa(felupe-K)",)
    distributions = ("felupe", "tensortrax", "numpy", "scipy", "pyamg")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        ok, reason = module_available("felupe", "FElupe")
        return (ok, reason) if not ok else module_available("pyamg", "pyamg")

    def can_solve(self, problem: Problem) -> tuple[bool, str]:
        capable, why = super().can_solve(problem)
        if capable and problem.material.law == "stvk":  # FElupe's StVK is autodiff only
            from .felupe_nonlinear import stvk_unavailable

            missing = stvk_unavailable()
            return (False, missing) if missing else (True, "")
        return capable, why

    def solve(self, problem: Problem, options: dict) -> Solution:
        import felupe

        if problem.nonlinear:  # FElupe's Newton (adapters.felupe_nonlinear)
            from .felupe_nonlinear import solve_hyperelastic

            start = time.perf_counter()
            mesh = felupe_mesh(problem)
            mesh_time = time.perf_counter() - start
            solution = solve_hyperelastic(
                problem, options, self.name, mesh, region,
                checked_dofs=lambda field: dof_map(problem, mesh, field),
                loads=lambda dof_of_node: load_vector(problem, mesh, dof_of_node))
            solution.timings = {"mesh": mesh_time, **solution.timings}
            return solution
        solver = self.choose_solver(options, problem.n_dofs, problem.dim)

        def build():
            mesh = felupe_mesh(problem)
            field = felupe.FieldContainer([felupe.Field(region(mesh, problem.dim),
                                                        dim=problem.dim)])
            return mesh, field, dof_map(problem, mesh, field)

        def assemble(model) -> LinearSystem:
            mesh, field, dof_of_node = model
            K, _, f = felupe_matrices(problem, mesh, field, dof_of_node, options.get("plane"),
                                      False)
            return linear_system(problem, K, f, dof_of_node)

        def solve_free(model, system, A, b, free):
            if solver in self.direct_solvers:
                u_free, info = solve_direct(A, b)
            else:
                u_free, info = solve_cg_amg(A, b, rigid_body_modes(problem.mesh.points)[free],
                                            float(options.get("rtol", 1e-10)),
                                            int(options.get("maxiter", 2000)),
                                            blocksize=node_blocks(free, problem.dim))
            info.name = solver
            return u_free, info

        return timed_solve(self.name, problem, build, assemble, solve_free,
                           lambda: {d: distribution_version(d) for d in self.distributions})

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        import felupe

        mesh = felupe_mesh(problem)
        field = felupe.FieldContainer([felupe.Field(region(mesh, problem.dim), dim=problem.dim)])
        dof_of_node = dof_map(problem, mesh, field)
        return OwnMatrices(*felupe_matrices(problem, mesh, field, dof_of_node, None, with_mass),
                           dof_of_node)
