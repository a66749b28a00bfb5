"""Tests of contracts.checks: tolerance checks, their messages, and baselines."""

import json
import math

import numpy as np
import pytest

from femcheck.contracts.checks import (
    DEFAULT_TOLERANCES,
    Check,
    Tolerance,
    compare_to_baseline,
    evaluate,
    load_baseline,
    make_check,
    tolerance,
)


def energy_check(expected: float = 1.0) -> Check:
    return Check("strain_energy", expected, atol=0.0, rtol=1e-10, source="oracle",
                 reason="identical discretisation")


def test_value_just_inside_the_relative_tolerance_passes():
    result = energy_check().evaluate(1.0 + 0.9e-10)
    assert result.passed and result.status == "passed"
    assert result.difference == pytest.approx(0.9e-10, rel=1e-5)
    assert result.tolerance == 1e-10


def test_value_just_outside_the_relative_tolerance_fails_with_a_full_message():
    result = energy_check().evaluate(1.0 + 1.1e-10)
    assert not result.passed and result.status == "failed"
    # The message shows obtained (at full precision), expected, difference and tolerance.
    for text in ("FAILED strain_energy", "1.00000000011", "expected 1.0", "1.1e-10",
                 "> tolerance 1e-10",
                 "oracle: identical discretisation"):
        assert text in result.message


def test_pass_rule_is_numpy_isclose():
    rng = np.random.default_rng(0)
    for _ in range(200):
        expected = rng.normal() * 10.0 ** rng.integers(-5, 5)
        atol, rtol = 10.0 ** rng.uniform(-12, -2), 10.0 ** rng.uniform(-12, -2)
        obtained = expected + rng.normal() * (atol + rtol * abs(expected))
        check = Check("q", expected, atol, rtol, "analytic", "random")
        assert evaluate(check, obtained).passed == bool(
            np.isclose(obtained, expected, rtol=rtol, atol=atol))


def test_absolute_tolerance_governs_near_zero_expected_values():
    check = Check("max_rel_displacement", 0.0, atol=1e-10, rtol=0.0, source="oracle", reason="r")
    assert check.evaluate(0.99e-10).passed
    assert not check.evaluate(1.01e-10).passed
    assert not check.evaluate(-1.01e-10).passed


def test_nan_and_missing_obtained_values_fail_with_a_message():
    for obtained in (math.nan, math.inf, None):
        result = energy_check().evaluate(obtained)
        assert not result.passed and result.status == "failed"
        assert "not a finite number" in result.message


def test_check_rejects_bad_tolerances_and_sources():
    with pytest.raises(ValueError, match="rtol"):
        Check("q", 1.0, 0.0, -1e-3, "oracle", "r")
    with pytest.raises(ValueError, match="source"):
        Check("q", 1.0, 0.0, 1e-3, "guess", "r")
    with pytest.raises(ValueError, match="expected"):
        Check("q", math.nan, 0.0, 1e-3, "oracle", "r")


def test_default_tolerances_have_reasons_and_can_be_overridden_per_case():
    assert all(t.reason for t in DEFAULT_TOLERANCES.values())
    band = tolerance("convergence_rate")
    assert (band.atol, band.rtol) == (0.1, 0.0)
    loose = Tolerance(0.0, 1e-6, "coarse published table")
    assert tolerance("strain_energy", {"strain_energy": loose}) is loose
    check = make_check("tip_deflection", 2.0, "published", kind="probe")
    probe = DEFAULT_TOLERANCES["probe"]
    assert (check.atol, check.rtol) == (probe.atol, probe.rtol)
    with pytest.raises(KeyError, match="no default tolerance"):
        tolerance("colour")


def test_convergence_rate_band():
    check = make_check("convergence_rate", 2.0, "analytic")
    assert check.evaluate(1.91).passed and check.evaluate(2.09).passed
    assert not check.evaluate(1.89).passed and not check.evaluate(2.11).passed


# --- baselines ---------------------------------------------------------------------------

VALUES = {2: {"skfem": {"strain_energy": 0.123456789012345, "tip": -1.5e-3}},
          3: {"skfem": {"strain_energy": 0.1234}}}


def test_missing_baseline_is_reported_not_passed(tmp_path):
    results = compare_to_baseline("cantilever", VALUES, tmp_path)
    assert len(results) == 3
    assert all(r.status == "missing" and not r.passed for r in results)
    assert "--update-baselines" in results[0].message
    assert not (tmp_path / "cantilever.json").exists()  # nothing written without update


