"""Every dolfinx-version-specific call of the adapter, in one place.

Implemented and tested for dolfinx 0.5.2 (Debian 12). Branches for dolfinx ≥ 0.8 follow
that version's documented API (``functionspace``, ``basix.ufl.element``, 2D dofmap arrays,
``jit_options``, ``x.petsc_vec``) but were NOT run here; 0.6/0.7 take the ≥ 0.8 branch
only where their API already matched it, otherwise the 0.5 one (also untested).
"""

from __future__ import annotations

from pathlib import Path

import dolfinx
import dolfinx.fem
import dolfinx.fem.petsc
import dolfinx.mesh
import numpy as np
import ufl

VERSION = tuple(int(part) for part in dolfinx.__version__.split(".")[:2])
NEW_API = VERSION >= (0, 8)

#: JIT cache inside the repository (git-ignored .cache/), derived from this file's location.
JIT_CACHE_DIR = Path(__file__).resolve().parents[2] / ".cache" / "fenicsx"

CELL_NAMES = {(1, 2): "interval", (2, 3): "triangle", (3, 4): "tetrahedron"}

#: the tet split of ``create_box`` in cases.meshes' pattern names (checked on 0.5.2)
BOX_PATTERN = "kuhn"


def jit_keywords() -> dict:
    """Keyword arguments for ``dolfinx.fem.form`` that put the JIT cache in the repository."""
    options = {"cache_dir": str(JIT_CACHE_DIR), "cffi_extra_compile_args": ["-O2"]}
    return {"jit_options": options} if VERSION >= (0, 6) else {"jit_params": options}


def create_mesh(comm, cells: np.ndarray, points: np.ndarray, partitioner=None):
    """A P1 simplex mesh from arrays; only rank 0 needs to pass them (others pass empty).

    No ghost cells (``GhostMode.none``): P1 assembly needs none, and the mesh is built
    faster without them. ``partitioner``: from ``cell_partitioner``, or None for dolfinx's.
    """
    gdim = points.shape[1]
    cell_name = CELL_NAMES[(gdim, cells.shape[1])]
    if NEW_API:
        import basix.ufl

        domain = ufl.Mesh(basix.ufl.element("Lagrange", cell_name, 1, shape=(gdim,)))
    else:
        cell = ufl.Cell(cell_name, geometric_dimension=gdim)
        domain = ufl.Mesh(ufl.VectorElement("Lagrange", cell, 1))
    return dolfinx.mesh.create_mesh(comm, cells.astype(np.int64), points, domain,
                                    **_partition_keywords(partitioner))


def create_box(comm, lower, upper, counts, partitioner=None):
    """dolfinx's own tetrahedral box mesh (every rank calls it; dolfinx distributes it).

    0.5.2 splits each cube into the six Kuhn tets, numbering nodes x fastest; the adapter
    checks every node's coordinates against the Problem's, tests/test_scale.py the tets.
    Ghost cells and ``partitioner`` as for ``create_mesh``.
    """
    corners = [np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)]
    return dolfinx.mesh.create_box(comm, corners, [int(n) for n in counts],
                                   cell_type=dolfinx.mesh.CellType.tetrahedron,
                                   **_partition_keywords(partitioner))


def _partition_keywords(partitioner) -> dict:
    keywords = {"ghost_mode": dolfinx.mesh.GhostMode.none}
    if partitioner is not None:
        keywords["partitioner"] = partitioner
    return keywords


def cell_partitioner(comm, points: np.ndarray, cells: np.ndarray):
    """A cell partitioner of slabs (fenicsx/partition.py) for the mesh of these arrays, in
    the signature ``create_mesh`` and ``create_box`` take; None (dolfinx's PT-SCOTCH) on
    one rank, when a slab would hold no cell, or on dolfinx ≥ 0.6, whose partitioner
    signature differs (not written: it could not be run here).

    The cells it is handed are rows of node indices into ``points``: the Problem's arrays,
    or ``create_box``'s, whose nodes are numbered as the Problem's (x fastest).
    """
    from . import partition

    if comm.size == 1 or VERSION >= (0, 6):
        return None
    slabs = partition.SlabPartition.of(points, cells, comm.size)
    if slabs is None:
        return None

    def slab_partitioner(_comm, n_parts, tdim, local_cells, _ghost_mode):
        from dolfinx.cpp.graph import AdjacencyList_int32

        local = np.asarray(local_cells.array).reshape(-1, tdim + 1)
        return AdjacencyList_int32(*slabs.destinations(points, local))

    return slab_partitioner


