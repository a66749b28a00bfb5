"""Scalable 3D solves: the native (recipe) mesh path of FEniCSx and the AMG iteration counts.

The native path builds cantilever3d's mesh with dolfinx's create_box instead of receiving
arrays; these tests prove it is the identical mesh (same tets as coordinate sets) and the
identical discrete solution (1e-10 with direct solvers, serial and on 2 ranks), that it
refuses Problems it cannot reproduce, and that CG + AMG iteration counts stay in a band.
"""

from __future__ import annotations

import numpy as np
import pytest

from femcheck import cases
from femcheck.adapters import get_adapter
from femcheck.adapters.isolation import run_isolated
from femcheck.cases.meshes import BoxRecipe, box
from femcheck.compare import max_norm_relative_difference

# Identical discretisations solved directly differ by round-off only (measured ≤ 5e-12
# between the two mesh paths, serial and 2 ranks; MUMPS orders the two meshes differently).
ROUND_OFF = 1e-10
# The band for CG + AMG to rtol 1e-8 on 3D elasticity: measured 21-26 (the oracle), 20-25
# (scikit-fem) and 33-35 (GAMG) from 1e4 to 1e6 dofs; 40 is the project's requirement, not a fit.
MAX_ITERATIONS = 40
RTOL = 1e-8


def tet_set(points: np.ndarray, cells: np.ndarray) -> set:
    """Each tet as the sorted tuple of its vertices' coordinates (rounded to 1e-9)."""
    corners = np.round(points[cells] * 1e9).astype(np.int64)  # (n_cells, 4, 3)
    return {tuple(sorted(map(tuple, tet))) for tet in corners}


def assert_same_solution(native, arrays) -> None:
    assert native.status == arrays.status == "ok", (native.reason, arrays.reason)
    assert native.extra["mesh"] == "native" and arrays.extra["mesh"] == "arrays"
    differences = {
        "displacement": max_norm_relative_difference(native.displacement, arrays.displacement),
        "reactions": max_norm_relative_difference(native.reactions, arrays.reactions),
        "strain_energy": abs(native.strain_energy / arrays.strain_energy - 1.0),
        "external_work": abs(native.external_work / arrays.external_work - 1.0),
    }
    assert max(differences.values()) <= ROUND_OFF, differences


# -- the recipe -------------------------------------------------------------------------------
def test_recipe_node_index_numbers_the_box_nodes():
    recipe = BoxRecipe((0.0, -0.5, -0.5), (3.0, 0.5, 0.5), (6, 2, 2))
    mesh = box(*recipe.counts, recipe.lower, recipe.upper)
    assert np.array_equal(recipe.node_index(mesh.points), np.arange(mesh.n_nodes))
    off_grid = mesh.points[:3] + np.array([0.1, 0.0, 0.0])  # a quarter cell off in x
    with pytest.raises(ValueError, match="is not a node"):
        recipe.node_index(off_grid)


def test_cantilever3d_carries_its_recipe_only_when_unperturbed():
    problem = cases.build("cantilever3d", 0)
    recipe = problem.mesh.recipe
    assert recipe.groups == {"clamped": "xmin", "tip": "xmax"}
    probe_name, probe_point, component = recipe.probes[0]
    probe = problem.probes[probe_name]
    assert probe.component == component
    assert problem.mesh.points[probe.node].tolist() == list(probe_point)
    assert getattr(cases.build("cantilever3d", 0, perturb=0.2).mesh, "recipe", None) is None


# -- the native mesh is the Problem's mesh ---------------------------------------------------
@pytest.mark.fenicsx
def test_create_box_has_the_tets_of_pattern_kuhn():
    from mpi4py import MPI

    from femcheck.adapters.fenicsx import compat

    counts, lower, upper = (4, 2, 3), (0.0, -0.5, -0.5), (2.0, 0.5, 1.0)
    native = compat.create_box(MPI.COMM_SELF, lower, upper, counts)
    cells = compat.cell_rows(native.geometry.dofmap, 4)
    native_tets = tet_set(native.geometry.x, cells)
    kuhn = box(*counts, lower, upper, pattern="kuhn")
    assert len(native_tets) == kuhn.n_cells == 6 * np.prod(counts)
    assert native_tets == tet_set(kuhn.points, kuhn.cells)
    # the comparison can fail: the five-tet split is a different mesh of the same box
    five = box(*counts, lower, upper, pattern="five")
    assert native_tets != tet_set(five.points, five.cells)


@pytest.mark.fenicsx
def test_native_mesh_gives_the_array_solution_serial():
    problem = cases.build("cantilever3d", 1)
    adapter = get_adapter("fenicsx")
    native = adapter.solve(problem, {"solver": "mumps", "native_mesh": True})
    arrays = adapter.solve(problem, {"solver": "mumps", "native_mesh": False})
    assert_same_solution(native, arrays)
    # the probe found natively at the tip centre is the mapped displacement at the probe node
    probe = problem.probes["tip_uz"]
    assert native.extra["probes"]["tip_uz"] == native.displacement[probe.node, probe.component]


