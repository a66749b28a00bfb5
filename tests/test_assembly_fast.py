"""The fast assembly (reference.sparsity + reference.assembly) against a straightforward one.

The straightforward assembly kept here sums the dense element matrices of the test oracle
slide_element_matrices (J^λ = PᵀLP, J^μ = PᵀMP by explicit products, as on the slides)
into a dense matrix with np.add.at: no node pairs, no cache, no block tricks. The two
share only the gradients (tested against the ETH D_m⁻¹ form in test_reference_elements).
scikit-fem's assembly is a second, independent check. No timing here:
benchmarks/stiffness_assembly.py measures.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from slide_element_matrices import connection_matrices, element_stiffness

from femcheck.cases.meshes import box
from femcheck.contracts.problem import Material, Mesh, Problem
from femcheck.reference import assembly, elements, simplex, sparsity
from femcheck.reference.material import cross_section
from femcheck.reference.samples import box_mesh, interval_mesh, rectangle_mesh

# Both sides sum the same products in different orders, from gradients computed by
# different (algebraically equal) formulas: rounding only, ~1e-15 of the largest entry.
RTOL = 1e-12


def problems():
    yield Problem("rod", 0, interval_mesh(6, 2.0), Material(E=3.0, nu=0.0, thickness=0.4, rho=2.0))
    yield Problem("plane-stress", 0, rectangle_mesh(5, 4, (2.0, 1.5), jitter=0.3, seed=3),
                  Material(E=2.0, nu=0.3, plane="stress", thickness=0.3, rho=2.5))
    yield Problem("plane-strain", 0, rectangle_mesh(3, 4, jitter=0.25, seed=5),
                  Material(E=1.5, nu=0.45, plane="strain", thickness=1.0, rho=1.0))
    yield Problem("box", 0, box_mesh(3, 2, 2, (1.0, 1.5, 0.5), jitter=0.25, seed=9),
                  Material(E=2.0, nu=0.3, rho=2.5))
    yield Problem("five-tet box", 0, box(2, 3, 2, pattern="five"),
                  Material(E=1.0, nu=0.25, rho=1.0))


PROBLEMS = list(problems())
IDS = [p.name for p in PROBLEMS]
ELASTIC = [p for p in PROBLEMS if p.dim > 1]


def dense_assembly(element_matrices: np.ndarray, cells: np.ndarray, n_nodes: int) -> np.ndarray:
    """Σ_e element matrices at the node-major dofs of each cell, into a dense array."""
    dim = element_matrices.shape[1] // cells.shape[1]
    dofs = (cells[:, :, None] * dim + np.arange(dim)).reshape(len(cells), -1)
    dense = np.zeros((n_nodes * dim, n_nodes * dim))
    np.add.at(dense, (dofs[:, :, None], dofs[:, None, :]), element_matrices)
    return dense


def straightforward(problem: Problem, which: str) -> np.ndarray:
    """Dense K, J^λ, J^μ or M of ``problem`` from the test oracle's element matrices."""
    mesh, material = problem.mesh, problem.material
    c = cross_section(material, mesh.dim)
    if which == "K":
        element = element_stiffness(mesh.points, mesh.cells, material)
    elif which in ("J_lambda", "J_mu"):
        element = connection_matrices(mesh.points, mesh.cells, c)[which == "J_mu"]
    else:
        nv = mesh.cells.shape[1]
        measure = elements.measures(mesh.points, mesh.cells)
        scalar = simplex.scalar_mass(material.rho * c * measure, nv)
        element = np.einsum("nij,pq->nipjq", scalar, np.eye(mesh.dim)).reshape(
            mesh.n_cells, nv * mesh.dim, nv * mesh.dim)
    return dense_assembly(element, mesh.cells, mesh.n_nodes)


def fast(problem: Problem, which: str) -> sp.csr_matrix:
    if which == "K":
        return assembly.stiffness_matrix(problem)
    if which == "M":
        return assembly.mass_matrix(problem)
    J_lambda, J_mu = assembly.partial_connection_matrices(problem)
    return J_lambda if which == "J_lambda" else J_mu


