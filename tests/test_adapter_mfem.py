"""PyMFEM adapter against the oracle: every hand-built Problem and registered case, direct
to round-off and iterative within its rtol bound, the patch tests exact, node order checked."""

from __future__ import annotations

import pytest
from framework_contract import FrameworkContract, moved_node
from hyperelastic_contract import HyperelasticContract, deformation_3d, one_cell_at
from test_adapters_crosscheck import problem_named, skip_unless_available

ADAPTER = "mfem"
skip_unless_available(ADAPTER)


class TestMfemContract(FrameworkContract):
    adapter, module = ADAPTER, "mfem"
    mesh_builder = "femcheck.adapters.mfem_adapter:mfem_mesh"


@pytest.mark.parametrize("key", ["plate-strain", "box"])
def test_node_order_mismatch_is_an_error_naming_the_node(key):
    import mfem.ser as mfem

    from femcheck.adapters.mfem_adapter import mfem_mesh, vertex_dofs

    problem = problem_named(key)
    mesh, _ = mfem_mesh(problem)
    space = mfem.FiniteElementSpace(mesh, mfem.H1_FECollection(1, problem.dim), problem.dim,
                                    mfem.Ordering.byVDIM)
    assert vertex_dofs(mesh, space, problem).shape == (problem.mesh.n_nodes, problem.dim)
    with pytest.raises(ValueError, match=r"mfem: node 5 is at .* expected"):
        vertex_dofs(mesh, space, moved_node(problem, 5))


def test_iterative_solver_reports_failure_when_it_cannot_converge():
    """Negative: CG capped at 2 iterations must say it failed, not return a wrong answer."""
    from femcheck.adapters import get_adapter

    solution = get_adapter(ADAPTER).solve(problem_named("box"),
                                          {"solver": "iterative", "maxiter": 2})
    assert solution.status == "failed" and not solution.solver.converged
    assert "did not reach rtol" in solution.reason


class TestMfemHyperelastic(HyperelasticContract):
    """Newton on MFEM's NonlinearForm with a Python integrator (adapters/mfem_nonlinear.py)."""

    adapter = "mfem"


def test_mfems_own_neo_hookean_model_is_another_law():
    """MFEM's NeoHookeanModel (why the adapter does not use it) is W = (μ/2)(J^(−2/3) I₁ − 3)
    + (K/2)(J − 1)²: checked at a finite F, and with the small-strain equivalent bulk
    modulus K = λ + 2μ/3 it is not our ψ there (they agree only to first order)."""
    import mfem.ser as mfem
    import numpy as np

    from femcheck.adapters import get_adapter
    from femcheck.adapters.lame import lame_parameters

    F = deformation_3d()
    problem = one_cell_at(F, "neo_hookean")
    lam, mu = lame_parameters(problem.material, 3)
    bulk = lam + 2.0 * mu / 3.0
    mfems = mfem.NeoHookeanModel(mu, bulk).EvalW(mfem.DenseMatrix(F))
    J, I1 = np.linalg.det(F), float(np.sum(F * F))
    assert abs(mfems - (0.5 * mu * (J ** (-2 / 3) * I1 - 3) + 0.5 * bulk * (J - 1) ** 2)) \
        <= 1e-12 * mfems
    volume = abs(np.linalg.det(problem.mesh.points[1:] - problem.mesh.points[0])) / 6.0
    ours = get_adapter("reference").solve(problem, {}).strain_energy / volume
    # 4 % apart at this F (J = 1.16): ten orders above ONE_CELL_ROUND_OFF
    assert abs(mfems - ours) > 1e-2 * ours, (mfems, ours)
