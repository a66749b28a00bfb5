"""Element matrices against an independent computation: Bᵀ D B |T| h.

The independent side takes the gradients from D_m⁻¹ (ETH deformation-gradient form: the
rows of D_m⁻¹ are ∇N_1..∇N_d, ∇N_{d+1} is minus their sum), builds the Voigt B matrix and
D = λI_λ + μI_μ. The reference uses the slides' a, b (2D) and the cofactor vectors (3D),
then L, M and P (the dense test oracle slide_element_matrices). Same mathematics by
different arithmetic: agreement to 1e-12 relative (well above the ~1e-15 rounding of a
12×12 product, well below any formula error).
"""

import numpy as np
import pytest
from slide_element_matrices import (
    connection_matrices,
    l_matrix,
    m_matrix,
    permutation_matrix,
)

from femcheck.contracts.geometry import signed_measures
from femcheck.reference import tetrahedron, triangle

LAM, MU = 1.7, 0.9
RNG = np.random.default_rng(12345)


def random_simplices(dim: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n random non-degenerate simplices with positive orientation, as (points, cells)."""
    points = RNG.uniform(-1.0, 1.0, size=(n * (dim + 1), dim))
    cells = np.arange(n * (dim + 1)).reshape(n, dim + 1)
    edges = points[cells[:, 1:]] - points[cells[:, :1]]
    negative = np.linalg.det(edges) < 0
    cells[negative] = cells[negative][:, [1, 0] + list(range(2, dim + 1))]
    return points, cells


def eth_gradients(points, cells):
    """∇N per node from D_m = [X_1−X_{d+1}, …, X_d−X_{d+1}] (columns)."""
    X = points[cells]
    D_m = np.swapaxes(X[:, :-1] - X[:, -1:], 1, 2)
    inverse = np.linalg.inv(D_m)  # rows: ∇N_1 … ∇N_d
    return np.concatenate([inverse, -inverse.sum(axis=1, keepdims=True)], axis=1)


def voigt_B(grads):
    """B (n, n_strain, n_dofs) mapping node-major u to [ε_xx, ε_yy, (ε_zz,) 2ε_yz, 2ε_zx, 2ε_xy]."""
    n, nv, dim = grads.shape
    pairs = {2: [(0, 0), (1, 1), (0, 1)], 3: [(0, 0), (1, 1), (2, 2), (1, 2), (2, 0), (0, 1)]}[dim]
    B = np.zeros((n, len(pairs), nv * dim))
    for row, (p, q) in enumerate(pairs):
        for node in range(nv):
            B[:, row, node * dim + p] += grads[:, node, q]
            if p != q:
                B[:, row, node * dim + q] += grads[:, node, p]
    return B


def voigt_I(dim):
    n_shear = {2: 1, 3: 3}[dim]
    I_lambda = np.zeros((dim + n_shear,) * 2)
    I_lambda[:dim, :dim] = 1.0
    return I_lambda, np.diag([2.0] * dim + [1.0] * n_shear)


def relative_error(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_element_matrices_equal_BtDB(dim):
    points, cells = random_simplices(dim, 50)
    thickness = 0.37 if dim == 2 else 1.0
    J_lambda, J_mu = connection_matrices(points, cells, thickness)
    grads = eth_gradients(points, cells)
    edges = points[cells[:, :-1]] - points[cells[:, -1:]]
    measure = np.abs(np.linalg.det(np.swapaxes(edges, 1, 2)))
    measure /= {2: 2.0, 3: 6.0}[dim]
    B = voigt_B(grads)
    I_lambda, I_mu = voigt_I(dim)
    weight = (measure * thickness)[:, None, None]
    expected_lambda = np.einsum("nsi,st,ntj->nij", B, I_lambda, B) * weight
    expected_mu = np.einsum("nsi,st,ntj->nij", B, I_mu, B) * weight
    assert relative_error(J_lambda, expected_lambda) < 1e-12
    assert relative_error(J_mu, expected_mu) < 1e-12
    D = LAM * I_lambda + MU * I_mu
    expected_K = np.einsum("nsi,st,ntj->nij", B, D, B) * weight
    assert relative_error(LAM * J_lambda + MU * J_mu, expected_K) < 1e-12


@pytest.mark.parametrize("dim", [2, 3])
def test_gradients_are_nodal_delta_and_sum_to_zero(dim):
    points, cells = random_simplices(dim, 20)
    module = triangle if dim == 2 else tetrahedron
    G = module.gradients(points, cells).transpose(2, 1, 0)  # (n_cells, nodes, components)
    # N_i(x_j) − N_i(x_0) = ∇N_i·(x_j − x_0) = δ_ij − δ_i0 for a linear N_i
    X = points[cells]
    differences = np.einsum("nip,njp->nij", G, X - X[:, :1])
    expected = np.eye(dim + 1)[None] - np.eye(dim + 1)[:, :1][None]
    np.testing.assert_allclose(differences, np.broadcast_to(expected, differences.shape),
                               atol=1e-12)  # random O(1) geometry: rounding only
    np.testing.assert_allclose(G.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(G, eth_gradients(points, cells), rtol=1e-10, atol=1e-12)


def test_tetrahedron_volume_sign_and_m_blocks():
    points = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert signed_measures(points, np.array([[0, 1, 2, 3]]))[0] == pytest.approx(1 / 6)
    assert signed_measures(points, np.array([[0, 2, 1, 3]]))[0] == pytest.approx(-1 / 6)
    pts, cells = random_simplices(3, 5)
    a, b, c = tetrahedron.gradient_vectors(pts, cells)
    V = np.abs(signed_measures(pts, cells))
    for e in range(len(cells)):
        L = l_matrix([a[:, e], b[:, e], c[:, e]], V[e])
        M = m_matrix(L, 3)

        def outer(x: np.ndarray, y: np.ndarray, e: int = e) -> np.ndarray:
            return np.outer(x[:, e], y[:, e]) * V[e]

        L_aa, L_bb, L_cc = outer(a, a), outer(b, b), outer(c, c)
        L_ba, L_ca = outer(b, a), outer(c, a)
        # the slides' blocks: M_aa = 2L_aa + L_bb + L_cc, M_ab = L_ba, M_ac = L_ca (1e-12 abs.)
        np.testing.assert_allclose(M[:4, :4], 2 * L_aa + L_bb + L_cc, atol=1e-12)
        np.testing.assert_allclose(M[:4, 4:8], L_ba, atol=1e-12)
        np.testing.assert_allclose(M[:4, 8:], L_ca, atol=1e-12)
        np.testing.assert_allclose(L[4:8, :4], L_ba, atol=1e-12)


@pytest.mark.parametrize("n_vertices, dim", [(3, 2), (4, 3)])
def test_permutation_matrix_reorders_node_major_to_gamma(n_vertices, dim):
    P = permutation_matrix(n_vertices, dim)
    u = np.arange(n_vertices * dim, dtype=float)  # u_{i,j,k} = [u_i, v_i, u_j, v_j, …]
    gamma = P @ u
    expected = np.concatenate([u[p::dim] for p in range(dim)])  # [γ_u; γ_v; (γ_w)]
    np.testing.assert_array_equal(gamma, expected)


@pytest.mark.parametrize("dim", [2, 3])
def test_gradients_do_not_depend_on_the_vertex_order(dim):
    """Δ and V flip sign with the orientation and so do the cofactors: same ∇N per node."""
    points, cells = random_simplices(dim, 10)
    module = triangle if dim == 2 else tetrahedron
    flipped = cells[:, [1, 0] + list(range(2, dim + 1))]
    G, G_flipped = module.gradients(points, cells), module.gradients(points, flipped)
    np.testing.assert_allclose(G_flipped[:, [1, 0] + list(range(2, dim + 1))], G,
                               rtol=1e-12, atol=1e-12)  # random O(1) geometry: rounding only