def test_update_writes_readable_sorted_json_that_round_trips(tmp_path):
    results = compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    assert all(r.status == "updated" for r in results)
    text = (tmp_path / "cantilever.json").read_text()
    assert "0.123456789012345" in text  # repr precision, readable
    assert json.loads(text)["values"]["2"]["skfem"]["tip"] == -1.5e-3
    assert text == json.dumps(json.loads(text), sort_keys=True, indent=2) + "\n"
    stored = load_baseline("cantilever", tmp_path)
    assert stored["2"]["skfem"]["strain_energy"] == VALUES[2]["skfem"]["strain_energy"]
    # Exactly the stored values pass.
    assert all(r.passed for r in compare_to_baseline("cantilever", VALUES, tmp_path))


def test_update_rewrites_and_marks_only_the_values_that_changed(tmp_path):
    compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    before = (tmp_path / "cantilever.json").read_text()
    energy = VALUES[2]["skfem"]["strain_energy"]
    allowed = DEFAULT_TOLERANCES["baseline"].rtol * energy
    again = {2: {"skfem": {"strain_energy": energy + 0.5 * allowed, "tip": -1.6e-3}},
             3: {"skfem": {"strain_energy": 0.1234}}}
    results = {r.check.quantity: r for r in compare_to_baseline("cantilever", again, tmp_path,
                                                                 update=True)}
    assert results["cantilever/2/skfem/tip"].status == "updated"  # moved by 7%: rewritten
    assert "-0.0015 → -0.0016" in results["cantilever/2/skfem/tip"].message
    for unchanged in ("cantilever/2/skfem/strain_energy", "cantilever/3/skfem/strain_energy"):
        assert results[unchanged].status == "passed"  # within tolerance: kept as stored
    stored = load_baseline("cantilever", tmp_path)
    assert stored["2"]["skfem"]["strain_energy"] == energy  # round-off drift not written
    assert stored["2"]["skfem"]["tip"] == -1.6e-3
    assert before != (tmp_path / "cantilever.json").read_text()


def test_an_update_with_nothing_changed_leaves_the_file_alone(tmp_path):
    compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    path = tmp_path / "cantilever.json"
    path.write_text(path.read_text())  # same content, to compare modification times
    written = path.stat().st_mtime_ns
    results = compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    assert all(r.status == "passed" for r in results)
    assert path.stat().st_mtime_ns == written


def test_baseline_drift_just_inside_passes_just_outside_fails(tmp_path):
    compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    base = VALUES[2]["skfem"]["strain_energy"]
    rtol, atol = DEFAULT_TOLERANCES["baseline"].rtol, DEFAULT_TOLERANCES["baseline"].atol
    allowed = atol + rtol * base
    inside = {2: {"skfem": {"strain_energy": base + 0.9 * allowed}}}
    outside = {2: {"skfem": {"strain_energy": base + 1.1 * allowed}}}
    assert compare_to_baseline("cantilever", inside, tmp_path)[0].passed
    failed = compare_to_baseline("cantilever", outside, tmp_path)[0]
    assert not failed.passed
    assert "cantilever/2/skfem/strain_energy" in failed.message
    assert "--update-baselines" in failed.message
    # Checking never rewrites the file.
    assert load_baseline("cantilever", tmp_path)["2"]["skfem"]["strain_energy"] == base


def test_update_replaces_given_values_and_keeps_the_others(tmp_path):
    compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    results = compare_to_baseline("cantilever", {3: {"skfem": {"strain_energy": 0.2}}},
                                  tmp_path, update=True)
    assert "0.1234 → 0.2" in results[0].message
    stored = load_baseline("cantilever", tmp_path)
    assert stored["3"]["skfem"]["strain_energy"] == 0.2
    assert stored["2"]["skfem"]["tip"] == -1.5e-3


def test_a_quantity_new_to_an_existing_baseline_is_missing(tmp_path):
    compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    results = compare_to_baseline("cantilever", {2: {"dolfinx": {"tip": -1.5e-3}}}, tmp_path)
    assert results[0].status == "missing"


def test_baseline_refuses_nan_and_bad_case_names(tmp_path):
    with pytest.raises(ValueError, match="cantilever/2/skfem/tip"):
        compare_to_baseline("cantilever", {2: {"skfem": {"tip": math.nan}}}, tmp_path, update=True)
    with pytest.raises(ValueError, match="case name"):
        load_baseline("../escape", tmp_path)
    assert load_baseline("absent", tmp_path) is None


def test_nan_against_a_stored_baseline_fails(tmp_path):
    compare_to_baseline("cantilever", VALUES, tmp_path, update=True)
    result = compare_to_baseline("cantilever", {3: {"skfem": {"strain_energy": math.nan}}},
                                 tmp_path)[0]
    assert result.status == "failed" and "not a finite number" in result.message


def test_check_result_as_dict_is_json_ready():
    record = energy_check().evaluate(1.0 + 1.1e-10).as_dict()
    assert json.loads(json.dumps(record)) == record
    assert record["passed"] is False and record["status"] == "failed"
    assert record["quantity"] == "strain_energy" and record["tolerance"] == 1e-10
