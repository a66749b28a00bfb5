"""Probes at any point and of any component of u, ε or σ (contracts.problem.Probe), read by
the harness from a nodal displacement (femcheck.probe_values, femcheck.strain_stress).

Tolerances: 1e-12 relative where a P1 interpolant reproduces a linear field exactly (only
round-off of a few operations on O(1) numbers remains); the oracle energy identity at 1e-12
(two summations of the same element energies, round-off only); convergence by slope band.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from femcheck import cases, reference
from femcheck.cache import content_digest
from femcheck.compare import compare_solutions
from femcheck.contracts import validation as v
from femcheck.contracts.point_location import (
    PointOutsideMesh,
    barycentric_coordinates,
    locate_point,
)
from femcheck.contracts.problem import Material, Probe
from femcheck.probe_values import exact_probe_value, probe_value
from femcheck.reference.material import cross_section, lame_parameters
from femcheck.strain_stress import (
    nodal_averages,
    strain_stress_fields,
    strain_tensors,
    stress_tensors,
    von_mises,
)

ROUND_OFF = 1e-12  # a few flops on O(1) numbers, far below any discretisation effect


def linear_field(points: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """u = A x + b at the nodes, and A (the constant gradient)."""
    rng = np.random.default_rng(seed)
    dim = points.shape[1]
    A, b = rng.normal(size=(dim, dim)), rng.normal(size=dim)
    return points @ A.T + b, A


# ---------------------------------------------------------------- point location


def test_barycentric_coordinates_reproduce_the_point_in_2d_and_3d():
    for name in ("square", "tetrahedron"):
        mesh = cases.build(name, 1).mesh
        x = mesh.points[mesh.cells[3]].mean(axis=0)  # centroid of element 3
        location = locate_point(mesh.points, mesh.cells, x)
        assert location.cell == 3  # a centroid lies in its element only
        np.testing.assert_allclose(
            barycentric_coordinates(mesh.points, mesh.cells[[3]], x)[0], location.weights,
            rtol=0, atol=ROUND_OFF)
        np.testing.assert_allclose(location.interpolate(mesh.cells, mesh.points), x,
                                   rtol=0, atol=ROUND_OFF)
        assert location.weights.min() >= 0 and abs(location.weights.sum() - 1) < ROUND_OFF


def test_a_point_on_a_shared_edge_is_in_the_lowest_numbered_element():
    mesh = cases.build("square", 0).mesh
    # the midpoint of an interior edge: two triangles hold it
    holders = None
    for a, b in np.sort(np.concatenate([mesh.cells[:, [0, 1]], mesh.cells[:, [1, 2]],
                                        mesh.cells[:, [2, 0]]]), axis=1):
        owners = [c for c, cell in enumerate(mesh.cells) if a in cell and b in cell]
        if len(owners) == 2:
            holders, x = owners, 0.5 * (mesh.points[a] + mesh.points[b])
            break
    assert holders is not None
    assert locate_point(mesh.points, mesh.cells, x).cell == min(holders)


def test_a_point_outside_the_mesh_is_an_error_naming_it():
    mesh = cases.build("square", 0).mesh
    far = mesh.points.max(axis=0) + 0.5
    with pytest.raises(PointOutsideMesh, match=r"point \[.*\] lies outside the mesh"):
        locate_point(mesh.points, mesh.cells, far)
    # just outside by far more than the tolerance, not just "far away"
    corner = mesh.points.max(axis=0) * (1 + 1e-6)
    with pytest.raises(PointOutsideMesh):
        locate_point(mesh.points, mesh.cells, corner)


# ---------------------------------------------------------------- the Probe contract


def test_nodal_displacement_probes_of_the_built_in_cases_read_the_dof_itself():
    problem = cases.build("cantilever", 1)
    u = reference.solve(problem).displacement
    probe = problem.probes["tip_uy"]
    assert probe.is_nodal_displacement
    assert probe_value(problem, probe, u) == u[probe.node, probe.component]  # bit for bit
    exact = problem.exact.displacement(problem.mesh.points[[probe.node]])[0, 1]
    assert exact_probe_value(problem, probe) == exact


def test_probe_spellings_are_normalised_so_equal_probes_hash_equally():
    assert Probe(point=np.array([1, 2]), component="y") == Probe(point=(1.0, 2.0), component=1)
    assert Probe(3, "yx", "stress", average="nodal") == Probe(3, "xy", "stress")
    assert content_digest(Probe(point=(0.5, 0.5))) != content_digest(Probe(point=(0.5, 0.25)))


@pytest.mark.parametrize("probe, message", [
    (Probe(point=(9.0, 9.0)), r"probe 'p' .*point \[9.0, 9.0\] lies outside the mesh"),
    (Probe(point=(0.5,)), r"needs 2 coordinates"),
    (Probe(node=2, point=(0.5, 0.5)), r"exactly one of node and point"),
    (Probe(), r"exactly one of node and point"),
    (Probe(point=(0.5, 0.5), component=2), r"component 2.*0\.\.1"),
    (Probe(point=(0.5, 0.5), component="xz", quantity="stress"), r"component 'xz'.*xx, yy"),
    (Probe(point=(0.5, 0.5), component="von_mises", quantity="strain"), r"'von_mises'"),
    (Probe(point=(0.5, 0.5), quantity="pressure"), r"quantity must be"),
    (Probe(node=0, component="xx", quantity="stress", average="element"), r"ambiguous"),
    (Probe(point=(0.5, 0.5), component="xx", quantity="stress", average="mean"), r"average"),
])
def test_a_bad_probe_is_refused_at_the_door_naming_it(probe, message):
    square = cases.build("square", 0)
    with pytest.raises(v.InvalidProbe, match=message):
        v.validate(replace(square, probes={"p": probe}))


def test_good_point_probes_pass_the_door():
    square = cases.build("square", 0)
    inside = tuple(square.mesh.points[square.mesh.cells[0]].mean(axis=0))
    v.validate(replace(square, probes={
        "u": Probe(point=inside, component="x"),
        "s": Probe(point=inside, component="von_mises", quantity="stress"),
        "e": Probe(point=inside, component="zz", quantity="strain", average="element"),
        "corner": Probe(point=tuple(square.mesh.points[0]), component=1)}))


# ---------------------------------------------------------------- values


@pytest.mark.parametrize("name", ["square", "tetrahedron", "patch3d"])
def test_point_probes_reproduce_a_linear_field_and_its_strain(name):
    problem = cases.build(name, 1)
    points, cells, dim = problem.mesh.points, problem.mesh.cells, problem.dim
    u, A = linear_field(points)
    rng = np.random.default_rng(1)
    for cell in rng.choice(len(cells), size=5, replace=False):
        weights = rng.dirichlet(np.ones(dim + 1))
        x = weights @ points[cells[cell]]
        for component in range(dim):
            value = probe_value(problem, Probe(point=tuple(x), component=component), u)
            expected = A[component] @ x + (u[0] - A @ points[0])[component]
            assert abs(value - expected) <= ROUND_OFF * max(1.0, abs(expected))
        strain = 0.5 * (A + A.T)
        for average in ("nodal", "element"):
            value = probe_value(problem, Probe(point=tuple(x), component="xy",
                                               quantity="strain", average=average), u)
            assert abs(value - strain[0, 1]) <= ROUND_OFF * np.abs(strain).max()


def test_a_quadratic_field_is_not_reproduced_between_nodes():
    """The negative of the test above: P1 interpolation is exact only for linear fields."""
    problem = cases.build("square", 1)
    points, cells = problem.mesh.points, problem.mesh.cells
    u = np.column_stack([points[:, 0] ** 2, points[:, 1] ** 2])
    x = points[cells[0]].mean(axis=0)
    value = probe_value(problem, Probe(point=tuple(x), component=0), u)
    assert value - x[0] ** 2 > 1e-3 * np.abs(u).max()  # interpolation error of x² is > 0


def test_hooke_for_uniaxial_and_shear_states():
    E, nu = 200.0, 0.3
    lam, mu = lame_parameters(E, nu)
    eps = 1e-3
    # plane stress, uniaxial stress state: u = (ε x, −ν ε y) gives σ_xx = Eε, σ_yy = σ_zz = 0
    plane_stress = Material(E, nu, "stress")
    strain = strain_tensors(np.array([[eps, 0.0], [0.0, -nu * eps]]), plane_stress)
    stress = stress_tensors(strain, plane_stress)
    np.testing.assert_allclose(stress, [E * eps, 0.0, 0.0, 0.0], atol=ROUND_OFF * E * eps)
    assert strain[2] == pytest.approx(-nu * eps, rel=ROUND_OFF)  # ε_zz = −ν ε_xx
    assert von_mises(stress) == pytest.approx(E * eps, rel=ROUND_OFF)
    # plane strain, u = (ε x, 0): σ_xx = (λ+2μ)ε, σ_yy = σ_zz = λε, ε_zz = 0
    plane_strain = Material(E, nu, "strain")
    strain = strain_tensors(np.array([[eps, 0.0], [0.0, 0.0]]), plane_strain)
    stress = stress_tensors(strain, plane_strain)
    np.testing.assert_allclose(stress, [(lam + 2 * mu) * eps, lam * eps, lam * eps, 0.0],
                               rtol=ROUND_OFF)
    assert strain[2] == 0.0
    # 3D pure shear γ: σ_xy = μγ, von Mises √3 μγ
    solid = Material(E, nu)
    gamma = 2e-3
    gradient = np.zeros((3, 3))
    gradient[0, 1] = gamma
    stress = stress_tensors(strain_tensors(gradient, solid), solid)
    assert stress[5] == pytest.approx(mu * gamma, rel=ROUND_OFF)
    assert von_mises(stress) == pytest.approx(np.sqrt(3) * mu * gamma, rel=ROUND_OFF)


@pytest.mark.parametrize("name, params", [
    ("square", {}), ("cantilever", {}), ("tetrahedron", {}), ("manufactured3d", {}),
])
def test_stress_work_sums_to_the_oracles_strain_energy(name, params):
    """½ Σ_T σ:ε |T| h = ½uᵀKu: the harness's tensors (with the out-of-plane components of
    plane strain and plane stress) against the oracle's assembled K, a separate code path."""
    problem = cases.build(name, 1, **params)
    solution = reference.solve(problem)
    mesh, material = problem.mesh, problem.material
    fields = strain_stress_fields(mesh.points, mesh.cells, solution.displacement, material)
    weights = np.array([1.0 if c in ("xx", "yy", "zz") else 2.0 for c in fields.components])
    density = 0.5 * np.einsum("nc,nc,c->n", fields.element_stress, fields.element_strain,
                              weights)
    from femcheck.contracts.geometry import signed_measures

    energy = (density * signed_measures(mesh.points, mesh.cells)).sum()
    energy *= cross_section(material, problem.dim)
    assert energy == pytest.approx(solution.strain_energy, rel=ROUND_OFF)


