"""Tests of femcheck.diagnosis: inject one known mistake, expect it named; noise, nothing.

The "reference" field is the exact Timoshenko cantilever (plane stress, end shear load)
evaluated at the nodes of a structured triangulation, or a pure-bending field on a
structured tetrahedral box in 3D. Each candidate adds exactly one mistake's signature.
"""

import numpy as np
import pytest
import scipy.sparse.linalg

from femcheck.contracts.problem import Dirichlet, Material, Mesh, Problem, Traction
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.diagnosis import diagnose

LENGTH, DEPTH, LOAD, E, NU = 10.0, 2.0, 1.0, 1000.0, 0.3
# Least squares on exactly injected patterns: only round-off remains (fields are O(1)).
ROUNDOFF = 1e-10


def split_quads(node: np.ndarray) -> np.ndarray:
    """Triangles (a, b, c), (a, c, d) of every quad a b c d of a 2D grid of node numbers."""
    a, b = node[:-1, :-1].ravel(), node[1:, :-1].ravel()
    c, d = node[1:, 1:].ravel(), node[:-1, 1:].ravel()
    return np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def rectangle_mesh(nx: int, ny: int) -> Mesh:
    """[0, L] × [−D/2, D/2] in nx × ny squares, each cut by its right diagonal."""
    x, y = np.meshgrid(np.linspace(0, LENGTH, nx + 1), np.linspace(-DEPTH / 2, DEPTH / 2, ny + 1),
                       indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel()])
    node = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    cells = split_quads(node)

    def edges(line: np.ndarray) -> np.ndarray:
        return np.column_stack([line[:-1], line[1:]])

    boundaries = {"fixed": edges(node[0, :]), "tip": edges(node[-1, :]),
                  "bottom": edges(node[:, 0]), "top": edges(node[:, -1])}
    return Mesh(points, cells, boundaries, diagonal="right")


def box_mesh(n: int) -> Mesh:
    """[0, L] × [−D/2, D/2]² in n × n × n cubes of six tetrahedra each (Kuhn split)."""
    ticks = [np.linspace(0, LENGTH, n + 1)] + [np.linspace(-DEPTH / 2, DEPTH / 2, n + 1)] * 2
    grid = np.meshgrid(*ticks, indexing="ij")
    points = np.column_stack([g.ravel() for g in grid])
    node = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    corner = {(i, j, k): node[i:n + i, j:n + j, k:n + k].ravel()
              for i in (0, 1) for j in (0, 1) for k in (0, 1)}
    paths = [((1, 0, 0), (1, 1, 0)), ((1, 0, 0), (1, 0, 1)), ((0, 1, 0), (1, 1, 0)),
             ((0, 1, 0), (0, 1, 1)), ((0, 0, 1), (1, 0, 1)), ((0, 0, 1), (0, 1, 1))]
    first, last = corner[(0, 0, 0)], corner[(1, 1, 1)]
    cells = np.concatenate([np.column_stack([first, corner[p], corner[q], last])
                            for p, q in paths])
    boundaries = {"fixed": split_quads(node[0]), "tip": split_quads(node[-1]),
                  "bottom": split_quads(node[:, 0, :]), "top": split_quads(node[:, -1, :])}
    return Mesh(points, cells, boundaries)


def timoshenko_cantilever(points: np.ndarray, E: float = E, nu: float = NU) -> np.ndarray:
    """Timoshenko & Goodier's cantilever under an end shear load P, plane stress, thickness 1.

    Clamped (in the weak, centre-line sense) at x = 0, loaded at x = L, y ∈ [−D/2, D/2]:
    u_x = −P y / (6EI) [(6L − 3x) x + (2 + ν)(y² − D²/4)],
    u_y =  P / (6EI) [3ν y² (L − x) + (4 + 5ν) D² x / 4 + (3L − x) x²].
    """
    x, y = points[:, 0], points[:, 1]
    inertia = DEPTH**3 / 12.0
    c = LOAD / (6.0 * E * inertia)
    ux = -c * y * ((6 * LENGTH - 3 * x) * x + (2 + nu) * (y**2 - DEPTH**2 / 4))
    uy = c * (3 * nu * y**2 * (LENGTH - x) + (4 + 5 * nu) * DEPTH**2 * x / 4
              + (3 * LENGTH - x) * x**2)
    return np.column_stack([ux, uy])


def pure_bending(points: np.ndarray) -> np.ndarray:
    """The 3D pure-bending field of a prismatic bar (curvature 1e-3 about z)."""
    x, y, z = points.T
    kappa = 1e-3
    return kappa * np.column_stack([-x * y, 0.5 * (x**2 + NU * (y**2 - z**2)), NU * y * z])


