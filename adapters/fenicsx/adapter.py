"""The FEniCSx adapter: the Problem as a dolfinx mesh, UFL forms, PETSc KSP, any MPI size.

The mesh reaches dolfinx one of two ways (``Solution.extra["mesh"]`` says which):

- "arrays" (every case): rank 0 hands the Problem's arrays to dolfinx, which partitions
  and renumbers them; every rank also holds the Problem itself (rebuilt
  deterministically), so each maps its local dofs back to input nodes through
  ``geometry.input_global_indices`` and finds boundary groups by their node indices.
- "native" (a Problem whose mesh carries a ``BoxRecipe``: the unperturbed cantilever3d):
  every rank calls dolfinx's ``create_box`` with the recipe's box and divisions, which
  gives the identical nodes and tets (its split is the recipe's "kuhn"); boundary groups
  are the recipe's side planes (``locate_entities_boundary``) and each dof block is mapped
  to its Problem node by rounding its coordinates to the grid, then checked against the
  Problem's coordinates. Option "native_mesh": True, False or "auto" (native from
  NATIVE_MESH_MIN_DOFS dofs when the Problem allows it).

Either way the cells are split among the ranks in slabs across the mesh's longest axis
(fenicsx/partition.py; option "partitioner": "slabs" or "scotch", dolfinx's PT-SCOTCH),
without ghost cells. The displacement and reactions are gathered to rank 0 in the
Problem's node order.
Solvers: MUMPS (PETSc LU if MUMPS is missing) or CG + GAMG with the rigid-body
near-null space and the GAMG_OPTIONS below; "auto" picks by size (Adapter.choose_solver).
"""

from __future__ import annotations

import time

import numpy as np

from femcheck.contracts.problem import Problem, nodal_field
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.solution import Solution, SolverInfo, peak_memory_mb

from ..base import HYPERELASTIC_LAWS, LINEAR_ELASTICITY, Adapter, module_available
from ..lame import lame_parameters, thickness
from ..mesh_maps import locate_facets
from .gather import in_input_order

#: "native_mesh": "auto" builds a recipe mesh natively from this many dofs (below it the
#: array path, which every case takes, is as fast)
NATIVE_MESH_MIN_DOFS = 100_000

#: GAMG settings (PETSc options under the KSP's prefix), measured on cantilever3d with the
#: near-null space, rtol 1e-8, 2 ranks: the Galerkin products of the setup dominate (14 of
#: the 18 s at 1e6 dofs with PETSc's defaults); squaring the graph on two levels instead of
#: one coarsens faster (setup 13.6 s) and dropping edges below 1 % of the diagonal keeps CG
#: at 33-35 iterations from 1e4 to 1e6 dofs (solve 21.5 s in all, against 25.7 s).
#: PETSc ≥ 3.19 calls the squaring "aggressive coarsening". Option "petsc_options" adds or
#: overrides entries.
GAMG_OPTIONS = {"pc_gamg_square_graph": 2, "pc_gamg_threshold": 0.01}
KSP_PREFIX = "femcheck_"


