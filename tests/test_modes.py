"""reference.modes: natural frequencies of the slender cantilever against Euler–Bernoulli
theory and against scikit-fem's own K and M; the lumped/consistent ordering.

Measured (ω/ω_EB − 1 in %, consistent mass, L/D = 20, ny = 2·2^ℓ cells across the depth):

    level  dofs    mode 1   mode 2   mode 3
    0      246     36.2     34.1     31.0      P1 triangles lock in bending
    1      810     10.1      8.8      6.8
    2      2898     2.54     1.36    −0.44
    3      10914    0.54    −0.61    −2.36
    4      42306    0.03    −1.11    −2.85

Successive differences shrink by 3.4, 3.8, 3.9 (observed order → 2, the P1 eigenvalue
rate). The limit is the 2D-elasticity beam, not Euler–Bernoulli: shear flexibility and
rotary inertia (Timoshenko) lower ω_n by about ½(β_nL)²(r/L)²(1 + E/κG), r² = D²/12,
κ = 5/6: 0.15, 0.95, 2.65 % for modes 1-3, which is where the extrapolated values land
(−0.14, −1.28, −3.0 %).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from femcheck import cases, reference
from femcheck.cases.dynamic_scenes import CANTILEVER_BETA_L, euler_bernoulli_frequencies
from femcheck.reference.dynamics import dynamic_system
from femcheck.reference.modes import natural_frequencies

LEVELS = (0, 1, 2, 3, 4)


@functools.lru_cache(maxsize=None)
def beam(level: int):
    return cases.build("slender_cantilever", level)


@functools.lru_cache(maxsize=None)
def omega(level: int, mass: str = "consistent") -> np.ndarray:
    return natural_frequencies(beam(level), 3, mass).omega


def exact() -> np.ndarray:
    p = beam(0).params
    return euler_bernoulli_frequencies(L=p["L"], D=p["D"], E=p["E"], rho=p["rho"])


def timoshenko_correction() -> np.ndarray:
    """First-order relative lowering of ω_n by shear and rotary inertia (see the docstring)."""
    p = beam(0).params
    shear_ratio = 2 * (1 + p["nu"]) / (5 / 6)  # E/(κG)
    slenderness = p["D"] ** 2 / 12 / p["L"] ** 2  # (r/L)²
    return 0.5 * np.asarray(CANTILEVER_BETA_L[:3]) ** 2 * slenderness * (1 + shear_ratio)


def test_beta_roots_solve_the_cantilever_frequency_equation():
    beta = np.asarray(CANTILEVER_BETA_L)
    # cos βL cosh βL = −1, evaluated in the relative form 1 + cos·cosh; rounding of cosh(11)
    # (≈ 3e4) times 1e-15 bounds it
    residual = 1 + np.cos(beta) * np.cosh(beta)
    assert np.abs(residual).max() <= 1e-10


def test_consistent_frequencies_decrease_with_refinement_at_order_two():
    values = np.array([omega(level) for level in LEVELS])
    # nested meshes (each level halves every cell) and consistent mass: Rayleigh–Ritz on a
    # growing space, so every eigenvalue can only decrease
    assert np.all(np.diff(values, axis=0) < 0)
    differences = -np.diff(values, axis=0)
    order = np.log2(differences[:-1] / differences[1:])  # h halves per level
    # P1 eigenvalues converge at O(h²); measured orders 1.97 (levels 2-4), 1.92 (1-3) and,
    # pre-asymptotic on the coarse locking meshes, 1.77 (0-2): band ±0.15 around 2 on the finest
    assert np.all(np.abs(order[-1] - 2.0) <= 0.15), order
    assert np.all(order[-1] > order[0])  # approaching the asymptotic rate from below


def test_frequencies_approach_euler_bernoulli_less_the_timoshenko_correction():
    finest, previous = omega(LEVELS[-1]), omega(LEVELS[-2])
    extrapolated = finest - (previous - finest) / 3  # Richardson, order 2
    error = extrapolated / exact() - 1
    correction = timoshenko_correction()
    # below Euler–Bernoulli (shear and rotary inertia only soften), by the first-order
    # Timoshenko estimate within ±40 % (higher-order terms and the 2D clamp, which is not a
    # beam clamp; measured ratios 0.9, 1.35, 1.13)
    assert np.all(error < 0)
    np.testing.assert_allclose(-error, correction, rtol=0.4)
    # the finest mesh itself is within a few % of Euler–Bernoulli (measured 0.03, 1.1, 2.9 %)
    assert np.all(np.abs(finest / exact() - 1) <= 0.035)
    # negative: the coarse, locking mesh is far off (measured 31 – 36 %)
    assert np.all(omega(0) / exact() - 1 > 0.25)


@pytest.mark.parametrize("level", LEVELS[:4])
def test_lumped_frequencies_lie_below_consistent(level):
    # per P1 element M_lumped − M_consistent = ρ|T|/((d+1)(d+2))·(graph Laplacian of the
    # simplex) ⊗ I, positive semi-definite, so by Courant–Fischer ω_lumped,k ≤ ω_consistent,k
    lumped, consistent = omega(level, "lumped"), omega(level)
    assert np.all(lumped < consistent)
    assert np.all(consistent / lumped - 1 < 0.01)  # the same K: close (measured ≤ 0.75 %, level 0)


def test_modes_are_mass_orthonormal_eigenvectors_fixed_at_the_clamp():
    problem = beam(1)
    modes = natural_frequencies(problem, 4)
    system = dynamic_system(problem)
    phi = modes.shapes.reshape(4, -1)
    # eigsh's Lanczos vectors: orthonormal to ~1e-14
    np.testing.assert_allclose(phi @ system.M @ phi.T, np.eye(4), rtol=0, atol=1e-12)
    residual = system.K @ phi.T - (system.M @ phi.T) * modes.omega**2
    free = system.free
    # relative to ‖Kφ‖: rounding in the shift-invert solve only
    assert np.abs(residual[free]).max() <= 1e-9 * np.abs(system.K @ phi.T).max()
    clamped = problem.mesh.boundary_nodes("clamped")
    assert np.all(modes.shapes[:, clamped] == 0.0)
    np.testing.assert_allclose(modes.frequencies, modes.omega / (2 * np.pi), rtol=1e-15)


# --- against scikit-fem's own assembly -------------------------------------------------------

def skfem_lowest_omegas(problem, k: int = 3) -> np.ndarray:
    """ω from scikit-fem's K (the adapter's assembly) and its own mass BilinearForm."""
    import skfem
    from skfem.helpers import dot

    from femcheck.adapters.skfem_adapter import assemble, skfem_mesh, vector_element

    system = assemble(problem)
    basis = skfem.Basis(skfem_mesh(problem), vector_element(problem.dim), intorder=2)

    @skfem.BilinearForm
    def mass(u, v, w):
        return dot(u, v)

    M = problem.material.rho * problem.material.thickness * skfem.asm(mass, basis)
    free = np.setdiff1d(np.arange(basis.N), system.constrained)
    values = spla.eigsh(system.K[free][:, free].tocsc(), k, M[free][:, free].tocsc(), sigma=0,
                        which="LM")[0]
    return np.sqrt(np.sort(values))


def rounding_sensitivity(problem, modes) -> np.ndarray:
    """|δω/ω| if every entry of K moves by one rounding unit: ε φᵀ|K|φ / (2 φᵀKφ).

    A slender beam's bending energy is a tiny difference of large element terms, so its
    lowest ω is this sensitive to how K's entries were rounded (measured 2e-10, 1.3e-9,
    6e-9 for mode 1 at levels 0, 1, 2; two correct assemblies differ by about a quarter of it).
    """
    K = reference.stiffness_matrix(problem)
    phi = modes.shapes.reshape(len(modes.omega), -1)
    energy = np.einsum("ki,ki->k", phi, (K @ phi.T).T)
    absolute = np.einsum("ki,ki->k", phi, (abs(K) @ phi.T).T)
    return np.finfo(float).eps * absolute / (2 * energy)


@pytest.mark.parametrize("name, level", [("report5_block", 1), ("slender_cantilever", 0),
                                         ("slender_cantilever", 2)])
def test_frequencies_match_scikit_fem(name, level):
    problem = cases.build(name, level)
    modes = natural_frequencies(problem, 3)
    relative = np.abs(modes.omega / skfem_lowest_omegas(problem) - 1)
    # identical discretisation solved to machine precision: 1e-10, or the rounding
    # sensitivity of these ω where that is larger (the slender beam's mode 1)
    tolerance = np.maximum(1e-10, rounding_sensitivity(problem, modes))
    assert np.all(relative <= tolerance), (relative, tolerance)
    if name == "report5_block":  # a stocky body: well conditioned, 1e-10 holds outright
        assert np.all(relative <= 1e-10)
    # negative: lumped mass is a different discretisation and the check sees it
    lumped = natural_frequencies(problem, 3, "lumped").omega
    assert np.abs(lumped / skfem_lowest_omegas(problem) - 1).max() > 1e3 * tolerance.max()


# --- bad input -------------------------------------------------------------------------------

def test_bad_input_is_named():
    problem = beam(0)
    with pytest.raises(ValueError, match="n_modes = 0"):
        natural_frequencies(problem, 0)
    with pytest.raises(ValueError, match="sigma = 1.0"):
        natural_frequencies(problem, 2, sigma=1.0)
    with pytest.raises(ValueError, match="mass must be 'consistent' or 'lumped'"):
        natural_frequencies(problem, 2, mass="diagonal")


def test_a_free_body_needs_a_negative_shift():
    from dataclasses import replace

    free = replace(beam(0), dirichlet=())  # no clamp: three rigid-body modes
    with pytest.raises(ValueError, match="free to move rigidly"):
        natural_frequencies(free, 4)
    modes = natural_frequencies(free, 4, sigma=-1e-3)
    # three zero frequencies (rounding: ω² ~ 1e-13 of the first elastic ω² → ω ≲ 1e-6·ω₄)
    assert np.all(modes.omega[:3] <= 1e-5 * modes.omega[3])
    assert modes.omega[3] > 0.01
