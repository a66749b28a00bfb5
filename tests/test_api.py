"""femcheck.api: Problems built in Python from arrays and callables, run isolated through
adapters, results as DataFrames; and the example script that shows it (run as CI runs it).

Tolerances: 1e-12 relative for the example plate's probes against its exact linear
solution (P1 reproduces a linear field: round-off only).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from femcheck import api
from femcheck.contracts.validation import ProblemError

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "python" / "plate_tension.py"
PYTEST_EXAMPLE = ROOT / "examples" / "pytest"
ROUND_OFF = 1e-12


@pytest.fixture(scope="module")
def plate_module():
    """The example's module, imported as a user's module would be (its folder on sys.path)."""
    sys.path.insert(0, str(EXAMPLE.parent))
    try:
        import plate_tension
    finally:
        sys.path.remove(str(EXAMPLE.parent))
    return plate_tension


def test_fields_may_be_constants_arrays_or_callables(plate_module):
    points, cells, sides = plate_module.rectangle(4, 2)
    constant = api.nodal_values([1.0, 2.0], points, "t")
    from_rows = api.nodal_values(lambda x: [1.0 + 0 * x[:, 0], 2.0 + 0 * x[:, 0]], points, "t")
    from_array = api.nodal_values(lambda x: np.tile([1.0, 2.0], (len(x), 1)), points, "t")
    np.testing.assert_array_equal(constant, from_rows)
    np.testing.assert_array_equal(constant, from_array)


@pytest.mark.parametrize("values, message", [
    ([1.0, 2.0, 3.0], r"tractions\[0\] on 'right'.*got shape \(3,\)"),
    (lambda x: np.full((2, len(x)), np.inf), r"non-finite value at node 0"),
    (lambda x: x.no_such_attribute, r"the callable failed at the nodes: AttributeError"),
])
def test_a_bad_field_is_refused_naming_it(plate_module, values, message):
    points, cells, sides = plate_module.rectangle(4, 2)
    with pytest.raises(ValueError, match=message):
        api.problem("p", points, cells, boundaries=sides, material=api.Material(1.0, 0.3, "stress"),
                    dirichlet=[api.Dirichlet("left", (0, 1))],
                    tractions=[api.Traction("right", values)])


def test_a_bad_problem_is_refused_at_the_door(plate_module):
    points, cells, sides = plate_module.rectangle(4, 2)
    with pytest.raises(ProblemError, match="nowhere"):
        api.problem("p", points, cells, boundaries=sides, material=api.Material(1.0, 0.3, "stress"),
                    dirichlet=[api.Dirichlet("nowhere", (0, 1))])


def test_factories_are_named_so_a_child_can_import_them(plate_module):
    spec, folder = api.factory_spec(plate_module.plate)
    assert spec == "plate_tension:plate" and folder == EXAMPLE.parent
    assert api.factory_spec("femcheck.api:problem") == ("femcheck.api:problem", ROOT)
    with pytest.raises(ValueError, match="not a module-level function"):
        api.factory_spec(lambda level: None)
    with pytest.raises(ValueError, match="'module:function'"):
        api.factory_spec("plate_tension")
    with pytest.raises(ValueError, match="has no function 'nope'"):
        api.factory_spec("femcheck.api:nope")
    with pytest.raises(TypeError, match="takes a factory"):
        api.factory_spec(3)


def test_run_solves_a_python_problem_in_children_and_reads_its_probes(plate_module, tmp_path):
    kwargs = dict(adapters=["reference", "skfem"], levels=[0, 1], report_dir=tmp_path / "r",
                  cache_dir=tmp_path / "cache", baseline_dir=tmp_path / "baselines")
    result = api.run(plate_module.plate, **kwargs)
    assert result.passed, result.failures
    rows = result.rows
    assert set(rows["status"]) == {"ok"} and len(rows) == 4
    assert set(rows["case"]) == {"plate"}
    for probe in ("ux_at_point", "sigma_xx", "sigma_yy", "von_mises"):
        exact = rows[f"probe:{probe}:exact"].to_numpy()
        # σ_yy is 0: its round-off is relative to the stress in the plate, σ0
        scale = plate_module.SIGMA0 if probe != "ux_at_point" else np.abs(exact).max()
        assert np.abs(rows[f"probe:{probe}"] - exact).max() <= ROUND_OFF * scale, probe
    assert rows["probe:sigma_xx"].iloc[0] == pytest.approx(plate_module.SIGMA0, rel=ROUND_OFF)
    checks = result.checks
    assert {"oracle", "baseline"} <= set(checks["source"]) and checks["passed"].any()
    assert result.report.is_file()
    # the second run is served from the cache: nothing the result depends on changed
    again = api.run(plate_module.plate, **kwargs)
    assert again.rows["cached"].all()


def test_a_wrong_framework_fails_the_run_with_the_checks_messages(plate_module, tmp_path):
    result = api.run("plate_tension:plate", adapters=["reference", "tests.fault_adapters:"
                                                      "ShiftedAdapter"],
                     levels=[0], report_dir=tmp_path / "r", use_cache=False,
                     baseline_dir=tmp_path / "baselines")
    assert not result.passed
    assert any("max_diff_vs_oracle" in message and "tolerance" in message
               for message in result.failures), result.failures


def test_the_example_script_runs_and_passes(tmp_path):
    completed = subprocess.run(
        [sys.executable, str(EXAMPLE), "--report-dir", str(tmp_path / "report"),
         "--cache-dir", str(tmp_path / "cache")],
        capture_output=True, text=True, cwd=tmp_path, timeout=900)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert "PASS" in completed.stdout
    assert not (EXAMPLE.parent / "baselines").exists()  # a run never writes baselines unasked


def test_the_example_pytest_file_passes_against_its_stored_baselines(tmp_path):
    import os

    env = os.environ | {"PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1", "PYTHONPATH": str(ROOT)}
    completed = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "femcheck.pytest_plugin", "-p",
         "no:cacheprovider", str(PYTEST_EXAMPLE)],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=900)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert "2 passed" in completed.stdout
    assert not list(PYTEST_EXAMPLE.rglob("*.obtained.json"))