def cantilever_problem(mesh: Mesh, thickness: float = 1.0, dirichlet_values=None) -> Problem:
    return Problem(
        name="cantilever", level=0, mesh=mesh,
        material=Material(E, NU, "stress" if mesh.dim == 2 else None, thickness),
        dirichlet=(Dirichlet("fixed", tuple(range(mesh.dim)), dirichlet_values),),
        tractions=(Traction("tip", np.eye(mesh.dim)[1] * -LOAD / DEPTH),),
    )


@pytest.fixture(scope="module")
def beam():
    mesh = rectangle_mesh(20, 4)
    return cantilever_problem(mesh), timoshenko_cantilever(mesh.points)


@pytest.fixture(scope="module")
def bar():
    mesh = box_mesh(4)
    return cantilever_problem(mesh), pure_bending(mesh.points)


def noise(shape: tuple[int, int], amplitude: float, seed: int = 1) -> np.ndarray:
    return amplitude * np.random.default_rng(seed).standard_normal(shape)


def test_rigid_body_modes_are_rigid_and_independent():
    points = box_mesh(2).points
    modes = rigid_body_modes(points)
    assert modes.shape == (points.size, 6)
    assert np.linalg.matrix_rank(modes) == 6
    # Each mode has zero strain: a linear field whose gradient is skew, u = a + W x.
    for mode in modes.T:
        u = mode.reshape(-1, 3)
        fit, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(points)), points]), u, rcond=None)
        gradient = fit[1:].T
        np.testing.assert_allclose(gradient + gradient.T, 0.0, atol=ROUNDOFF)


def test_rigid_motion_in_2d_is_diagnosed_with_its_translation_and_rotation(beam):
    problem, field = beam
    centred = problem.mesh.points - problem.mesh.points.mean(axis=0)
    translation, angle = np.array([1e-3, -2e-3]), 5e-4
    rigid = translation + angle * np.column_stack([-centred[:, 1], centred[:, 0]])
    diagnosis = diagnose(problem, field + rigid, field)
    top = diagnosis.verdict
    assert top.kind == "rigid_body" and top.flagged
    np.testing.assert_allclose(top.measure["translation"], translation, atol=ROUNDOFF * 1e-3)
    np.testing.assert_allclose(top.measure["rotation"], [angle], atol=ROUNDOFF * 1e-3)
    assert top.explained == pytest.approx(1.0, abs=ROUNDOFF)
    assert "rigid-body motion" in top.sentence and "boundary-condition" in top.sentence
    assert "scale" not in diagnosis.kinds() and "boundary" not in diagnosis.kinds()
    assert diagnosis.summary == top.sentence


def test_rigid_motion_survives_small_noise(beam):
    problem, field = beam
    rigid = np.array([2e-3, 1e-3])  # ‖rigid‖ per node ≈ 2.2e-3; noise 1% of that
    candidate = field + rigid + noise(field.shape, 2e-5)
    assert diagnose(problem, candidate, field).verdict.kind == "rigid_body"


def test_rigid_motion_in_3d_with_all_six_modes(bar):
    problem, field = bar
    centred = problem.mesh.points - problem.mesh.points.mean(axis=0)
    translation, rotation = np.array([1e-4, -3e-4, 2e-4]), np.array([2e-5, -1e-5, 4e-5])
    candidate = field + translation + np.cross(rotation, centred)
    top = diagnose(problem, candidate, field).verdict
    assert top.kind == "rigid_body"
    np.testing.assert_allclose(top.measure["translation"], translation, atol=ROUNDOFF * 1e-4)
    np.testing.assert_allclose(top.measure["rotation"], rotation, atol=ROUNDOFF * 1e-4)


@pytest.mark.parametrize("factor, words", [
    (1 - NU**2, "candidate plane strain"),
    (1 / (1 - NU**2), "candidate plane stress"),
])
def test_plane_stress_versus_plane_strain_scale_is_named(beam, factor, words):
    problem, field = beam
    top = diagnose(problem, field * factor, field).verdict
    assert top.kind == "scale" and top.flagged
    assert top.measure["scale"] == pytest.approx(factor, abs=ROUNDOFF)
    assert "plane" in top.sentence and words in top.sentence


def test_real_plane_strain_against_plane_stress_of_a_slender_beam_is_named(beam):
    problem, plane_stress = beam
    # Plane strain is plane stress with E' = E/(1−ν²), ν' = ν/(1−ν): not exactly a uniform
    # scale (ν' enters the shear and Poisson terms), but close for L/D = 5.
    plane_strain = timoshenko_cantilever(problem.mesh.points, E / (1 - NU**2), NU / (1 - NU))
    top = diagnose(problem, plane_strain, plane_stress).verdict
    assert top.kind == "scale" and "candidate plane strain" in top.sentence


