"""The Dirichlet systems against their definitions, written as products (the test oracle).

elimination_system zeroes entries in K's CSR data instead of forming diag(free)·K·diag(free)
+ s·diag(constrained); lagrange_system is scipy's bmat of the blocks. Both must be the very
same matrices as the definitions: the same entries and the same values to the bit (each
value is either K's, 0 or s: no arithmetic that could round differently).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from femcheck.contracts.problem import Dirichlet, Material, Problem, Traction
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference.assembly import stiffness_matrix
from femcheck.reference.constraints import constraint_scale, elimination_system, stiffness_product
from femcheck.reference.loads import external_force
from femcheck.reference.samples import box_mesh, rectangle_mesh


def by_products(K, f, dofs, values, scale):
    n = K.shape[0]
    free = np.ones(n)
    free[dofs] = 0.0
    keep = sp.diags(free)
    K_mod = (keep @ K @ keep + sp.diags(scale * (1.0 - free))).tocsr()
    prescribed = np.zeros(n)
    prescribed[dofs] = values
    rhs = f - K @ prescribed
    rhs[dofs] = scale * values
    return K_mod, rhs


def problems():
    mesh = rectangle_mesh(5, 4, (2.0, 1.0), jitter=0.2, seed=1)
    values = np.tile([0.01, -0.02], (mesh.n_nodes, 1))
    yield Problem("2d, nonzero values", 0, mesh, Material(E=3.0, nu=0.3, plane="strain"),
                  dirichlet=(Dirichlet("left", (0, 1), values), Dirichlet("bottom", (1,), values)),
                  tractions=(Traction("right", [0.1, 0.0]),))
    mesh = box_mesh(3, 2, 2, jitter=0.2, seed=2)
    yield Problem("3d, zero values", 0, mesh, Material(E=2.0, nu=0.25),
                  dirichlet=(Dirichlet("left", (0, 1, 2)),),
                  tractions=(Traction("right", [0.0, 0.0, -0.1]),))


@pytest.mark.parametrize("problem", list(problems()), ids=lambda p: p.name)
def test_elimination_system_is_the_definition_to_the_bit(problem):
    K, f = stiffness_matrix(problem), external_force(problem)
    dofs, values = constrained_dofs(problem)
    scale = constraint_scale(K)
    K_before = K.copy()
    K_mod, rhs = elimination_system(K, f, dofs, values, scale)
    expected, expected_rhs = by_products(K, f, dofs, values, scale)
    expected.sort_indices()
    np.testing.assert_array_equal(K_mod.indptr, expected.indptr)
    np.testing.assert_array_equal(K_mod.indices, expected.indices)
    np.testing.assert_array_equal(K_mod.data, expected.data)
    np.testing.assert_array_equal(rhs, expected_rhs)
    assert (K != K_before).nnz == 0  # K itself is left as it was


def test_a_constrained_dof_without_a_stored_diagonal_still_gets_s():
    K = sp.csr_matrix(np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, 0.0], [0.0, 0.0, 0.0]]))
    K.eliminate_zeros()  # row 2 stores nothing
    K_mod, rhs = elimination_system(K, np.zeros(3), np.array([0, 2]), np.array([0.5, 0.0]), 4.0)
    np.testing.assert_array_equal(K_mod.toarray(), [[4.0, 0, 0], [0, 2.0, 0], [0, 0, 4.0]])
    np.testing.assert_array_equal(rhs, [2.0, 0.5, 0.0])  # s·ū on row 0, −K[1, 0]·ū on row 1


@pytest.mark.parametrize("problem", list(problems()), ids=lambda p: p.name)
def test_elimination_in_k_own_arrays_is_the_same_system(problem):
    K, f = stiffness_matrix(problem), external_force(problem)
    dofs, values = constrained_dofs(problem)
    scale = constraint_scale(K)
    expected, expected_rhs = elimination_system(K, f, dofs, values, scale)
    K_mod, rhs = elimination_system(K, f, dofs, values, scale, overwrite_K=True)
    assert K_mod is K  # formed in place: no second matrix
    for array in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(K_mod, array), getattr(expected, array))
    np.testing.assert_array_equal(rhs, expected_rhs)


@pytest.mark.parametrize("problem", list(problems()), ids=lambda p: p.name)
def test_stiffness_product_recovers_k_u_from_the_eliminated_system(problem):
    K, f = stiffness_matrix(problem), external_force(problem)
    dofs, values = constrained_dofs(problem)
    rows = K[dofs]
    K_mod, _ = elimination_system(K, f, dofs, values, constraint_scale(K))
    u = np.random.default_rng(4).standard_normal(K.shape[0])  # non-zero at the constrained dofs
    # the same products summed in another order: round-off of the largest term
    tolerance = 1e-14 * np.abs(K).max() * np.abs(u).max()
    np.testing.assert_allclose(stiffness_product(K_mod, rows, dofs, u), K @ u, rtol=0,
                               atol=tolerance)
    u[dofs] = 0.0  # zero there: every term is one K @ u sums, so the same bits
    np.testing.assert_array_equal(stiffness_product(K_mod, rows, dofs, u), K @ u)
    wrong = stiffness_product(K_mod, rows[::-1], dofs, u)  # rows of other dofs: caught
    assert np.abs(wrong - K @ u).max() > 1e3 * tolerance