class FenicsxAdapter(Adapter):
    """dolfinx with MUMPS (or PETSc LU) or CG + GAMG with the rigid-body near-null space."""

    name = "fenicsx"
    direct_solvers = ("mumps", "petsc-lu")
    iterative_solvers = ("cg+gamg",)
    # petsc4py's version follows the PETSc it was built against
    distributions = ("fenics-dolfinx", "fenics-basix", "fenics-ffcx", "fenics-ufl", "petsc4py",
                     "mpi4py", "numpy")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {"mpi", *direct_solvers,
                                                          *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        for module in ("dolfinx", "petsc4py", "mpi4py"):
            ok, reason = module_available(module, module)
            if not ok:
                return ok, reason
        return True, ""

    def solve(self, problem: Problem, options: dict, comm=None) -> Solution:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD if comm is None else comm
        run = FenicsxRun(problem, options, comm, self)
        if problem.nonlinear:  # Newton's method at each load step (fenicsx/nonlinear.py)
            from .nonlinear import FenicsxHyperelasticRun

            return FenicsxHyperelasticRun(run).solution()
        return run.solution()


class FenicsxRun:
    """One solve, phase by phase (mesh, assembly, solve, postprocess), on every rank."""

    def __init__(self, problem: Problem, options: dict, comm, adapter: FenicsxAdapter):
        self.problem, self.options, self.comm, self.adapter = problem, options, comm, adapter
        self.timings: dict[str, float] = {}

    def timed(self, phase: str, step):
        start = time.perf_counter()
        result = step()
        self.timings[phase] = self.comm.allreduce(time.perf_counter() - start, op=_mpi_max())
        return result

    def solution(self) -> Solution:
        self.timed("mesh", self.build_mesh)
        self.timed("assembly", self.assemble)
        info = self.timed("solve", self.solve_system)
        solution = self.timed("postprocess", lambda: self.postprocess(info))
        solution.timings = self.timings
        solution.peak_memory_mb = self.comm.allreduce(peak_memory_mb())
        return solution

    # -- mesh ------------------------------------------------------------------------------
    def build_mesh(self) -> None:
        from . import compat

        recipe = native_recipe(self.problem, self.options.get("native_mesh", "auto"))
        partitioner = cell_partitioner(self.problem, self.options.get("partitioner", "slabs"),
                                       self.comm)
        self.partitioner = "scotch" if partitioner is None else "slabs"  # the one used
        if recipe is None:
            self.source = ArrayMesh(self.problem, self.comm, partitioner)
        else:
            self.source = NativeBox(self.problem, recipe, self.comm, partitioner)
        source = self.source
        self.mesh, self.V, self.node_of_dof = source.mesh, source.V, source.node_of_dof
        self.n_owned = compat.owned_dof_blocks(self.V)
        self.facet_tags = self.tag_traction_facets()

    def tag_traction_facets(self):
        """Meshtags with value k+1 on the facets of traction k (checked to be all found)."""
        from . import compat

        tdim = self.mesh.topology.dim
        n_owned_facets = compat.owned_facets(self.mesh)
        indices, values = [], []
        for k, traction in enumerate(self.problem.tractions):
            found = self.source.facets(traction.boundary)
            n_wanted = len(self.problem.mesh.boundaries[traction.boundary])
            n_found = self.comm.allreduce(int(np.count_nonzero(found < n_owned_facets)))
            if n_found != n_wanted:
                raise ValueError(f"boundary group {traction.boundary!r}: {n_found} of its "
                                 f"{n_wanted} facets are facets of the {self.source.kind} mesh")
            indices.append(found)
            values.append(np.full(len(found), k + 1))
        if not indices:
            return None
        return compat.meshtags(self.mesh, tdim - 1, np.concatenate(indices), np.concatenate(values))

    # -- assembly --------------------------------------------------------------------------
    def nodal_function(self, values):
        """A P1 vector Function with the given nodal field (constant or (n_nodes, dim))."""
        import dolfinx.fem

        function = dolfinx.fem.Function(self.V)
        field = nodal_field(values, self.problem.mesh.n_nodes, self.problem.dim)
        function.x.array[:] = field[self.node_of_dof].ravel()
        return function

    def assemble(self) -> None:
        import dolfinx.fem
        import ufl
        from petsc4py import PETSc

        from . import compat

        problem, dim, mesh = self.problem, self.problem.dim, self.mesh
        lam, mu = lame_parameters(problem.material, dim, self.options.get("plane"))
        h = thickness(problem.material, dim)
        # Constants, not floats: the compiled forms do not depend on the material values.
        lam_c, mu_c, h_c = (dolfinx.fem.Constant(mesh, PETSc.ScalarType(x)) for x in (lam, mu, h))
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)

        def strain(w):
            return ufl.sym(ufl.grad(w))

        def stress(w):
            return lam_c * ufl.tr(strain(w)) * ufl.Identity(dim) + 2.0 * mu_c * strain(w)

        a = h_c * ufl.inner(stress(u), strain(v)) * ufl.dx
        body = sum((np.broadcast_to(b.values, (dim,)) if np.ndim(b.values) == 1 else b.values
                    for b in problem.body_forces), np.zeros(dim))
        # no body force: a zero source term on ds keeps L a form without a volume integral
        dx = ufl.dx if problem.body_forces else ufl.Measure("ds", domain=mesh)
        L = h_c * ufl.inner(self.nodal_function(body), v) * dx
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=self.facet_tags)
        for k, traction in enumerate(problem.tractions):
            L += h_c * ufl.inner(self.nodal_function(traction.values), v) * ds(k + 1)
        self.a_ufl = a  # for K·u in the postprocess, without assembling K a second time
        self.a, self.L = compat.form(a), compat.form(L)
        self.bcs = [self.dirichlet_condition()]

        self.A = compat.assemble_matrix(self.a, self.bcs)
        self.f = self.load_vector()  # the unconstrained load vector, for work and reactions
        self.b = self.load_vector(lifted=True)

    def dirichlet_condition(self):
        """One DirichletBC over all constrained dofs (a later group's value wins on overlap)."""
        import dolfinx.fem

        from . import compat

        bs, n_nodes = self.problem.dim, self.problem.mesh.n_nodes
        self.prescribed = dolfinx.fem.Function(self.V)
        constrained = []
        for bc in self.problem.dirichlet:
            blocks = self.source.blocks(bc.boundary)
            nodes = self.node_of_dof[blocks]
            for c in bc.components:
                dofs = bs * blocks + c
                if bc.values is not None:
                    self.prescribed.x.array[dofs] = nodal_field(bc.values, n_nodes, bs)[nodes, c]
                constrained.append(dofs)
        self.constrained = (np.unique(np.concatenate(constrained)) if constrained
                            else np.zeros(0, np.int32))
        return compat.dirichletbc(self.prescribed, self.constrained, self.V)

    def load_vector(self, lifted: bool = False):
        """Assembled loads plus point loads; ``lifted``: with the Dirichlet lifting and values."""
        from petsc4py import PETSc

        from . import compat

        b = compat.assemble_vector(self.L)
        if lifted:
            compat.apply_lifting(b, self.a, self.bcs)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        owned_nodes = self.node_of_dof[: self.n_owned]
        with b.localForm() as local:
            for point in self.problem.point_loads:
                dim = self.problem.dim
                for block in np.flatnonzero(owned_nodes == point.node):  # at most one block
                    local.array[dim * block: dim * (block + 1)] += point.force
        if lifted:
            compat.set_bc(b, self.bcs)
        return b

    # -- solve -----------------------------------------------------------------------------
    def solve_system(self) -> SolverInfo:
        import dolfinx.fem
        from petsc4py import PETSc

        from . import compat

        solver = self.adapter.choose_solver(self.options, self.problem.n_dofs, self.problem.dim)
        ksp = PETSc.KSP().create(self.comm)
        ksp.setOperators(self.A)
        rtol = float(self.options.get("rtol", 1e-10))
        settings = dict(self.options.get("petsc_options", {}))
        if solver == "cg+gamg":
            self.A.setNearNullSpace(self.near_null_space())
            ksp.setType("cg")
            ksp.getPC().setType("gamg")
            # The unpreconditioned norm makes rtol mean ‖b − Au‖ ≤ rtol‖b‖, as for pyamg.
            ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
            ksp.setTolerances(rtol=rtol, atol=0.0, max_it=int(self.options.get("maxiter", 2000)))
            settings = {**gamg_options(), **settings}
        else:
            if solver == "mumps" and not PETSc.Sys.hasExternalPackage("mumps"):
                solver = "petsc-lu"
            ksp.setType("preonly")
            ksp.getPC().setType("lu")
            ksp.getPC().setFactorSolverType("mumps" if solver == "mumps" else "petsc")
        started = time.perf_counter()
        set_prefixed_options(ksp, settings)  # and the set-up: the AMG hierarchy, or LU
        self.ksp_setup_seconds = self.comm.allreduce(time.perf_counter() - started, op=_mpi_max())
        self.uh = dolfinx.fem.Function(self.V)
        u_vec = compat.petsc_vector(self.uh)
        ksp.solve(self.b, u_vec)
        self.uh.x.scatter_forward()
        reason = ksp.getConvergedReason()
        residual_vec = self.b.duplicate()
        self.A.mult(u_vec, residual_vec)
        residual_vec.aypx(-1.0, self.b)
        norm_b = self.b.norm()
        residual = residual_vec.norm() / (norm_b if norm_b > 0 else 1.0)
        iterative = solver == "cg+gamg"
        self.failure = "" if reason > 0 else f"KSP diverged: {converged_reason_name(reason)}"
        return SolverInfo(name=solver, iterations=ksp.getIterationNumber() if iterative else None,
                          residual=float(residual), converged=reason > 0,
                          rtol=rtol if iterative else None)

    def near_null_space(self):
        """The rigid-body modes on this rank's owned dofs, orthonormalised, as a NullSpace."""
        from petsc4py import PETSc


        dim = self.problem.dim
        centre = self.problem.mesh.points.mean(axis=0)  # the same on every rank
        coordinates = self.V.tabulate_dof_coordinates()[: self.n_owned, :dim]
        modes = rigid_body_modes(coordinates, centre)
        vectors = []
        for column in modes.T:
            vector = self.A.createVecRight()
            vector.array[:] = column
            for previous in vectors:  # Gram-Schmidt over ≤ 6 global vectors
                vector.axpy(-vector.dot(previous), previous)
            vector.scale(1.0 / vector.norm())
            vectors.append(vector)
        return PETSc.NullSpace().create(vectors=vectors, comm=self.comm)

    # -- postprocess -----------------------------------------------------------------------
    def postprocess(self, info: SolverInfo) -> Solution:
        from petsc4py import PETSc

        from . import compat

        u_vec = compat.petsc_vector(self.uh)
        # K u with the framework's own unconstrained K, assembled as the action a(u, v): a
        # vector assembly, ~10× cheaper than assembling K again (same sums, other order)
        Ku = compat.assemble_vector(compat.action(self.a_ufl, self.uh))
        Ku.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        strain_energy = 0.5 * u_vec.dot(Ku)
        external_work = self.f.dot(u_vec)
        Ku.axpy(-1.0, self.f)
        dim, n_owned = self.problem.dim, self.n_owned
        reactions = np.zeros(n_owned * dim)
        owned_constrained = self.constrained[self.constrained < n_owned * dim]
        reactions[owned_constrained] = Ku.array[owned_constrained]
        gathered = self.comm.gather(
            (self.node_of_dof[:n_owned], self.uh.x.array[: n_owned * dim].reshape(-1, dim),
             reactions.reshape(-1, dim)), root=0)
        solution = Solution(
            adapter=self.adapter.name, case=self.problem.name, level=self.problem.level,
            status="ok" if info.converged else "failed", reason=self.failure,
            strain_energy=float(strain_energy), external_work=float(external_work),
            solver=info, n_dofs=self.problem.n_dofs, n_ranks=self.comm.size,
            versions=compat.versions(), extra={"mesh": self.source.kind,
                                               "partitioner": self.partitioner,
                                               "ksp_setup_seconds": self.ksp_setup_seconds},
        )
        if isinstance(self.source, NativeBox):  # probes located by their points, natively
            owned_u = self.uh.x.array[: n_owned * dim].reshape(-1, dim)
            solution.extra["probes"] = self.source.probe_values(owned_u, n_owned, self.comm)
        if self.comm.rank == 0:
            solution.displacement, solution.reactions = in_input_order(
                gathered, self.problem.mesh.n_nodes, dim)
        return solution