def boundary_facets_on_plane(mesh, axis: int, value: float, tol: float) -> np.ndarray:
    """Local indices of the boundary facets with every vertex on the plane x[axis] = value."""
    return dolfinx.mesh.locate_entities_boundary(
        mesh, mesh.topology.dim - 1, lambda x: np.abs(x[axis] - value) <= tol)


def dof_blocks_on_facets(V, facets: np.ndarray) -> np.ndarray:
    """Local dof blocks (owned and ghost) of the vertices of the given local facets."""
    return dolfinx.fem.locate_dofs_topological(V, V.mesh.topology.dim - 1, facets.astype(np.int32))


def dof_coordinates(V) -> np.ndarray:
    """(n_local_blocks, 3) coordinates of each local dof block (owned first, then ghosts)."""
    return V.tabulate_dof_coordinates()


def vector_p1_space(mesh):
    """The P1 vector Lagrange space (block size = geometric dimension)."""
    gdim = mesh.geometry.dim
    if NEW_API:
        return dolfinx.fem.functionspace(mesh, ("Lagrange", 1, (gdim,)))
    return dolfinx.fem.VectorFunctionSpace(mesh, ("Lagrange", 1))


def cell_rows(adjacency_or_array, n_per_cell: int) -> np.ndarray:
    """A cell → entity map as a 2D array (0.5 gives an AdjacencyList, ≥ 0.8 a 2D array)."""
    array = getattr(adjacency_or_array, "array", adjacency_or_array)
    return np.asarray(array).reshape(-1, n_per_cell)


def dof_to_input_node(V) -> np.ndarray:
    """For each local (owned + ghost) dof block of P1 space V: its node in the input arrays.

    For P1 on a P1 geometry, the dofs of a cell and its geometry nodes follow the same
    element layout, so the cell-wise tables line up position by position.
    """
    mesh = V.mesh
    n_per_cell = mesh.topology.dim + 1
    dofs = cell_rows(V.dofmap.list, n_per_cell)
    nodes = cell_rows(mesh.geometry.dofmap, n_per_cell)
    index_map = V.dofmap.index_map
    node_of_dof = np.full(index_map.size_local + index_map.num_ghosts, -1, dtype=np.int64)
    node_of_dof[dofs] = np.asarray(mesh.geometry.input_global_indices, dtype=np.int64)[nodes]
    return node_of_dof


def facets_as_input_nodes(mesh) -> np.ndarray:
    """(n_local_facets, dim) input node indices of each local facet's vertices."""
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, 0)
    mesh.topology.create_connectivity(tdim, 0)
    n_per_cell = tdim + 1
    cell_vertices = cell_rows(mesh.topology.connectivity(tdim, 0), n_per_cell)
    cell_nodes = cell_rows(mesh.geometry.dofmap, n_per_cell)
    n_vertices = mesh.topology.index_map(0).size_local + mesh.topology.index_map(0).num_ghosts
    node_of_vertex = np.empty(n_vertices, dtype=np.int64)
    input_nodes = np.asarray(mesh.geometry.input_global_indices, dtype=np.int64)
    node_of_vertex[cell_vertices] = input_nodes[cell_nodes]
    facet_vertices = cell_rows(mesh.topology.connectivity(tdim - 1, 0), tdim)
    return node_of_vertex[facet_vertices]


def meshtags(mesh, dim: int, indices: np.ndarray, values: np.ndarray):
    order = np.argsort(indices)
    return dolfinx.mesh.meshtags(mesh, dim, indices[order].astype(np.int32),
                                 values[order].astype(np.int32))


def owned_facets(mesh) -> int:
    """How many facets this rank owns (creating the facets if not yet done)."""
    tdim = mesh.topology.dim
    mesh.topology.create_entities(tdim - 1)
    return mesh.topology.index_map(tdim - 1).size_local


