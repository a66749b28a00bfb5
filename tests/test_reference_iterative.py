"""CG + pyamg smoothed aggregation against SuperLU on a ~5k-dof 3D problem.

Tolerance, derived: for A x* = b and any x with residual r = b − Ax,
‖x − x*‖/‖x*‖ ≤ κ(A)·‖r‖/‖b‖ (since ‖x − x*‖ ≤ ‖A⁻¹‖‖r‖ and ‖x*‖ ≥ ‖b‖/‖A‖). Applied to
both solves (each reports its true final relative residual) and the triangle inequality:
‖u_cg − u_lu‖/‖u_lu‖ ≤ κ·(res_cg + res_lu), with κ = λ_max/λ_min of the eliminated SPD
matrix from eigsh; a 1.01 factor covers ‖u_lu‖ vs ‖x*‖ and eigsh's own tolerance.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femcheck.contracts.problem import Dirichlet, Material, Problem, Traction
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference import external_force, solve, stiffness_matrix
from femcheck.reference.constraints import elimination_system
from femcheck.reference.linear_solvers import amg_hierarchy, v_cycle
from femcheck.reference.samples import box_mesh


def clamped_block() -> Problem:
    mesh = box_mesh(11, 11, 11, lengths=(2.0, 1.0, 1.0), jitter=0.2, seed=10)
    return Problem("block", 0, mesh, Material(E=1.0, nu=0.3),
                   dirichlet=(Dirichlet("left", (0, 1, 2)),),
                   tractions=(Traction("right", np.array([0.0, -1e-2, 5e-3])),))


def condition_number(problem: Problem) -> float:
    dofs, values = constrained_dofs(problem)
    K_mod, _ = elimination_system(stiffness_matrix(problem), external_force(problem), dofs, values)
    largest = spla.eigsh(K_mod, k=1, which="LA", return_eigenvectors=False, tol=1e-8)[0]
    smallest = spla.eigsh(K_mod, k=1, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-8)[0]
    return float(largest / smallest)


def test_cg_amg_agrees_with_superlu_within_the_residual_bound():
    problem = clamped_block()
    assert 4000 < problem.n_dofs < 6000
    direct = solve(problem, dirichlet="elimination", solver="superlu")
    iterative = solve(problem, dirichlet="elimination", solver="cg+pyamg-sa", rtol=1e-10)
    info = iterative.solver
    assert info.name == "cg+pyamg-sa" and info.converged and info.rtol == 1e-10
    assert info.residual <= 2e-10
    assert 0 < info.iterations < 100  # SA-AMG with rigid-body modes: tens of iterations
    kappa = condition_number(problem)
    bound = 1.01 * kappa * (info.residual + direct.solver.residual)
    u_lu, u_cg = direct.displacement.ravel(), iterative.displacement.ravel()
    error = np.linalg.norm(u_cg - u_lu) / np.linalg.norm(u_lu)
    assert error <= bound
    assert bound < 1e-4  # the bound itself must be tight enough to mean something
    assert iterative.strain_energy == pytest.approx(direct.strain_energy, rel=bound)


def test_auto_picks_direct_for_small_problems():
    solution = solve(clamped_block(), dirichlet="elimination")
    assert solution.solver.name == "superlu" and solution.solver.iterations is None
    assert set(solution.timings) == {"assembly", "solve", "postprocess"}
    assert solution.peak_memory_mb > 0 and {"numpy", "scipy", "pyamg"} <= set(solution.versions)


def test_3d_hierarchy_aggregates_nodes_and_relaxes_on_csr_by_point_gauss_seidel():
    """Built on BSR (aggregates of whole nodes: P maps 6 rigid modes per aggregate to 3 dofs
    per node, 3×6 blocks; dof-wise aggregation gives 1×6), relaxed on CSR levels by
    symmetric point Gauss-Seidel (RELAXATION_3D), the finest level A's own arrays."""
    problem = clamped_block()
    dofs, values = constrained_dofs(problem)
    A, _ = elimination_system(stiffness_matrix(problem), external_force(problem), dofs, values)
    hierarchy = amg_hierarchy(A, rigid_body_modes(problem.mesh.points), blocksize=3)
    assert hierarchy.levels[0].P.blocksize == (3, 6)
    assert len(hierarchy.levels) >= 2
    assert all(sp.isspmatrix_csr(level.A) for level in hierarchy.levels)
    assert np.shares_memory(hierarchy.levels[0].A.data, A.data)
    for level in hierarchy.levels[:-1]:
        for smoother in (level.presmoother, level.postsmoother):
            assert smoother.__name__ == "gauss_seidel"
            assert smoother.keywords["sweep"] == "symmetric"
    # the Galerkin coarse operators are unchanged by the conversion: R A P on level 0
    coarse = (hierarchy.levels[0].R @ A @ hierarchy.levels[0].P).toarray()
    assert np.allclose(hierarchy.levels[1].A.toarray(), coarse, rtol=1e-12,
                       atol=1e-12 * np.abs(coarse).max())