class ArrayMesh:
    """The Problem's arrays handed to dolfinx by rank 0; groups found by node indices."""

    kind = "arrays"

    def __init__(self, problem: Problem, comm, partitioner=None):
        from . import compat

        self.problem, dim = problem, problem.dim
        on_root = comm.rank == 0
        cells = problem.mesh.cells if on_root else np.zeros((0, dim + 1), dtype=np.int64)
        points = problem.mesh.points if on_root else np.zeros((0, dim))
        self.mesh = compat.create_mesh(comm, cells, points, partitioner)
        self.V = compat.vector_p1_space(self.mesh)
        self.node_of_dof = compat.dof_to_input_node(self.V)
        self._facet_nodes = None

    def facets(self, group: str) -> np.ndarray:
        """Local facet indices of ``group`` (the ranks together hold all of them)."""
        from . import compat

        if self._facet_nodes is None:
            self._facet_nodes = compat.facets_as_input_nodes(self.mesh)
        return locate_facets(self._facet_nodes, self.problem.mesh.boundaries[group],
                             self.problem.mesh.n_nodes, group, require_all=False)

    def blocks(self, group: str) -> np.ndarray:
        """Local dof blocks (owned and ghost) on the nodes of ``group``."""
        return np.flatnonzero(np.isin(self.node_of_dof, self.problem.mesh.boundary_nodes(group)))


