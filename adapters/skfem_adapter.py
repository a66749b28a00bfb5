"""scikit-fem adapter: the Problem's mesh as MeshTri/MeshTet, P1 vector elements.

The mesh is built from the Problem's arrays as they are: scikit-fem keeps the node order
(it only sorts each cell's vertex list), so node i of the Problem is node i here and the
vector dofs of node i are ``basis.nodal_dofs[:, i]``. Loads are P1 fields integrated
exactly (quadrature order 2 for the P1×P1 products); Dirichlet values are imposed by
``condense`` with the prescribed values in x.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femcheck.contracts.dynamic_system import DynamicSystem, damping_constants
from femcheck.contracts.problem import Problem, nodal_field
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.solution import Solution, SolverInfo

from .assembled_system import LinearSystem, relative_residual, timed_solve
from .base import HYPERELASTIC_LAWS, LINEAR_ELASTICITY, Adapter, library_versions, module_available
from .lame import lame_parameters, thickness
from .mesh_maps import locate_facets
from .node_major import constrained_in_node_major, in_node_major, row_sum_lumping, viscous_problem

#: P1 × P1 products (load fields times test functions) are degree 2: order 2 is exact.
LOAD_QUADRATURE_ORDER = 2


def skfem_mesh(problem: Problem):
    """MeshTri or MeshTet of the Problem's points and cells (same node numbering)."""
    import skfem

    mesh_type = {2: skfem.MeshTri, 3: skfem.MeshTet}[problem.dim]
    return mesh_type(
        np.ascontiguousarray(problem.mesh.points.T, dtype=float),
        np.ascontiguousarray(problem.mesh.cells.T, dtype=np.int64),
    )


def vector_element(dim: int):
    import skfem

    scalar = {2: skfem.ElementTriP1, 3: skfem.ElementTetP1}[dim]()
    return skfem.ElementVector(scalar)


def load_form(h: float):
    """∫ g·v h over a cell or facet basis, g the interpolated P1 load field ``w['g']``."""
    from skfem import LinearForm
    from skfem.helpers import dot

    @LinearForm
    def load(v, w):
        return h * dot(w["g"], v)

    return load


def assemble(problem: Problem, plane: str | None = None, mesh=None) -> LinearSystem:
    """Assemble the stiffness, the load vector and the Dirichlet data with scikit-fem.

    ``plane`` overrides the material's 2D mode (for the negative test only); ``mesh`` is
    the skfem mesh of ``problem`` when the caller already built it.
    """
    import skfem
    from skfem.models.elasticity import linear_elasticity

    dim, n_nodes = problem.dim, problem.mesh.n_nodes
    mesh = skfem_mesh(problem) if mesh is None else mesh
    element = vector_element(dim)
    basis = skfem.Basis(mesh, element, intorder=LOAD_QUADRATURE_ORDER)
    dof_of_node = basis.nodal_dofs.T  # (n_nodes, dim)
    lam, mu = lame_parameters(problem.material, dim, plane)
    h = thickness(problem.material, dim)

    K = (h * skfem.asm(linear_elasticity(lam, mu), basis)).tocsr()
    f = np.zeros(basis.N)
    load = load_form(h)

    def as_dofs(values: np.ndarray) -> np.ndarray:
        vector = np.zeros(basis.N)
        vector[dof_of_node] = nodal_field(values, n_nodes, dim)
        return vector

    if problem.body_forces:
        body = sum(as_dofs(b.values) for b in problem.body_forces)
        f += skfem.asm(load, basis, g=basis.interpolate(body))
    for traction in problem.tractions:
        facets = locate_facets(mesh.facets.T, problem.mesh.boundaries[traction.boundary],
                               n_nodes, traction.boundary)
        facet_basis = skfem.FacetBasis(mesh, element, facets=facets, intorder=LOAD_QUADRATURE_ORDER)
        f += skfem.asm(load, facet_basis, g=facet_basis.interpolate(as_dofs(traction.values)))
    for point in problem.point_loads:
        f[dof_of_node[point.node]] += np.asarray(point.force, dtype=float)

    prescribed = np.zeros(basis.N)
    constrained = []
    for bc in problem.dirichlet:
        nodes = problem.mesh.boundary_nodes(bc.boundary)
        dofs = dof_of_node[np.ix_(nodes, bc.components)]
        if bc.values is not None:
            prescribed[dofs] = nodal_field(bc.values, n_nodes, dim)[np.ix_(nodes, bc.components)]
        constrained.append(dofs.ravel())
    constrained = np.unique(np.concatenate(constrained)) if constrained else np.zeros(0, int)
    return LinearSystem(K, f, prescribed, constrained, dof_of_node)


def solve_direct(A: sp.spmatrix, b: np.ndarray) -> tuple[np.ndarray, SolverInfo]:
    """SuperLU factorisation (scipy)."""
    x = spla.splu(A.tocsc()).solve(b)
    return x, SolverInfo(name="superlu", residual=relative_residual(A, b, x))


#: pyamg settings for elasticity (measured on cantilever3d, rtol 1e-8): a strength graph
#: without the couplings below 2 % of the diagonal keeps CG at 20-23 iterations from 1e4
#: to 1e6 dofs (pyamg's defaults: 24 growing to 41); no extra candidate relaxation.
#: Used for 3 dofs per node only (measured in 3D); 2D keeps pyamg's defaults.
AMG_SETTINGS_3D = {"strength": ("symmetric", {"theta": 0.02}), "improve_candidates": None}


