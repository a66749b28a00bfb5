"""cases: every case builds, validates and is deterministic; meshes and exact data are right.

The exact-solution checks here are independent of any solver: the cantilever's applied
traction is compared with σ·n of its exact field, the manufactured body force with a
finite-difference divergence of its exact stress.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import fields

import meshio
import numpy as np
import pytest
from mesh_files import write_gmsh_rectangle

from femcheck import cases
from femcheck.cases import meshes
from femcheck.cases.cantilever import tip_deflection
from femcheck.cases.elasticity import lame, stress
from femcheck.cases.manufactured import sine_body_force
from femcheck.contracts.geometry import boundary_facets, signed_measures
from femcheck.contracts.problem import Problem
from femcheck.contracts.validation import validate

BUILT_IN = [info.name for info in cases.list_cases() if not info.required]


def assert_same_problem(a: Problem, b: Problem) -> None:
    """Field-by-field equality: arrays exactly equal, callables by their values."""
    for f in fields(Problem):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "mesh":
            np.testing.assert_array_equal(x.points, y.points)
            np.testing.assert_array_equal(x.cells, y.cells)
            assert x.boundaries.keys() == y.boundaries.keys() and x.diagonal == y.diagonal
            for name in x.boundaries:
                np.testing.assert_array_equal(x.boundaries[name], y.boundaries[name])
        elif f.name == "exact":
            assert (x is None) == (y is None)
            if x is not None:
                points = a.mesh.points
                np.testing.assert_array_equal(x.displacement(points), y.displacement(points))
                np.testing.assert_array_equal(x.gradient(points), y.gradient(points))
        elif f.name in ("dirichlet", "tractions", "body_forces", "point_loads"):
            assert len(x) == len(y)
            for p, q in zip(x, y):
                for g in fields(p):
                    np.testing.assert_array_equal(getattr(p, g.name), getattr(q, g.name))
        else:
            assert x == y, f.name


@pytest.mark.parametrize("level", [0, 1, 2])
@pytest.mark.parametrize("name", BUILT_IN)
def test_every_case_builds_validates_and_is_deterministic(name, level):
    problem = cases.build(name, level)
    validate(problem)
    assert problem.name == name and problem.level == level
    assert problem.description
    info = cases.CASES[name]
    assert problem.dim == info.dims and (problem.exact is not None) == info.has_exact
    # params hold every keyword parameter with its default filled in: rebuilding from them
    # (as a worker process does) gives the identical Problem, and so does unpickling.
    assert set(problem.params) == set(info.parameters)
    assert_same_problem(problem, cases.build(name, level))
    assert_same_problem(problem, cases.build(problem.name, problem.level, **problem.params))
    assert_same_problem(problem, pickle.loads(pickle.dumps(problem)))
    for group, facets in problem.mesh.boundaries.items():
        assert len(facets) > 0, group
    for probe in problem.probes.values():
        assert 0 <= probe.node < problem.mesh.n_nodes


def test_unknown_case_and_parameter_are_named():
    with pytest.raises(cases.UnknownCase, match=r"'cantilver'.*'cantilever'"):
        cases.build("cantilver", 0)
    with pytest.raises(cases.UnknownParameter, match=r"no parameter 'lenght'.*'L'"):
        cases.build("cantilever", 0, lenght=3.0)
    with pytest.raises(cases.CaseError, match=r"level = -1"):
        cases.build("square", -1)
    with pytest.raises(ValueError, match=r"diagonal = 'diagonal'.*'crossed'"):
        cases.build("square", 1, diagonal="diagonal")
    with pytest.raises(cases.CaseError, match=r"parameter L = -1"):
        cases.build("cantilever", 0, L=-1.0)


def test_parameters_reach_the_problem():
    problem = cases.build("cantilever", 1, E=2e5, nu=0.25, plane="strain")
    assert problem.material.E == 2e5 and problem.material.plane == "strain"
    assert problem.params["E"] == 2e5 and problem.params["L"] == 48.0


# ---- meshes ------------------------------------------------------------------------------


def test_square_level_0_is_the_slides_mesh():
    mesh = cases.build("square", 0).mesh
    np.testing.assert_array_equal(mesh.points, [[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1]])
    np.testing.assert_array_equal(mesh.cells, [[0, 1, 3], [1, 4, 3], [1, 2, 4], [2, 5, 4]])
    np.testing.assert_array_equal(mesh.boundaries["wall"], [[0, 3]])     # P0 P3
    np.testing.assert_array_equal(mesh.boundaries["loaded"], [[2, 5]])   # P2 P5


@pytest.mark.parametrize("diagonal", meshes.DIAGONALS)
def test_rectangle_is_a_conforming_cover(diagonal):
    nx, ny = 5, 3
    mesh = meshes.rectangle(nx, ny, 0.0, 2.0, -1.0, 0.5, diagonal=diagonal)
    area = signed_measures(mesh.points, mesh.cells)
    assert np.all(area > 0)
    assert area.sum() == pytest.approx(3.0, rel=1e-14)  # exact up to round-off
    # A conforming triangulation has exactly the 2(nx+ny) outer edges as boundary facets.
    assert len(boundary_facets(mesh.cells)) == 2 * (nx + ny)
    assert len(mesh.boundaries["xmin"]) == ny and len(mesh.boundaries["ymax"]) == nx
    assert mesh.diagonal == diagonal


@pytest.mark.parametrize("pattern", meshes.TET_PATTERNS)
def test_box_is_a_conforming_cover(pattern):
    nx, ny, nz = 3, 2, 4
    mesh = meshes.box(nx, ny, nz, (0, 0, 0), (3.0, 1.0, 2.0), pattern=pattern)
    volume = signed_measures(mesh.points, mesh.cells)
    assert np.all(volume > 0)
    assert volume.sum() == pytest.approx(6.0, rel=1e-14)
    assert mesh.n_cells == (6 if pattern == "kuhn" else 5) * nx * ny * nz
    # Conforming: only the 2 triangles of each outer cube face are boundary facets (a
    # mismatched face diagonal between neighbours would add interior ones).
    assert len(boundary_facets(mesh.cells)) == 4 * (nx * ny + ny * nz + nz * nx)
    assert mesh.diagonal == pattern


def test_diagonal_patterns_differ():
    meshes_2d = {d: meshes.rectangle(2, 2, diagonal=d) for d in meshes.DIAGONALS}
    keys = {d: frozenset(map(frozenset, m.cells.tolist())) for d, m in meshes_2d.items()}
    assert len(set(keys.values())) == len(meshes.DIAGONALS)
    kuhn, five = (meshes.box(2, 2, 2, pattern=p) for p in meshes.TET_PATTERNS)
    assert kuhn.n_cells != five.n_cells
    # Through the case parameter, too: same nodes, different cells.
    right, left = (cases.build("cantilever", 0, diagonal=d) for d in ("right", "left"))
    np.testing.assert_array_equal(right.mesh.points, left.mesh.points)
    assert not np.array_equal(right.mesh.cells, left.mesh.cells)
    assert (right.mesh.diagonal, left.mesh.diagonal) == ("right", "left")


def test_orient_fixes_clockwise_cells():
    rng = np.random.default_rng(3)
    for mesh in (meshes.rectangle(4, 3), meshes.box(2, 2, 2)):
        cells = mesh.cells.copy()
        flip = rng.random(len(cells)) < 0.5
        cells[flip] = cells[flip][:, ::-1] if mesh.dim == 2 else cells[flip][:, [1, 0, 2, 3]]
        assert np.any(signed_measures(mesh.points, cells) < 0)
        fixed = meshes.orient(mesh.points, cells)
        np.testing.assert_allclose(signed_measures(mesh.points, fixed),
                                   signed_measures(mesh.points, mesh.cells), rtol=1e-12)


@pytest.mark.parametrize("mesh", [meshes.rectangle(8, 8, diagonal="crossed"),
                                  meshes.rectangle(10, 4, diagonal="alternating"),
                                  meshes.box(4, 4, 4, pattern="kuhn"),
                                  meshes.box(4, 4, 4, pattern="five")],
                         ids=["crossed", "alternating", "kuhn", "five"])
def test_perturbation_keeps_orientation_and_boundary(mesh):
    moved = meshes.perturb(mesh, 0.45, seed=7)
    before = signed_measures(mesh.points, mesh.cells)
    after = signed_measures(moved.points, moved.cells)
    assert np.all(after >= 0.1 * before)  # perturb's guarantee (min_ratio = 0.1)
    boundary = np.unique(boundary_facets(mesh.cells))
    interior = np.setdiff1d(np.arange(mesh.n_nodes), boundary)
    np.testing.assert_array_equal(moved.points[boundary], mesh.points[boundary])
    assert np.all(np.any(moved.points[interior] != mesh.points[interior], axis=1))
    # Same seed, same mesh; another seed, another mesh.
    np.testing.assert_array_equal(meshes.perturb(mesh, 0.45, seed=7).points, moved.points)
    assert not np.array_equal(meshes.perturb(mesh, 0.45, seed=8).points, moved.points)
    # The total measure is unchanged: interior nodes moved, the domain did not.
    assert after.sum() == pytest.approx(before.sum(), rel=1e-12)


def test_perturbed_cases_are_irregular_and_valid():
    patch = cases.build("patch2d", 1)
    regular = cases.build("patch2d", 1, perturb=0.0)
    assert not np.array_equal(patch.mesh.points, regular.mesh.points)
    areas = signed_measures(patch.mesh.points, patch.mesh.cells)
    assert areas.max() / areas.min() > 1.5  # visibly irregular


# ---- exact data --------------------------------------------------------------------------


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_cantilever_traction_is_the_exact_stress_on_the_tip(plane):
    problem = cases.build("cantilever", 2, plane=plane)
    p = problem.params
    lam, mu = lame(p["E"], p["nu"], plane)
    tip = problem.mesh.boundary_nodes("tip")
    x = problem.mesh.points[tip]
    sigma = stress(problem.exact.gradient(x), lam, mu)
    normal = np.array([1.0, 0.0])
    traction = problem.tractions[0].values[tip]
    scale = np.abs(traction).max()
    # t = σ·n; both are the same polynomial evaluated in floating point: 1e-12 relative.
    np.testing.assert_allclose(traction, sigma @ normal, rtol=0, atol=1e-12 * scale)
    # The exact field is traction free on y = ±D/2 (σ·(0, ±1) = 0) ...
    top = np.column_stack([np.linspace(0, p["L"], 7), np.full(7, p["D"] / 2)])
    np.testing.assert_allclose(stress(problem.exact.gradient(top), lam, mu)[:, :, 1], 0.0,
                               atol=1e-12 * scale)
    # ... and its tip deflection is the closed form the probe is compared with.
    assert problem.exact.displacement(np.array([[p["L"], 0.0]]))[0, 1] == pytest.approx(
        tip_deflection(**{k: p[k] for k in ("L", "D", "E", "nu", "P")}, plane=plane),
        rel=1e-13)


def fd_divergence(stress_at, x: np.ndarray, step: float) -> np.ndarray:
    """Central-difference div σ at points x (n, dim): Σ_j ∂σ_ij/∂x_j."""
    div = np.zeros_like(x)
    for j in range(x.shape[1]):
        shift = np.zeros(x.shape[1])
        shift[j] = step
        div += (stress_at(x + shift)[:, :, j] - stress_at(x - shift)[:, :, j]) / (2 * step)
    return div


def fd_gradient(u, x: np.ndarray, step: float) -> np.ndarray:
    grad = np.zeros(x.shape + (x.shape[1],))
    for j in range(x.shape[1]):
        shift = np.zeros(x.shape[1])
        shift[j] = step
        grad[:, :, j] = (u(x + shift) - u(x - shift)) / (2 * step)
    return grad


@pytest.mark.parametrize("name,params", [("manufactured2d", dict(plane="strain")),
                                         ("manufactured2d", dict(plane="stress", nu=0.4)),
                                         ("manufactured3d", dict()),
                                         ("manufactured3d", dict(k=((1, 2, 1), (2, 1, 1),
                                                                    (1, 1, 3))))])
def test_manufactured_body_force_is_minus_div_sigma(name, params):
    problem = cases.build(name, 2, **params)
    m = problem.material
    lam, mu = lame(m.E, m.nu, m.plane)
    exact = problem.exact
    rng = np.random.default_rng(0)
    x = rng.uniform(0.1, 0.9, size=(6, problem.dim))
    step = 1e-4
    # Central differences: truncation ~ step²·|∂³σ| ~ 1e-8·(kπ)³·|σ| and round-off
    # ~ 1e-16·|σ|/step ~ 1e-12·|σ|; so 1e-6 relative to |f| is a safe, still sharp, bound
    # (a wrong λ+μ or a sign error changes f by O(|f|)).
    expected = -fd_divergence(lambda y: stress(exact.gradient(y), lam, mu), x, step)
    # The nodal body force is the exact f at the nodes; evaluate the same function at x.
    f = sine_body_force(x, A=problem.params["A"], k=problem.params["k"], lam=lam, mu=mu)
    np.testing.assert_allclose(f, expected, rtol=0, atol=1e-6 * np.abs(expected).max())
    nodes = problem.mesh.points
    np.testing.assert_array_equal(
        problem.body_forces[0].values,
        sine_body_force(nodes, A=problem.params["A"], k=problem.params["k"], lam=lam, mu=mu))
    # The gradient callable is the derivative of the displacement callable.
    np.testing.assert_allclose(exact.gradient(x), fd_gradient(exact.displacement, x, step),
                               rtol=0, atol=1e-6 * np.abs(exact.gradient(x)).max())
    # u vanishes on the boundary, consistent with the zero Dirichlet condition.
    boundary = problem.mesh.points[problem.mesh.boundary_nodes("boundary")]
    np.testing.assert_allclose(exact.displacement(boundary), 0.0, atol=1e-15)


@pytest.mark.parametrize("name", ["patch2d", "patch3d", "tetrahedron"])
def test_linear_exact_fields(name):
    problem = cases.build(name, 1)
    x = problem.mesh.points
    grad = problem.exact.gradient(x)
    np.testing.assert_allclose(grad, fd_gradient(problem.exact.displacement, x, 1e-3),
                               rtol=0, atol=1e-12)  # central FD is exact for linear u
    if name != "tetrahedron":
        nodes = problem.mesh.boundary_nodes("boundary")
        np.testing.assert_array_equal(problem.dirichlet[0].values[nodes],
                                      problem.exact.displacement(x[nodes]))


def test_tetrahedron_pressure_is_hydrostatic():
    problem = cases.build("tetrahedron", 0)
    p = problem.params
    lam, mu = lame(p["E"], p["nu"])
    sigma = stress(problem.exact.gradient(problem.mesh.points[:1]), lam, mu)[0]
    np.testing.assert_allclose(sigma, -p["pressure"] * np.eye(3), atol=1e-14)
    n = np.ones(3) / np.sqrt(3.0)  # outward normal of the oblique face
    np.testing.assert_allclose(problem.tractions[0].values, sigma @ n, atol=1e-14)


# ---- mesh files --------------------------------------------------------------------------


def same_facets(a, b) -> bool:
    return {frozenset(f) for f in np.asarray(a).tolist()} == {frozenset(f)
                                                               for f in np.asarray(b).tolist()}


def test_mesh_file_round_trip_gmsh(tmp_path):
    grid = write_gmsh_rectangle(tmp_path / "plate.msh")
    (tmp_path / "plate.toml").write_text(
        'mesh = "plate.msh"\nE = 200.0\nnu = 0.25\nplane = "stress"\nthickness = 0.5\n'
        'body_force = [0.0, -1.0]\n'
        '[[dirichlet]]\nboundary = "left"\ncomponents = [0, 1]\n'
        '[[tractions]]\nboundary = "right"\nvalue = [1.0, 0.0]\n'
        '[probes.corner_uy]\npoint = [3.0, 1.0]\ncomponent = 1\n')
    problem = cases.load_case(tmp_path / "plate.toml")
    np.testing.assert_allclose(problem.mesh.points, grid.points, rtol=0, atol=1e-15)
    assert same_facets(problem.mesh.cells, grid.cells)
    assert sorted(problem.mesh.boundaries) == ["left", "right"]
    assert same_facets(problem.mesh.boundaries["left"], grid.boundaries["xmin"])
    assert same_facets(problem.mesh.boundaries["right"], grid.boundaries["xmax"])
    assert problem.material.plane == "stress" and problem.material.thickness == 0.5
    corner = problem.probes["corner_uy"]
    np.testing.assert_array_equal(problem.mesh.points[corner.node], [3.0, 1.0])
    # Rebuilding from name/level/params (as a worker process does) gives the same Problem.
    assert_same_problem(problem, cases.build(problem.name, problem.level, **problem.params))


def test_mesh_file_vtu_with_tag_map(tmp_path):
    grid = meshes.box(2, 2, 2, pattern="five")
    bottom = grid.boundaries["zmin"]
    mesh = meshio.Mesh(grid.points, [("tetra", grid.cells), ("triangle", bottom)],
                       cell_data={"marker": [np.zeros(grid.n_cells, dtype=int),
                                             np.full(len(bottom), 7)]})
    meshio.write(tmp_path / "cube.vtu", mesh)
    (tmp_path / "cube.json").write_text(json.dumps({
        "mesh": "cube.vtu", "E": 1.0, "nu": 0.3, "tag_field": "marker",
        "boundary_tags": {"bottom": 7},
        "dirichlet": [{"boundary": "bottom", "components": [0, 1, 2]}],
        "tractions": [{"boundary": "boundary", "value": [0.0, 0.0, 0.1]}]}))
    problem = cases.load_case(tmp_path / "cube.json")
    assert problem.dim == 3
    assert same_facets(problem.mesh.boundaries["bottom"], bottom)
    # "boundary" was referenced and not in the file: all boundary facets.
    assert len(problem.mesh.boundaries["boundary"]) == len(grid.boundaries["boundary"])


def test_mesh_file_errors_name_the_problem(tmp_path):
    # (the full catalogue of malformed descriptions is tests/test_case_file_errors.py)
    write_gmsh_rectangle(tmp_path / "plate.msh")
    (tmp_path / "bad.toml").write_text('mesh = "plate.msh"\nE = 1.0\nnu = 0.3\nyoung = 2\n')
    with pytest.raises(cases.CaseError, match=r"bad.toml: young: unknown key"):
        cases.load_case(tmp_path / "bad.toml")
    (tmp_path / "noplane.toml").write_text(
        'mesh = "plate.msh"\nE = 1.0\nnu = 0.3\n[[dirichlet]]\nboundary = "left"\n')
    with pytest.raises(cases.CaseError, match=r"noplane.toml: plane: missing"):
        cases.load_case(tmp_path / "noplane.toml")
    (tmp_path / "nogroup.toml").write_text(
        'mesh = "plate.msh"\nE = 1.0\nnu = 0.3\nplane = "strain"\n'
        '[[dirichlet]]\nboundary = "top"\n')
    expected = r"dirichlet\[0\].boundary: .*'top'.*\['left', 'right'\]"
    with pytest.raises(cases.CaseError, match=expected):
        cases.load_case(tmp_path / "nogroup.toml")


@pytest.mark.parametrize("pattern", ["kuhn", "five"])
@pytest.mark.parametrize("lower, upper", [((0.0, -0.5, -0.5), (3.0, 0.5, 0.5)),
                                          ((1.0, 0.0, 0.0), (0.0, 1.0, 1.0)),   # x reversed
                                          ((1.0, 1.0, 0.0), (0.0, 0.0, 2.0))])  # x, y reversed
def test_box_tables_oriented_once_give_the_cells_orient_gives(pattern, lower, upper):
    # box orients its tet tables on the unit cube (mirrored when the spacings' product is
    # negative) instead of every tet: the very cells orient makes of the raw tables, all
    # positively oriented
    from femcheck.cases.meshes import _cube_vertices, _five_table, _kuhn_table, box, orient
    from femcheck.contracts.geometry import signed_measures

    mesh = box(4, 3, 2, lower, upper, pattern=pattern)
    corners, parity = _cube_vertices(4, 3, 2)
    if pattern == "kuhn":
        raw = corners[:, _kuhn_table()]
    else:
        tables = np.stack([_five_table(0), _five_table(1)])
        raw = corners[np.arange(len(parity))[:, None, None], tables[parity]]
    np.testing.assert_array_equal(mesh.cells, orient(mesh.points, raw.reshape(-1, 4)))
    assert (signed_measures(mesh.points, mesh.cells) > 0).all()