def owned_dof_blocks(V) -> int:
    return V.dofmap.index_map.size_local


def petsc_vector(function):
    """The PETSc Vec behind a Function."""
    return function.x.petsc_vec if NEW_API else function.vector


def dirichletbc(value_function, dofs_unrolled: np.ndarray, V):
    """Constrain the given unrolled dofs of V to the values of ``value_function`` (in V)."""
    dofs = np.asarray(dofs_unrolled, dtype=np.int32)
    return dolfinx.fem.dirichletbc(value_function, [dofs, dofs], V)


def form(ufl_form):
    return dolfinx.fem.form(ufl_form, **jit_keywords())


def assemble_matrix(a, bcs=()):
    """The assembled matrix of ``a`` (Dirichlet rows and columns of ``bcs`` replaced by the
    identity), as AIJ with the space's block size.

    Assembled as block AIJ, then converted: into AIJ, dolfinx's blocked insertion went
    one scalar row at a time, 5.4 s against 1.4 s (+ 0.7 s converting) for K at 1e6 dofs
    on 2 ranks; GAMG takes AIJ only. The same entries: bitwise in serial, under MPI the
    shared rows' contributions summed in another order (docs/decisions.md).
    """
    A = dolfinx.fem.petsc.create_matrix(a, "baij")
    dolfinx.fem.petsc.assemble_matrix(A, a, bcs=list(bcs))
    A.assemble()
    return A.convert("aij")  # in place (petsc4py's default): the BAIJ copy is freed


def assemble_vector(L):
    return dolfinx.fem.petsc.assemble_vector(L)


def action(ufl_form, function):
    """The compiled linear form a(function, v): assembling it gives K·u without forming K."""
    return form(ufl.action(ufl_form, function))


def apply_lifting(b, a, bcs):
    dolfinx.fem.petsc.apply_lifting(b, [a], bcs=[list(bcs)])


def set_bc(b, bcs):
    dolfinx.fem.petsc.set_bc(b, list(bcs))


def versions() -> dict[str, str]:
    import basix
    import ffcx
    import petsc4py
    from petsc4py import PETSc

    return {
        "dolfinx": dolfinx.__version__, "ufl": getattr(ufl, "__version__", "unknown"),
        "basix": basix.__version__, "ffcx": ffcx.__version__, "petsc4py": petsc4py.__version__,
        "petsc": ".".join(str(v) for v in PETSc.Sys.getVersion()), "numpy": np.__version__,
    }


def assemble_scalar(form_):
    """This rank's part of a compiled scalar form (sum it over the ranks)."""
    return dolfinx.fem.assemble_scalar(form_)


def nonlinear_problem(residual, u, bcs, jacobian, external, load_factor, on_residual):
    """dolfinx's NonlinearProblem with residual − λ·external (``load_factor()`` gives λ, a
    PETSc Vec in V's layout holds the assembled loads); ``on_residual(b)`` sees each
    residual after the Dirichlet rows are set."""
    from petsc4py import PETSc

    petsc = dolfinx.fem.petsc

    class WithLoads(petsc.NonlinearProblem):
        def F(self, x, b):
            with b.localForm() as local:
                local.set(0.0)
            petsc.assemble_vector(b, self.L)
            b.axpy(-load_factor(), external)
            petsc.apply_lifting(b, [self.a], bcs=[self.bcs], x0=[x], scale=-1.0)
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            petsc.set_bc(b, self.bcs, x, -1.0)
            on_residual(b)

    return WithLoads(residual, u, list(bcs), jacobian, **jit_keywords())


def newton_solver(comm, problem, rtol: float, atol: float, max_it: int):
    """dolfinx's NewtonSolver on the residual norm, each linear solve by LU (MUMPS if PETSc
    has it); it reports non-convergence instead of raising."""
    from dolfinx.nls.petsc import NewtonSolver
    from petsc4py import PETSc

    solver = NewtonSolver(comm, problem)
    solver.convergence_criterion = "residual"
    solver.rtol, solver.atol, solver.max_it = rtol, atol, max_it
    solver.error_on_nonconvergence = False
    ksp = solver.krylov_solver
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps" if PETSc.Sys.hasExternalPackage("mumps") else "petsc")
    return solver