def test_the_out_of_plane_stress_counts_in_plane_strain_von_mises():
    """Negative: dropping σ_zz (what a plane-stress formula does) changes von Mises."""
    material = Material(1.0, 0.3, "strain")
    stress = stress_tensors(strain_tensors(np.array([[1.0, 0.0], [0.0, 1.0]]), material),
                            material)
    assert stress[2] > 0
    without = stress.copy()
    without[2] = 0.0
    assert abs(von_mises(stress) - von_mises(without)) > 0.1 * von_mises(stress)


def test_nodal_averages_weight_elements_by_measure():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-2.0, 0.0]])
    cells = np.array([[0, 1, 2], [3, 0, 2]])  # areas 0.5 and 1.0 sharing nodes 0 and 2
    values = np.array([[3.0], [6.0]])
    averaged = nodal_averages(points, cells, values, 4)
    assert averaged[0, 0] == pytest.approx((0.5 * 3 + 1.0 * 6) / 1.5, rel=ROUND_OFF)
    assert averaged[1, 0] == 3.0 and averaged[3, 0] == 6.0


def test_a_stress_probe_converges_to_the_exact_stress():
    """σ_xx of the Timoshenko cantilever at an interior point, nodal averages: the error
    falls with h at an order of at least 1 (P1 stresses are O(h); averaging on these
    structured meshes does better): the band is [0.9, 2.5]."""
    errors, sizes = [], []
    for level in (1, 2, 3):
        problem = cases.build("cantilever", level)
        x = (0.3 * problem.params.get("L", 48.0), 0.23 * problem.params.get("D", 12.0))
        probe = Probe(point=x, component="xx", quantity="stress")
        u = reference.solve(problem).displacement
        errors.append(abs(probe_value(problem, probe, u) - exact_probe_value(problem, probe)))
        sizes.append(problem.h)
    order = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert 0.9 <= order <= 2.5, (errors, order)


def test_compare_uses_the_same_probe_reading_for_both_codes():
    problem = cases.build("square", 1)
    x = tuple(problem.mesh.points[problem.mesh.cells[2]].mean(axis=0))
    problem = replace(problem, probes={"s": Probe(point=x, component="yy", quantity="stress")})
    oracle = reference.solve(problem)
    shifted = replace(oracle, adapter="other", displacement=oracle.displacement * (1 + 1e-6))
    result = compare_solutions(problem, shifted, oracle)
    assert result["rel_probe_s"] == pytest.approx(1e-6, rel=1e-6)
