"""Case files beyond one mesh: families as levels, pressures, exact solutions by expression,
published reference values and their checks, and what the cache key covers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mesh_files import write_gmsh_rectangle

from femcheck import cases
from femcheck.cache import content_digest
from femcheck.cases.cantilever import timoshenko_displacement
from femcheck.cases.mesh_file import CaseFileError
from femcheck.cases.registry import CaseError
from femcheck.contracts.reference_values import ReferenceValue
from femcheck.published_checks import published_checks
from femcheck.reference import nodal_loads
from femcheck.runner import CaseLevel, Selection, planned_runs

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PLATE = {"E": 200.0, "nu": 0.25, "plane": "stress", "thickness": 0.5,
         "dirichlet": [{"boundary": "left"}]}


@pytest.fixture
def family(tmp_path: Path) -> Path:
    """Three plates, 6 × 3, 12 × 6 and 24 × 12 cells, as plate_0..2.msh."""
    for level in range(3):
        write_gmsh_rectangle(tmp_path / f"plate_{level}.msh", nx=6 * 2**level, ny=3 * 2**level)
    return tmp_path


def write(folder: Path, description: dict, name: str = "case.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(description))
    return path


@pytest.mark.parametrize("meshes", [{"mesh": "plate_{level}.msh", "levels": [0, 1, 2]},
                                    {"meshes": ["plate_0.msh", "plate_1.msh", "plate_2.msh"]}])
def test_a_family_gives_one_mesh_per_level_finer_each_time(family, meshes):
    path = write(family, PLATE | meshes)
    problems = [cases.load_case(path, level) for level in range(3)]
    assert [p.level for p in problems] == [0, 1, 2]
    assert [p.mesh.n_nodes for p in problems] == [7 * 4, 13 * 7, 25 * 13]
    np.testing.assert_allclose([p.h / problems[0].h for p in problems], [1, 0.5, 0.25],
                               rtol=1e-12)
    with pytest.raises(CaseError, match=r"level = 3 is not a level of this case file"):
        cases.load_case(path, 3)


def test_planned_runs_plan_every_level_of_a_family_and_the_levels_option_filters(family):
    path = str(write(family, PLATE | {"mesh": "plate_{level}.msh", "levels": [0, 1, 2]}))
    planned = planned_runs(Selection([], ["reference"], case_files=[path]))
    assert [(label, level) for label, level, _ in planned] == [("case", 0), ("case", 1),
                                                               ("case", 2)]
    assert [spec["args"] for _, _, spec in planned] == [[path, 0], [path, 1], [path, 2]]
    filtered = planned_runs(Selection([], ["reference"], levels=[1, 5], case_files=[path]))
    assert [level for _, level, _ in filtered] == [1]


def test_a_pressure_pushes_along_the_inward_normal_with_the_integrated_force(family):
    description = PLATE | {"mesh": "plate_0.msh", "constants": {"p": 3.0},
                           "tractions": [{"boundary": "right", "pressure": "p*(1 + y)"}]}
    problem = cases.load_case(write(family, description))
    traction = problem.tractions[0].values
    right = problem.mesh.boundary_nodes("right")
    y = problem.mesh.points[right, 1]
    np.testing.assert_allclose(traction[right], np.column_stack([-3.0 * (1 + y), 0 * y]),
                               rtol=1e-14, atol=1e-14)
    # ∫ −p n h dy on x = 3, y ∈ [0, 1]: −3 · 1.5 · 0.5 in x; the P1 field is exact here
    total = nodal_loads(problem).sum(axis=0)
    np.testing.assert_allclose(total, [-2.25, 0.0], rtol=1e-13, atol=1e-13)


def test_a_pressure_on_an_arc_is_radial_at_its_nodes():
    problem = cases.load_case(EXAMPLES / "lame_cylinder" / "cylinder.toml", 2)
    inner = problem.mesh.boundary_nodes("inner")
    points = problem.mesh.points[inner]
    radial = points / np.linalg.norm(points, axis=1)[:, None]
    traction = problem.tractions[0].values[inner]
    # the body's outward normal on the bore points to the axis, so t = −p n = +p r̂: interior
    # arc nodes have two equal chords, whose averaged normal is the radius (round-off); the
    # two end nodes have one chord each, whose normal is half a chord angle off
    interior = np.linalg.norm(traction - 1e8 * radial, axis=1) < 1e-6 * 1e8
    assert interior.sum() == len(inner) - 2
    np.testing.assert_allclose(np.linalg.norm(traction, axis=1), 1e8, rtol=1e-14)


def test_an_exact_solution_by_expression_matches_the_hand_coded_one():
    problem = cases.load_case(EXAMPLES / "timoshenko_cantilever" / "beam.toml", 1)
    constants = dict(L=48.0, D=12.0, E=3e7, nu=0.3, P=1000.0)
    x = problem.mesh.points
    expected = timoshenko_displacement(x, **constants)
    np.testing.assert_allclose(problem.exact.displacement(x), expected, rtol=1e-13, atol=1e-18)
    clamped = problem.mesh.boundary_nodes("clamped")
    np.testing.assert_allclose(problem.dirichlet[0].values[clamped], expected[clamped],
                               rtol=1e-13, atol=1e-18)
    builtin = cases.build("cantilever", 0)
    np.testing.assert_allclose(problem.exact.gradient(x), builtin.exact.gradient(x),
                               rtol=1e-12, atol=1e-18)


def _rows(values: dict[int, float], adapter: str = "reference") -> list[dict]:
    return [{"case": "c", "level": level, "adapter": adapter, "status": "ok",
             "probe:tip": value} for level, value in values.items()]


def _runs(*references: ReferenceValue) -> list[CaseLevel]:
    problem = cases.build("square", 0)
    from dataclasses import replace

    return [CaseLevel("c", 0, replace(problem, published=references), {})]


def test_published_checks_pass_within_and_fail_outside_the_stated_tolerance():
    at_level = ReferenceValue("probe:tip", 1.0, 0.0, 1e-2, "a book", 1)
    finest = ReferenceValue("probe:tip", 1.0, 0.0, 1e-2, "a book")
    rows = _rows({0: 0.9, 1: 1.009, 2: 0.98})
    records = published_checks(_runs(at_level, finest), rows, [])
    assert [(r.level, r.passed, r.source) for r in records] == [
        (1, True, "published"), (2, False, "published")]
    assert "obtained 0.98, expected 1" in records[1].message
    assert "a book" in records[1].reason


def test_a_published_extrapolated_value_uses_the_gci_study_and_fails_without_one():
    reference = ReferenceValue("probe:tip", 2.0, 0.0, 1e-3, "a book", "extrapolated")
    rows = _rows({0: 1.0, 1: 1.5})
    study = {"case": "c", "adapter": "reference", "quantity": "probe:tip", "study": "GCI",
             "extrapolated": 2.001}
    [passed] = published_checks(_runs(reference), rows, [study])
    assert passed.passed and passed.obtained == 2.001
    [failed] = published_checks(_runs(reference), rows, [])
    assert not failed.passed and "needs 3 levels; ran [0, 1]" in failed.message


def test_a_wrong_published_value_in_an_example_fails_the_run(tmp_path):
    """The negative test of the examples: the patch test with a wrong energy must fail."""
    from femcheck.cli import main

    source = (EXAMPLES / "macneal_harder" / "patch.toml").read_text()
    (tmp_path / "patch.msh").write_bytes((EXAMPLES / "macneal_harder" / "patch.msh").read_bytes())
    wrong = source.replace('expected = "0.5*(3*2000*1e-3 + 2*3*400*0.5e-3)"', "expected = 3.7")
    assert wrong != source
    (tmp_path / "patch.toml").write_text(wrong)
    status = main(["run", "--case-file", str(tmp_path / "patch.toml"), "--adapters",
                   "reference", "--report-dir", str(tmp_path / "report"), "--no-cache",
                   "--quiet"])
    assert status == 1
    checks = json.loads((tmp_path / "report" / "checks.json").read_text())
    failed = [c for c in checks if not c["passed"] and c["status"] != "missing"]
    assert [c["name"] for c in failed] == ["patch/reference/published:strain_energy@L0"]


def test_the_cache_key_covers_pressures_expressions_and_published_values(family):
    base = PLATE | {"mesh": "plate_0.msh", "constants": {"p": 3.0},
                    "tractions": [{"boundary": "right", "pressure": "p"}],
                    "probes": {"tip": {"point": [3.0, 1.0], "expected": 1.0, "rtol": 0.1,
                                       "source": "a book"}}}
    digest = content_digest(cases.load_case(write(family, base)))
    changes = [
        {"constants": {"p": 3.5}},
        {"tractions": [{"boundary": "right", "pressure": "p*(1 + 1e-9*y)"}]},
        {"probes": {"tip": {"point": [3.0, 1.0], "expected": 1.1, "rtol": 0.1,
                            "source": "a book"}}},
    ]
    for change in changes:
        assert content_digest(cases.load_case(write(family, base | change))) != digest, change
    assert content_digest(cases.load_case(write(family, dict(base)))) == digest


def test_a_case_file_error_in_a_family_names_the_level_mesh(family):
    path = write(family, PLATE | {"mesh": "plate_{level}.msh", "levels": [0, 1, 7]})
    with pytest.raises(CaseFileError, match=r"mesh: no mesh file .*plate_7.msh"):
        cases.load_case(path, 7)