def assert_matches(matrix: sp.spmatrix, expected: np.ndarray) -> None:
    scale = np.abs(expected).max()
    difference = np.abs(matrix.toarray() - expected).max()
    assert difference <= RTOL * scale, f"max difference {difference:.3e} vs scale {scale:.3e}"


@pytest.mark.parametrize("problem", PROBLEMS, ids=IDS)
@pytest.mark.parametrize("which", ["K", "M"])
def test_stiffness_and_mass_match_the_straightforward_assembly(problem, which):
    assert_matches(fast(problem, which), straightforward(problem, which))


@pytest.mark.parametrize("problem", ELASTIC, ids=[p.name for p in ELASTIC])
@pytest.mark.parametrize("which", ["J_lambda", "J_mu"])
def test_partial_connection_matrices_match(problem, which):
    assert_matches(fast(problem, which), straightforward(problem, which))


@pytest.mark.parametrize("problem", PROBLEMS, ids=IDS)
def test_structure_is_that_of_coo_to_csr(problem):
    """Same stored entries (explicit zeros included), sorted, as COO → CSR of the elements."""
    mesh = problem.mesh
    elementwise = assembly.assemble(
        element_stiffness(mesh.points, mesh.cells, problem.material),
        assembly.element_dofs(mesh.cells, mesh.dim), problem.n_dofs)
    K = assembly.stiffness_matrix(problem)
    assert K.has_sorted_indices
    np.testing.assert_array_equal(K.indptr, elementwise.indptr)
    np.testing.assert_array_equal(K.indices, elementwise.indices)


@pytest.mark.parametrize("problem", PROBLEMS, ids=IDS)
def test_matrices_are_exactly_symmetric(problem):
    # mirrored blocks read the very numbers of the upper ones: symmetric to the bit
    for which in ("K", "M") + (("J_lambda", "J_mu") if problem.dim > 1 else ()):
        matrix = fast(problem, which)
        assert (matrix != matrix.T).nnz == 0, which


def test_stiffness_matches_scikit_fem():
    skfem = pytest.importorskip("skfem")
    from skfem.helpers import dot
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    for problem in (PROBLEMS[2], PROBLEMS[3]):  # plane strain 2D, 3D (skfem's λ is the 3D one)
        mesh = problem.mesh
        mesh_type = {2: skfem.MeshTri, 3: skfem.MeshTet}[mesh.dim]
        scalar = {2: skfem.ElementTriP1, 3: skfem.ElementTetP1}[mesh.dim]()
        basis = skfem.Basis(mesh_type(mesh.points.T.copy(), mesh.cells.T.copy()),
                            skfem.ElementVector(scalar))
        order = basis.nodal_dofs.T.ravel()  # (node, component) → skfem dof
        K = skfem.asm(linear_elasticity(*lame_parameters(problem.material.E, problem.material.nu)),
                      basis).toarray()[np.ix_(order, order)]
        M = skfem.asm(skfem.BilinearForm(lambda u, v, w: problem.material.rho * dot(u, v)),
                      basis).toarray()[np.ix_(order, order)]
        assert_matches(assembly.stiffness_matrix(problem), K)
        assert_matches(assembly.mass_matrix(problem), M)


def test_a_wrong_j_mu_is_caught():
    """J^μ without the transpose, J^λ + tr(J^λ)I, is wrong on a jittered mesh: caught."""
    problem = PROBLEMS[3]
    pattern, j_lambda, j_mu = assembly.partial_connection_blocks(problem.mesh)
    wrong = j_lambda.copy()
    trace = np.trace(j_lambda, axis1=0, axis2=1)
    for p in range(3):
        wrong[p, p] += trace
    with pytest.raises(AssertionError):
        assert_matches(pattern.to_csr(wrong), straightforward(problem, "J_mu"))
    assert_matches(pattern.to_csr(j_mu), straightforward(problem, "J_mu"))


def test_result_does_not_depend_on_the_vertex_order_within_cells():
    problem = PROBLEMS[3]
    rng = np.random.default_rng(1)
    local = rng.permuted(np.tile(np.arange(4), (problem.mesh.n_cells, 1)), axis=1)
    shuffled = np.take_along_axis(problem.mesh.cells, local, axis=1)
    assert (shuffled != problem.mesh.cells).any()
    reordered = Problem("shuffled", 0, Mesh(problem.mesh.points, shuffled), problem.material)
    assert_matches(assembly.stiffness_matrix(reordered), straightforward(problem, "K"))