class NativeBox:
    """dolfinx's ``create_box`` from the Problem's BoxRecipe; groups by side planes, nodes
    mapped to the Problem's by coordinates (and checked against them)."""

    kind = "native"

    def __init__(self, problem: Problem, recipe, comm, partitioner=None):
        from . import compat

        self.problem, self.recipe = problem, recipe
        self.mesh = compat.create_box(comm, recipe.lower, recipe.upper, recipe.counts,
                                      partitioner)
        self.V = compat.vector_p1_space(self.mesh)
        coordinates = compat.dof_coordinates(self.V)[:, : problem.dim]
        self.node_of_dof = recipe.node_index(coordinates)
        extent = float(np.linalg.norm(np.subtract(recipe.upper, recipe.lower)))
        self.tolerance = 1e-10 * extent  # coordinates of grid nodes agree to round-off
        self._facets: dict[str, np.ndarray] = {}
        mismatch = np.abs(problem.mesh.points[self.node_of_dof] - coordinates).max(initial=0.0)
        mismatch = comm.allreduce(float(mismatch), op=_mpi_max())
        if mismatch > self.tolerance:
            raise RuntimeError(f"dolfinx create_box nodes differ from the Problem's by up to "
                               f"{mismatch:.3g}: the recipe does not describe this mesh")

    def facets(self, group: str) -> np.ndarray:
        from . import compat

        if group not in self._facets:
            axis, value = self.recipe.side_plane(self.recipe.groups[group])
            self._facets[group] = compat.boundary_facets_on_plane(self.mesh, axis, value,
                                                                  self.tolerance)
        return self._facets[group]

    def blocks(self, group: str) -> np.ndarray:
        from . import compat

        return compat.dof_blocks_on_facets(self.V, self.facets(group))

    def probe_values(self, displacement: np.ndarray, n_owned: int, comm) -> dict[str, float]:
        """The recipe's probes read at the owned dof block at each probe point."""
        from . import compat

        coordinates = compat.dof_coordinates(self.V)[:n_owned, : self.problem.dim]
        values = {}
        for name, point, component in self.recipe.probes:
            at = np.flatnonzero(np.linalg.norm(coordinates - point, axis=1) <= self.tolerance)
            found = comm.allreduce([float(displacement[at[0], component])] if at.size else [])
            if len(found) != 1:
                raise RuntimeError(f"probe {name!r}: {len(found)} nodes at {point}, expected one")
            values[name] = found[0]
        return values