@pytest.mark.fenicsx
def test_native_mesh_gives_the_array_solution_on_two_ranks():
    spec = {"factory": "femcheck.cases:build", "args": ["cantilever3d", 1], "kwargs": {}}
    native, arrays = (run_isolated("fenicsx", spec, {"solver": "mumps", "native_mesh": flag},
                                   timeout=300, n_ranks=2) for flag in (True, False))
    assert native.n_ranks == arrays.n_ranks == 2
    assert_same_solution(native, arrays)


@pytest.mark.fenicsx
@pytest.mark.parametrize("params, culprit", [({"perturb": 0.2}, "no recipe"),
                                             ({"pattern": "five"}, "pattern 'five'")])
def test_native_mesh_refuses_a_mesh_it_cannot_reproduce(params, culprit):
    problem = cases.build("cantilever3d", 0, **params)
    with pytest.raises(ValueError, match=culprit):
        get_adapter("fenicsx").solve(problem, {"solver": "mumps", "native_mesh": True})
    # "auto" falls back to the arrays instead
    solution = get_adapter("fenicsx").solve(problem, {"solver": "mumps", "native_mesh": "auto"})
    assert solution.ok and solution.extra["mesh"] == "arrays"


# -- iteration counts stay in the band -----------------------------------------------------------
ITERATIVE = [("reference", "cg+pyamg-sa"), ("skfem", "cg+pyamg-sa"),
             pytest.param("fenicsx", "cg+gamg", marks=pytest.mark.fenicsx)]


@pytest.mark.parametrize("adapter_name, solver", ITERATIVE)
def test_cg_amg_iterations_stay_in_the_band(adapter_name, solver):
    direct = {}
    for level in (1, 2):  # 1575 and 9963 dofs
        problem = cases.build("cantilever3d", level)
        adapter = get_adapter(adapter_name)
        solution = adapter.solve(problem, {"solver": solver, "rtol": RTOL})
        info = solution.solver
        assert solution.ok and info.name == solver and info.converged
        assert 1 <= info.iterations <= MAX_ITERATIONS, (level, info)
        assert info.residual <= 2 * RTOL  # the true residual, recomputed after the solve
        direct[level] = adapter.solve(problem, {"solver": "direct"})
        # u differs from the direct solve by at most κ·rtol; the energy by far less: ≤ 1e-6
        # measured ≤ 3e-11 (a bound with margin, not a fit)
        assert abs(solution.strain_energy / direct[level].strain_energy - 1.0) <= 1e-6


def test_amg_without_rigid_body_modes_needs_many_more_iterations():
    """The near-null space is what keeps the counts low: plain SA-AMG (B = constants per
    component only) on the same system takes far more iterations: the band can fail."""
    from femcheck.contracts.rigid_modes import rigid_body_modes
    from femcheck.contracts.validation import constrained_dofs
    from femcheck.reference import constraints
    from femcheck.reference.assembly import stiffness_matrix
    from femcheck.reference.linear_solvers import cg_amg_solve
    from femcheck.reference.loads import external_force

    problem = cases.build("cantilever3d", 2)
    K, f = stiffness_matrix(problem), external_force(problem)
    dofs, values = constrained_dofs(problem)
    A, b = constraints.elimination_system(K, f, dofs, values)
    translations = np.kron(np.ones((problem.mesh.n_nodes, 1)), np.eye(3))
    _, with_modes = cg_amg_solve(A, b, rigid_body_modes(problem.mesh.points),
                                 rtol=RTOL, blocksize=3)
    _, without = cg_amg_solve(A, b, translations, rtol=RTOL, blocksize=3)
    assert with_modes.iterations <= MAX_ITERATIONS < without.iterations


@pytest.mark.fenicsx
def test_a_level_smoother_option_reaches_gamg_and_is_dropped_afterwards():
    """GAMG builds its levels in the KSP's set-up and reads ``mg_levels_*`` there: options
    dropped before the set-up (as they were) changed nothing, silently."""
    from petsc4py import PETSc

    from femcheck.adapters.fenicsx.adapter import KSP_PREFIX

    problem = cases.build("cantilever3d", 2)  # 9963 dofs
    adapter = get_adapter("fenicsx")
    iterations = {}
    for smoothing_steps in (None, 1):  # PETSc's Chebyshev default is 2 steps per level
        extra = {} if smoothing_steps is None else {"mg_levels_ksp_max_it": smoothing_steps}
        solution = adapter.solve(problem, {"solver": "cg+gamg", "rtol": RTOL,
                                           "petsc_options": extra})
        assert solution.ok and solution.solver.converged
        iterations[smoothing_steps] = solution.solver.iterations
        assert solution.extra["ksp_setup_seconds"] > 0
    # half the smoothing: more CG iterations (measured 31 → 49 serially; before the fix 31 → 31)
    assert iterations[1] > 1.2 * iterations[None], iterations
    assert not PETSc.Options().hasName(KSP_PREFIX + "mg_levels_ksp_max_it")