def test_unused_node_gets_an_empty_row_as_with_coo():
    base = PROBLEMS[1]
    points = np.vstack([base.mesh.points, [[5.0, 5.0]]])  # a node no cell uses
    problem = Problem("extra node", 0, Mesh(points, base.mesh.cells), base.material)
    K = assembly.stiffness_matrix(problem)
    assert K.shape == (problem.n_dofs, problem.n_dofs)
    assert K[-2:].nnz == 0 and K[:, -2:].nnz == 0
    assert_matches(K, straightforward(problem, "K"))


@pytest.mark.parametrize("problem", PROBLEMS, ids=lambda p: p.name)
def test_diagonal_from_the_blocks_is_the_matrix_diagonal_to_the_bit(problem):
    pattern, blocks = assembly.stiffness_blocks(problem)
    np.testing.assert_array_equal(pattern.diagonal(blocks), pattern.to_csr(blocks).diagonal())


def test_diagonal_of_an_unused_node_is_zero_and_a_wrong_one_is_caught():
    base = PROBLEMS[1]
    points = np.vstack([base.mesh.points[:1], [[5.0, 5.0]], base.mesh.points[1:]])
    cells = np.where(base.mesh.cells > 0, base.mesh.cells + 1, 0)  # node 1: used by no cell
    problem = Problem("unused node 1", 0, Mesh(points, cells), base.material)
    pattern, blocks = assembly.stiffness_blocks(problem)
    diagonal = pattern.diagonal(blocks)
    assert np.all(diagonal[2:4] == 0.0) and np.all(diagonal[:2] > 0) and np.all(diagonal[4:] > 0)
    np.testing.assert_array_equal(diagonal, pattern.to_csr(blocks).diagonal())
    wrong = blocks.copy()
    wrong[0, 1, 0] += 1.0  # an off-diagonal component of a diagonal block
    assert np.array_equal(pattern.diagonal(wrong), diagonal)
    wrong[1, 1, 0] *= 1.0 + 1e-15  # a diagonal component
    assert not np.array_equal(pattern.diagonal(wrong), diagonal)


def test_pattern_is_cached_by_content_and_not_shared_with_results():
    problem = PROBLEMS[3]
    mesh = problem.mesh
    first = assembly.mesh_pattern(mesh)
    assert assembly.mesh_pattern(Mesh(mesh.points, mesh.cells.copy())) is first  # same content
    K = assembly.stiffness_matrix(problem)
    K.indices[:] = 0  # a caller scribbling on its matrix must not corrupt the cache
    assert_matches(assembly.stiffness_matrix(problem), straightforward(problem, "K"))

    edited = mesh.cells.copy()
    edited[[0, 1]] = edited[[1, 0]]  # same cells, different order: a different pattern
    assert assembly.mesh_pattern(Mesh(mesh.points, edited)) is not first
    cells = mesh.cells.copy()
    moving = Problem("edited", 0, Mesh(mesh.points, cells), problem.material)
    before = assembly.stiffness_matrix(moving)
    cells[0, [2, 3]] = cells[0, [3, 2]]  # edited in place: the hash sees it
    cells[0, 0] = int(np.setdiff1d(np.arange(mesh.n_nodes), cells[0])[0])
    after = assembly.stiffness_matrix(moving)
    assert_matches(after, straightforward(moving, "K"))
    assert abs(after - before).max() > 1e-3 * abs(before).max()


def test_gradients_and_measures_share_one_signed_measure():
    for problem in (PROBLEMS[0], PROBLEMS[1], PROBLEMS[3]):
        mesh = problem.mesh
        G, measure = elements.gradients_and_measures(mesh.points, mesh.cells)
        # the same formulas with the measure passed in or recomputed: identical bits
        np.testing.assert_array_equal(G, elements.gradients(mesh.points, mesh.cells))
        np.testing.assert_array_equal(measure, elements.measures(mesh.points, mesh.cells))