def node_blocks(free: np.ndarray, dim: int) -> int:
    """``dim`` if the free dofs are whole nodes in interleaved order (so the condensed
    matrix is blocked by node, as pyamg should aggregate it), else 1."""
    if len(free) % dim:
        return 1
    rows = np.asarray(free).reshape(-1, dim)
    whole = (rows[:, 0] % dim == 0) & np.all(rows - rows[:, :1] == np.arange(dim), axis=1)
    return dim if whole.all() else 1


def solve_cg_amg(A: sp.spmatrix, b: np.ndarray, near_null: np.ndarray, rtol: float,
                 maxiter: int, blocksize: int = 1) -> tuple[np.ndarray, SolverInfo]:
    """CG preconditioned by pyamg smoothed aggregation with the rigid-body modes as B;
    ``blocksize`` dofs per node make the aggregates hold whole nodes."""
    import pyamg

    matrix = A.tobsr(blocksize=(blocksize, blocksize)) if blocksize > 1 else A.tocsr()
    settings = AMG_SETTINGS_3D if blocksize == 3 else {}
    hierarchy = pyamg.smoothed_aggregation_solver(matrix, B=near_null, symmetry="hermitian",
                                                  **settings)
    history: list[float] = []
    x = hierarchy.solve(b, tol=rtol, maxiter=maxiter, accel="cg", residuals=history)
    residual = relative_residual(A, b, x)
    return x, SolverInfo(name="cg+pyamg-sa", iterations=max(len(history) - 1, 0),
                         residual=residual, converged=bool(residual <= rtol), rtol=rtol)


class SkfemAdapter(Adapter):
    """scikit-fem with SuperLU or CG + pyamg smoothed aggregation."""

    name = "skfem"
    direct_solvers = ("superlu",)
    iterative_solvers = ("cg+pyamg-sa",)
    distributions = ("scikit-fem", "numpy", "scipy", "pyamg")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {*direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        ok, reason = module_available("skfem", "scikit-fem")
        return (ok, reason) if not ok else module_available("pyamg", "pyamg")

    def solve(self, problem: Problem, options: dict) -> Solution:
        import skfem

        if problem.nonlinear:  # Newton's method (adapters.skfem_nonlinear)
            from .skfem_nonlinear import solve_hyperelastic

            return solve_hyperelastic(problem, options, self.name, lambda: skfem_mesh(problem),
                                      vector_element(problem.dim),
                                      lambda mesh: assemble(problem, mesh=mesh))

        solver = self.choose_solver(options, problem.n_dofs, problem.dim)

        def solve_free(mesh, system, A, b, free):
            if solver == "superlu":
                return solve_direct(A, b)
            modes = rigid_body_modes(problem.mesh.points)
            # rigid_body_modes uses interleaved dofs; map them onto skfem's dof numbering.
            near_null = np.zeros((len(system.f), modes.shape[1]))
            near_null[system.dof_of_node.ravel()] = modes
            return solve_cg_amg(A, b, near_null[free], float(options.get("rtol", 1e-10)),
                                int(options.get("maxiter", 2000)),
                                blocksize=node_blocks(free, problem.dim))

        def condense(system: LinearSystem):
            A, b, _, free = skfem.condense(system.K, system.f, x=system.prescribed,
                                           D=system.constrained)
            return A, b, free

        return timed_solve(self.name, problem, lambda: skfem_mesh(problem),
                           lambda mesh: assemble(problem, plane=options.get("plane"), mesh=mesh),
                           solve_free, lambda: library_versions("skfem", "numpy", "scipy", "pyamg"),
                           condense)

    def assemble_matrices(self, problem: Problem, damping=None) -> DynamicSystem:
        """The adapter's K and f, its mass BilinearForm, C as K of (c, ν_vis), node-major."""
        damping = damping_constants(damping)
        mesh = skfem_mesh(problem)
        system = assemble(problem, mesh=mesh)
        order = system.dof_of_node.ravel()  # node-major dof k is skfem dof order[k]
        C = (None if damping is None
             else in_node_major(assemble(viscous_problem(problem, damping), mesh=mesh).K, order))
        dofs, values = constrained_in_node_major(system.constrained,
                                                 system.prescribed[system.constrained], order)
        M = in_node_major(mass_matrix(problem, mesh=mesh), order)
        return DynamicSystem(framework=self.name, dim=problem.dim, K=in_node_major(system.K, order),
                             M=M, M_lumped=row_sum_lumping(M), C=C, f=system.f[order],
                             constrained=dofs, prescribed=values)


def mass_matrix(problem: Problem, mesh=None) -> sp.csr_matrix:
    """The consistent mass ∫ ρ h u·v (skfem dof order), P1×P1 integrated exactly (order 2)."""
    import skfem
    from skfem.helpers import dot

    mesh = skfem_mesh(problem) if mesh is None else mesh
    basis = skfem.Basis(mesh, vector_element(problem.dim), intorder=LOAD_QUADRATURE_ORDER)
    density = problem.material.rho * thickness(problem.material, problem.dim)

    @skfem.BilinearForm
    def mass(u, v, w):
        return density * dot(u, v)

    return skfem.asm(mass, basis).tocsr()