def test_a_generic_scale_is_not_called_a_plane_mode_mismatch(beam):
    problem, field = beam
    top = diagnose(problem, field * 1.05, field).verdict
    assert top.kind == "scale" and top.flagged
    assert "plane" not in top.sentence and "material or thickness scaling" in top.sentence


def test_plane_mode_factor_is_not_suggested_when_displacements_drive_the_problem():
    mesh = rectangle_mesh(10, 2)
    field = timoshenko_cantilever(mesh.points)
    values = np.zeros((mesh.n_nodes, 2))
    # A prescribed displacement as large as the response: the plane-mode argument fails.
    values[:, 0] = np.abs(field).max()
    problem = cantilever_problem(mesh, dirichlet_values=values)
    top = diagnose(problem, field * (1 - NU**2), field).verdict
    assert top.kind == "scale" and "plane" not in top.sentence


def test_plane_mode_factor_is_named_with_small_prescribed_support_values(beam):
    _, field = beam
    # The exact field prescribed at the support (the weak clamp): 0.5% of the tip deflection.
    problem = cantilever_problem(rectangle_mesh(20, 4), dirichlet_values=field)
    top = diagnose(problem, field * (1 - NU**2), field).verdict
    assert top.kind == "scale" and "candidate plane strain" in top.sentence


def test_an_ignored_thickness_is_named(beam):
    _, field = beam
    problem = cantilever_problem(rectangle_mesh(20, 4), thickness=0.1)
    top = diagnose(problem, field * 0.1, field).verdict
    assert top.kind == "scale" and "thickness h applied by the reference only" in top.sentence


def test_sign_flip_is_named(beam):
    problem, field = beam
    assert "sign flip" in diagnose(problem, -field, field).verdict.sentence


def test_perturbation_on_the_tip_nodes_names_the_tip(beam):
    problem, field = beam
    tip = problem.mesh.boundary_nodes("tip")
    perturbation = np.zeros_like(field)
    y = problem.mesh.points[tip, 1]
    perturbation[tip, 1] = 1e-3 * np.abs(field).max() * (1 - (2 * y / DEPTH) ** 2 + 0.5)
    diagnosis = diagnose(problem, field + perturbation, field)
    top = diagnosis.verdict
    assert top.kind == "boundary" and top.measure["group"] == "tip"
    assert top.measure["share"] == pytest.approx(1.0, abs=ROUNDOFF)
    assert "'tip'" in top.sentence and "wrong facets" in top.sentence
    assert {f.measure["group"] for f in diagnosis.flagged if f.kind == "boundary"} == {"tip"}


def test_perturbation_one_element_layer_deep_in_3d_names_the_group(bar):
    problem, field = bar
    x = problem.mesh.points[:, 0]
    layer = x >= LENGTH * (1 - 1 / 4) - 1e-12  # the tip face and the nodes one cube in
    perturbation = np.zeros_like(field)
    perturbation[layer] = noise((int(layer.sum()), 3), 1e-4, seed=3)
    top = diagnose(problem, field + perturbation, field).verdict
    assert top.kind == "boundary" and top.measure["group"] == "tip"


def plane_stress_stiffness(mesh: Mesh) -> scipy.sparse.csr_matrix:
    """The P1 plane-stress stiffness on ``mesh`` by scikit-fem (dofs node-major, as ours)."""
    from skfem import Basis, ElementTriP1, ElementVector, MeshTri, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    basis = Basis(MeshTri(mesh.points.T, mesh.cells.T), ElementVector(ElementTriP1()))
    lam, mu = lame_parameters(E, NU)
    return asm(linear_elasticity(2 * lam * mu / (lam + 2 * mu), mu), basis).tocsr()


def clamped_solve(mesh: Mesh, stiffness, force: np.ndarray) -> np.ndarray:
    """u with both components fixed on group "fixed" and nodal forces ``force``."""
    fixed = np.concatenate([2 * mesh.boundary_nodes("fixed") + k for k in (0, 1)])
    free = np.setdiff1d(np.arange(stiffness.shape[0]), fixed)
    u = np.zeros(stiffness.shape[0])
    u[free] = scipy.sparse.linalg.spsolve(stiffness[free][:, free], force.ravel()[free])
    return u.reshape(-1, 2)