def test_gradients_and_measures_in_chunks_and_into_given_arrays_are_the_same_bits(monkeypatch):
    mesh = PROBLEMS[3].mesh
    G, measure = elements.gradients_and_measures(mesh.points, mesh.cells)
    monkeypatch.setattr(elements, "CHUNK_CELLS", 7)  # several chunks, the last one short
    assert mesh.n_cells > 2 * 7 and mesh.n_cells % 7
    out = (np.full_like(G, np.nan), np.full_like(measure, np.nan))
    returned = elements.gradients_and_measures(mesh.points, mesh.cells, out=out)
    assert returned[0] is out[0] and returned[1] is out[1]
    np.testing.assert_array_equal(out[0], G)
    np.testing.assert_array_equal(out[1], measure)


def test_l_block_and_m_from_l_are_the_slides_blocks_of_each_element():
    """Per element, the running path's blocks equal the dense L and M of the test oracle."""
    from slide_element_matrices import l_matrix, m_matrix

    mesh = PROBLEMS[3].mesh
    G, measure = elements.gradients_and_measures(mesh.points, mesh.cells)
    a, b = simplex.local_pairs(4)
    L = np.stack([np.stack([simplex.l_block(G[p] * measure, G[q]) for q in range(3)])
                  for p in range(3)])  # (3, 3, n_pairs, n_cells)
    M = simplex.m_from_l(L)
    for e in (0, mesh.n_cells // 2, mesh.n_cells - 1):
        dense_L = l_matrix([G[p, :, e] for p in range(3)], measure[e])
        dense_M = m_matrix(dense_L, 3)
        for p in range(3):
            for q in range(3):
                # the same products, one by one or batched: identical up to one rounding
                scale = np.abs(dense_M).max()
                np.testing.assert_allclose(L[p, q, :, e], dense_L[p * 4 + a, q * 4 + b],
                                           rtol=0, atol=1e-15 * scale)
                np.testing.assert_allclose(M[p, q, :, e], dense_M[p * 4 + a, q * 4 + b],
                                           rtol=0, atol=1e-14 * scale)


@pytest.mark.parametrize("cells, culprit", [
    (np.array([[0, 1, 2], [1, 3, 9]]), "cell 1 has node indices [1, 3, 9] outside 0..3"),
    (np.array([[0, 1, 2], [1, 3, 1]]), "cell 1 repeats a node: [1, 3, 1]"),
    (np.array([[0.0, 1.0, 2.0]]), "integer node indices"),
])
def test_bad_cells_name_the_culprit(cells, culprit):
    with pytest.raises(ValueError, match=culprit.replace("[", r"\[").replace("]", r"\]")):
        sparsity.build_pattern(cells, n_nodes=4, dim=2)


def test_blocks_of_the_wrong_shape_are_refused():
    pattern = assembly.mesh_pattern(PROBLEMS[1].mesh)
    with pytest.raises(ValueError, match="blocks of shape"):
        pattern.to_csr(np.zeros((3, 3, pattern.n_blocks)))


@pytest.mark.parametrize("dim", [2, 3])
def test_lame_combination_in_place_is_mu_m_plus_lambda_l_to_the_bit(dim):
    rng = np.random.default_rng(3)
    L = rng.standard_normal((dim, dim, 50))
    lam, mu = 1.7e7, 0.6e7
    expected = mu * simplex.m_from_l(L) + lam * L
    combined = simplex.lame_combination(L.copy(), lam, mu)
    np.testing.assert_array_equal(combined, expected)
    swapped = simplex.lame_combination(L.copy(), mu, lam)  # λ and μ exchanged: caught
    assert not np.allclose(swapped, expected, rtol=1e-3)


@pytest.mark.parametrize("problem", PROBLEMS, ids=IDS)
def test_matrix_built_in_chunks_of_block_rows_is_the_same_bits(problem, monkeypatch):
    pattern, blocks = assembly.stiffness_blocks(problem)
    whole = pattern.to_csr(blocks)
    monkeypatch.setattr(sparsity, "ROWS_PER_CHUNK", 3)  # several chunks, the last one short
    assert problem.mesh.n_nodes > 2 * 3
    chunked = pattern.to_csr(blocks)
    for array in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(chunked, array), getattr(whole, array))