def native_recipe(problem: Problem, option):
    """The BoxRecipe to build ``problem``'s mesh natively, or None to pass the arrays.

    option "native_mesh": True (native, or an error saying why it cannot be), False, or
    "auto" (native when possible and the Problem has ≥ NATIVE_MESH_MIN_DOFS dofs).
    """
    from . import compat

    if option not in (True, False, "auto"):
        raise ValueError(f"fenicsx: option native_mesh = {option!r}; choose True, False or 'auto'")
    if option is False:
        return None
    recipe = getattr(problem.mesh, "recipe", None)
    groups = [bc.boundary for bc in problem.dirichlet] + [t.boundary for t in problem.tractions]
    if recipe is None:
        why = "its mesh carries no recipe (only unperturbed structured boxes do)"
    elif recipe.pattern != compat.BOX_PATTERN:
        why = f"pattern {recipe.pattern!r} is not create_box's split {compat.BOX_PATTERN!r}"
    else:
        outside = [g for g in groups if g not in recipe.groups]
        why = f"boundary group {outside[0]!r} is not a side of its recipe" if outside else ""
    if option is True:
        if why:
            raise ValueError(f"fenicsx: native_mesh for {problem.name!r} impossible: {why}")
        return recipe
    return recipe if not why and problem.n_dofs >= NATIVE_MESH_MIN_DOFS else None


def cell_partitioner(problem: Problem, option, comm):
    """The cell partitioner for option "partitioner": "slabs" (the default: equal slabs
    across the longest axis, fenicsx/partition.py) or "scotch" (dolfinx's PT-SCOTCH;
    also what "slabs" falls back to where it cannot be used, see compat.cell_partitioner)."""
    from . import compat

    if option not in ("slabs", "scotch"):
        raise ValueError(f"fenicsx: option partitioner = {option!r}; choose 'slabs' or 'scotch'")
    if option == "scotch":
        return None
    return compat.cell_partitioner(comm, problem.mesh.points, problem.mesh.cells)


def gamg_options() -> dict:
    """GAMG_OPTIONS under this PETSc's option names."""
    from petsc4py import PETSc

    if PETSc.Sys.getVersion() < (3, 19, 0):
        return dict(GAMG_OPTIONS)
    renamed = dict(GAMG_OPTIONS)
    renamed["pc_gamg_aggressive_coarsening"] = renamed.pop("pc_gamg_square_graph")
    return renamed


def set_prefixed_options(ksp, settings: dict) -> None:
    """Apply PETSc options to ``ksp`` only (under its own prefix), set it up, then drop them.

    The set-up is inside: a multigrid preconditioner creates its levels there and reads
    their options (``mg_levels_*``, ``mg_coarse_*``) only then, so options dropped before
    it were silently ignored.
    """
    from petsc4py import PETSc

    database = PETSc.Options()
    ksp.setOptionsPrefix(KSP_PREFIX)
    for key, value in settings.items():
        database[KSP_PREFIX + key.lstrip("-")] = value
    try:
        ksp.setFromOptions()
        ksp.setUp()
    finally:
        for key in settings:
            database.delValue(KSP_PREFIX + key.lstrip("-"))


def converged_reason_name(reason: int) -> str:
    from petsc4py import PETSc

    names = {value: name for name, value in vars(PETSc.KSP.ConvergedReason).items()
             if isinstance(value, int)}
    return f"{names.get(reason, 'UNKNOWN')} ({reason})"


def _mpi_max():
    from mpi4py import MPI

    return MPI.MAX
