"""Property-based tests over random valid meshes (hypothesis).

A mesh is a jittered grid of points in the unit square/cube, Delaunay-triangulated by
scipy and kept only when every simplex has a radius ratio ≥ 0.1 (so round-off, not a
near-degenerate element, sets the tolerances); the material is random (E over 12 decades,
ν in (0, 0.49), a random plane mode in 2D). On every such mesh:

- K is symmetric positive semidefinite with exactly the rigid-body kernel (3 or 6 zero
  eigenvalues, spanned by the rigid-body modes);
- the patch test is exact: a linear field prescribed on the boundary is reproduced inside;
- U = ½ f·u for zero-Dirichlet problems (Clapeyron);
- scikit-fem and the oracle agree in-process to max(1e-10, ε·κ₁(K_ff)).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay

from femcheck.cases.meshes import orient
from femcheck.contracts.geometry import boundary_facets
from femcheck.contracts.problem import BodyForce, Dirichlet, Material, Mesh, PointLoad, Problem
from femcheck.contracts.validation import validate
from femcheck.stress.quality import radius_ratio

MIN_RADIUS_RATIO = 0.1
SETTINGS = dict(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])


@st.composite
def problems(draw, zero_dirichlet_side: bool = True) -> Problem:
    """A random valid Problem: jittered grid, Delaunay, random material, loads."""
    dim = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(2, 4) if dim == 2 else st.integers(2, 3))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    axes = [np.linspace(0.0, 1.0, n + 1)] * dim
    points = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    interior = np.all((points > 0) & (points < 1), axis=1)
    points[interior] += rng.uniform(-0.3, 0.3, (interior.sum(), dim)) / n  # boundary stays flat
    cells = Delaunay(points).simplices
    assume(len(cells) > 0 and radius_ratio(points, cells).min() >= MIN_RADIUS_RATIO)
    cells = orient(points, cells)
    facets = boundary_facets(cells, len(points))
    on_left = np.all(points[facets][..., 0] == 0.0, axis=1)
    boundaries = {"boundary": facets, "left": facets[on_left]}
    plane = draw(st.sampled_from(["strain", "stress"])) if dim == 2 else None
    E = 10.0 ** draw(st.floats(-3.0, 9.0))
    nu = draw(st.floats(0.01, 0.49))
    force = rng.standard_normal(dim)
    problem = Problem(
        name="random", level=0, mesh=Mesh(points, cells, boundaries),
        material=Material(E=E, nu=nu, plane=plane),
        dirichlet=(Dirichlet("left", tuple(range(dim))),),
        body_forces=(BodyForce(force),),
        point_loads=(PointLoad(int(np.argmax(points[:, 0])), rng.standard_normal(dim)),))
    validate(problem)
    return problem


def _stiffness(problem: Problem) -> np.ndarray:
    from femcheck.reference import stiffness_matrix

    return stiffness_matrix(problem).toarray()


@settings(**SETTINGS)
@given(problems())
def test_stiffness_is_symmetric_semidefinite_with_the_rigid_kernel(problem):
    from femcheck.contracts.rigid_modes import rigid_body_modes

    K = _stiffness(problem)
    scale = np.abs(K).max()
    # assembled from symmetric element matrices: symmetric to the last bits
    assert np.abs(K - K.T).max() <= 1e-14 * scale
    eigenvalues = np.linalg.eigvalsh(K)
    n_rigid = {2: 3, 3: 6}[problem.dim]
    largest = eigenvalues[-1]
    # a rounding-size zero eigenvalue is ~ε·λ_max; elements with radius ratio ≥ 0.1 on a
    # mesh of ≤ 64 cells keep the smallest elastic one above 1e-6·λ_max (measured ≥ 1e-3)
    assert eigenvalues[0] >= -1e-12 * largest
    assert np.sum(eigenvalues <= 1e-10 * largest) == n_rigid
    assert eigenvalues[n_rigid] >= 1e-6 * largest
    modes = rigid_body_modes(problem.mesh.points)
    assert np.abs(K @ modes).max() <= 1e-12 * scale * np.abs(modes).max()


@settings(**SETTINGS)
@given(problems(), st.integers(0, 2**31 - 1))
def test_patch_test_is_exact(problem, seed):
    from femcheck import reference

    rng = np.random.default_rng(seed)
    dim = problem.dim
    offset, gradient = rng.standard_normal(dim), rng.standard_normal((dim, dim))
    linear = problem.mesh.points @ gradient.T + offset
    patch = Problem(name="patch", level=0, mesh=problem.mesh, material=problem.material,
                    dirichlet=(Dirichlet("boundary", tuple(range(dim)), linear),))
    u = reference.solve(patch).displacement
    # P1 contains every linear field; a direct solve reproduces it to round-off × κ
    assert np.abs(u - linear).max() <= 1e-10 * np.abs(linear).max()


@settings(**SETTINGS)
@given(problems())
def test_strain_energy_is_half_the_external_work(problem):
    from femcheck import reference

    solution = reference.solve(problem)
    # Clapeyron for zero Dirichlet values: ½uᵀKu = ½fᵀu, since Ku = f on the free dofs and
    # u = 0 on the constrained ones; round-off × κ
    energy = solution.strain_energy
    assert abs(energy - 0.5 * solution.external_work) <= 1e-10 * abs(energy)


@settings(**SETTINGS)
@given(problems())
def test_skfem_agrees_with_the_oracle(problem):
    from femcheck import reference
    from femcheck.adapters.skfem_adapter import SkfemAdapter
    from femcheck.compare import compare_fields, relative_difference
    from femcheck.roundoff import roundoff_tolerance

    oracle = reference.solve(problem)
    candidate = SkfemAdapter().solve(problem, {"solver": "direct"})
    tolerance, _ = roundoff_tolerance(problem)  # max(1e-10, ε·κ₁): identical discretisation
    assert compare_fields(candidate.displacement, oracle.displacement).max_relative <= tolerance
    assert relative_difference(candidate.strain_energy, oracle.strain_energy) <= tolerance


def test_a_wrong_plane_mode_is_caught_by_the_agreement_property():
    """Negative: the same comparison flags an adapter solving plane stress for plane strain."""
    from femcheck import reference
    from femcheck.adapters.skfem_adapter import SkfemAdapter
    from femcheck.compare import compare_fields

    points = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.4, 0.6]], float)
    cells = orient(points, Delaunay(points).simplices)
    facets = boundary_facets(cells, len(points))
    left = facets[np.all(points[facets][..., 0] == 0.0, axis=1)]
    problem = Problem(name="random", level=0, mesh=Mesh(points, cells, {"left": left}),
                      material=Material(E=1.0, nu=0.3, plane="strain"),
                      dirichlet=(Dirichlet("left", (0, 1)),),
                      body_forces=(BodyForce(np.array([1.0, -1.0])),))
    oracle = reference.solve(problem)
    wrong = SkfemAdapter().solve(problem, {"solver": "direct", "plane": "stress"})
    # plane stress is softer by O(ν²) ≈ 10 %: far above any round-off tolerance
    assert compare_fields(wrong.displacement, oracle.displacement).max_relative > 1e-3