def test_2d_hierarchy_keeps_pyamg_defaults():
    """2D keeps pyamg's block Gauss-Seidel on BSR (the stress study's trend was measured
    with it)."""
    from femcheck.reference.samples import rectangle_mesh

    mesh = rectangle_mesh(12, 6)
    problem = Problem("strip", 0, mesh, Material(E=1.0, nu=0.3),
                      dirichlet=(Dirichlet("left", (0, 1)),))
    dofs, values = constrained_dofs(problem)
    A, _ = elimination_system(stiffness_matrix(problem), external_force(problem), dofs, values)
    hierarchy = amg_hierarchy(A, rigid_body_modes(mesh.points), blocksize=2)
    assert sp.isspmatrix_bsr(hierarchy.levels[0].A)
    assert hierarchy.levels[0].presmoother.__name__ == "block_gauss_seidel"


@pytest.mark.parametrize("levels", ["several", "one"])
def test_v_cycle_is_pyamgs_cycle_without_its_residual_norms(levels):
    """v_cycle applies the cycle of pyamg's aspreconditioner (same operations in the same
    order: equal to round-off, 1e-14), without the residual norms around it; also for a
    hierarchy of one level (its coarse solve alone, on a 4×4×4 box)."""
    import pyamg

    if levels == "several":
        problem = clamped_block()
    else:
        problem = Problem("box", 0, box_mesh(3, 3, 3), Material(E=1.0, nu=0.3),
                          dirichlet=(Dirichlet("left", (0, 1, 2)),))
    dofs, values = constrained_dofs(problem)
    A, _ = elimination_system(stiffness_matrix(problem), external_force(problem), dofs, values)
    modes = rigid_body_modes(problem.mesh.points)
    hierarchy = (amg_hierarchy(A, modes, blocksize=3) if levels == "several" else
                 pyamg.smoothed_aggregation_solver(A, B=modes, max_coarse=A.shape[0]))
    assert (len(hierarchy.levels) > 2) if levels == "several" else len(hierarchy.levels) == 1
    r = np.random.default_rng(3).standard_normal(A.shape[0])
    expected = hierarchy.aspreconditioner(cycle="V") @ r
    obtained = v_cycle(hierarchy) @ r
    assert np.linalg.norm(obtained - expected) <= 1e-14 * np.linalg.norm(expected)
    assert not np.allclose(obtained, r)  # it does something: not the identity


def test_amg_hierarchy_is_repeatable_and_keeps_the_callers_random_stream():
    """pyamg's ω estimate starts from np.random: without a fixed start two setups of one A
    differ (their cycles by ~4e-3 relative on this block, measured); with it they are identical, and
    the caller's np.random stream continues as if no setup had run."""
    problem = clamped_block()
    dofs, values = constrained_dofs(problem)
    A, _ = elimination_system(stiffness_matrix(problem), external_force(problem), dofs, values)
    modes = rigid_body_modes(problem.mesh.points)
    r = np.random.default_rng(5).standard_normal(A.shape[0])
    np.random.seed(123)
    expected_next = np.random.rand(3)
    np.random.seed(123)
    first = v_cycle(amg_hierarchy(A, modes, blocksize=3)) @ r
    np.random.rand(7)  # a different global stream before the second setup
    second = v_cycle(amg_hierarchy(A, modes, blocksize=3)) @ r
    assert np.array_equal(first, second)
    np.random.seed(123)
    amg_hierarchy(A, modes, blocksize=3)
    assert np.array_equal(np.random.rand(3), expected_next)