def test_a_load_distributed_differently_is_found_by_the_force_difference():
    mesh = rectangle_mesh(20, 4)
    stiffness = plane_stress_stiffness(mesh)
    tip = mesh.boundary_nodes("tip")
    distributed = np.zeros((mesh.n_nodes, 2))
    for a, b in mesh.boundaries["tip"]:  # a uniform shear traction: half an edge to each node
        length = np.linalg.norm(mesh.points[a] - mesh.points[b])
        distributed[[a, b], 1] -= 0.5 * LOAD / DEPTH * length
    concentrated = np.zeros_like(distributed)
    concentrated[tip[len(tip) // 2], 1] = -LOAD  # the same resultant at the mid-tip node
    reference = clamped_solve(mesh, stiffness, distributed)
    candidate = clamped_solve(mesh, stiffness, concentrated)
    problem = cantilever_problem(mesh)
    # The force difference K·d is exactly the load difference, at the tip nodes (the
    # displacement difference may spread over the body on finer meshes).
    diagnosis = diagnose(problem, candidate, reference, stiffness=stiffness)
    top = diagnosis.verdict
    assert top.kind == "load" and top.measure["group"] == "tip"
    assert "distributed differently" in top.sentence
    assert "scale" not in diagnosis.kinds()  # a coincidental scale fit is set aside
    assert {f.measure["group"] for f in diagnosis.flagged} == {"tip"}


def test_force_difference_test_stays_quiet_for_rigid_motion_and_scale(beam):
    problem, field = beam
    stiffness = plane_stress_stiffness(problem.mesh)
    for candidate in (field + np.array([1e-3, 2e-3]), field * (1 - NU**2)):
        diagnosis = diagnose(problem, candidate, field, stiffness=stiffness)
        assert "load" not in {f.kind for f in diagnosis.findings}
        assert diagnosis.verdict.kind in ("rigid_body", "scale")


def test_difference_shrinking_at_second_order_is_two_discretisations(beam):
    problem, field = beam
    h = np.array([0.5, 0.25, 0.125, 0.0625])
    levels = list(zip(h, 0.3 * h**2 * (1 + 0.2 * h)))  # an h² law with an h³ correction
    # A smooth, global difference that no other pattern explains.
    x, y = problem.mesh.points.T
    candidate = field + 1e-4 * np.column_stack([np.sin(x) * y**2, np.cos(2 * x) * y])
    diagnosis = diagnose(problem, candidate, field, levels=levels)
    assert diagnosis.verdict.kind == "discretisation" and diagnosis.verdict.flagged
    assert diagnosis.verdict.measure["slope"] == pytest.approx(2.0, abs=0.25)
    assert "consistent but different discretisations" in diagnosis.verdict.sentence


@pytest.mark.parametrize("differences, words", [
    ([1e-3, 1.01e-3, 0.99e-3, 1e-3], "does not shrink"),
    ([4e-2, 2e-2, 1e-2, 5e-3], "not the expected 2"),  # first order
])
def test_level_sequences_that_are_not_second_order_are_not_called_discretisation(
        beam, differences, words):
    problem, field = beam
    h = [0.5, 0.25, 0.125, 0.0625]
    candidate = field + noise(field.shape, 1e-4 * np.abs(field).max())
    diagnosis = diagnose(problem, candidate, field, levels=list(zip(h, differences)))
    assert "discretisation" not in diagnosis.kinds()
    finding = next(f for f in diagnosis.findings if f.kind == "discretisation")
    assert words in finding.sentence


def test_random_noise_is_not_misdiagnosed(beam, bar):
    for problem, field in (beam, bar):
        candidate = field + noise(field.shape, 1e-3 * np.abs(field).max(), seed=7)
        diagnosis = diagnose(problem, candidate, field)
        assert diagnosis.flagged == ()
        assert diagnosis.verdict.kind == "unexplained"
        assert "unexplained" in diagnosis.verdict.sentence
        assert diagnosis.summary.startswith("unexplained")


def test_identical_fields_are_identical(beam):
    problem, field = beam
    diagnosis = diagnose(problem, field.copy(), field)
    assert diagnosis.verdict.kind == "identical"


def test_bad_fields_are_rejected(beam):
    problem, field = beam
    with pytest.raises(ValueError, match="shape"):
        diagnose(problem, field[:-1], field[:-1])
    bad = field.copy()
    bad[5, 0] = np.nan
    with pytest.raises(ValueError, match="node 5"):
        diagnose(problem, bad, field)


def test_rigid_translation_of_a_1d_rod_is_diagnosed():
    points = np.linspace(0.0, 1.0, 11)[:, None]
    cells = np.column_stack([np.arange(10), np.arange(1, 11)])
    mesh = Mesh(points, cells, {"left": np.array([[0]]), "right": np.array([[10]])})
    problem = Problem(name="rod", level=0, mesh=mesh, material=Material(1.0, 0.0),
                      dirichlet=(Dirichlet("left", (0,)),))
    field = 1e-3 * points * (2 - points)  # a rod under a uniform axial body force
    top = diagnose(problem, field + 4e-4, field).verdict
    assert top.kind == "rigid_body"
    np.testing.assert_allclose(top.measure["translation"], [4e-4], atol=1e-16)
    assert top.measure["rotation"] == []
