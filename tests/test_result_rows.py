"""The typed records of a run (femcheck.result_rows, femcheck.check_records): their flat form
keeps the column names reports and baselines are read by, and a probe's error is derived
in one place."""

from __future__ import annotations

import json
import math

import pytest

from femcheck.check_records import FIELDS, CheckRecord
from femcheck.contracts.checks import Check, evaluate
from femcheck.result_rows import NormError, OracleDifference, ProbeValue, ResultRow, group_rows


def _row(level: int = 0, adapter: str = "skfem", **fields) -> ResultRow:
    return ResultRow("cantilever", level, adapter, "ok", h=0.5 / 2**level, **fields)


def test_a_measured_row_flattens_to_the_report_columns():
    row = _row(timings={"assembly": 0.1, "solve": 0.2}, max_displacement=2.0,
               oracle=OracleDifference(1e-14, 1e-15, 7, 2e-15), equilibrium=1e-16,
               errors={"l2": NormError(0.01, 0.001)},
               probes={"tip_uy": ProbeValue(-1.5, -1.6)}, rates={"l2_error": 2.01},
               diagnosis="rigid motion")
    flat = row.as_flat_dict()
    assert list(flat)[:4] == ["case", "level", "adapter", "status"]
    assert flat["time_assembly"] == 0.1 and flat["time_solve"] == 0.2
    assert (flat["max_diff_vs_oracle"], flat["rms_diff_vs_oracle"], flat["worst_node"],
            flat["energy_diff_vs_oracle"]) == (1e-14, 1e-15, 7, 2e-15)
    assert (flat["l2_error"], flat["l2_relative_error"]) == (0.01, 0.001)
    assert (flat["probe:tip_uy"], flat["probe:tip_uy:exact"]) == (-1.5, -1.6)
    assert flat["rate:l2_error"] == 2.01 and flat["diagnosis"] == "rigid motion"
    json.dumps(flat)  # plain values only


def test_measurements_not_made_are_no_columns():
    flat = ResultRow("square", 0, "skfem", "failed", reason="crashed").as_flat_dict()
    for absent in ("max_displacement", "max_diff_vs_oracle", "equilibrium", "l2_error",
                   "diagnosis"):
        assert absent not in flat
    assert not any(key.startswith(("probe:", "rate:", "time_")) for key in flat)
    assert flat["strain_energy"] is None  # every row has the base columns, known or not


def test_a_probe_error_is_derived_from_its_exact_value_and_absent_without_one():
    assert ProbeValue(-1.5, -1.6).error == pytest.approx(0.1, rel=1e-14)  # |u_h − u| only
    assert ProbeValue(-1.5).error is None
    row = _row(probes={"tip_uy": ProbeValue(-1.5, -1.6), "mid": ProbeValue(0.3)})
    assert row.quantity("probe:tip_uy:error") == pytest.approx(0.1, rel=1e-14)
    assert row.quantity("probe:mid:error") is None and row.quantity("probe:gone:error") is None
    assert "probe:mid:exact" not in row.as_flat_dict()


def test_quantity_reads_a_column_by_its_check_name():
    row = _row(errors={"l2": NormError(0.01, math.nan)}, equilibrium=3e-16)
    assert row.quantity("equilibrium") == 3e-16 and row.quantity("l2_error") == 0.01
    assert math.isnan(row.quantity("l2_relative_error"))
    assert row.quantity("h1_error") is None  # not measured
    assert row.quantity("solver") is None  # not a number


def test_group_rows_keeps_ok_rows_by_key_sorted_by_level():
    rows = [_row(2), _row(0), _row(1, "reference"), ResultRow("cantilever", 1, "skfem", "failed")]
    groups = group_rows(rows, "case", "adapter")
    assert list(groups) == [("cantilever", "skfem"), ("cantilever", "reference")]
    assert [row.level for row in groups[("cantilever", "skfem")]] == [0, 2]


def test_a_check_record_flattens_to_the_checks_json_fields():
    check = Check("strain_energy", 1.0, 0.0, 1e-8, "baseline", "non-regression")
    record = CheckRecord.of(evaluate(check, 1.0 + 1e-6), "c/L0/skfem/strain_energy", "c", 0,
                            "skfem")
    flat = record.as_flat_dict()
    assert tuple(flat) == FIELDS
    assert (flat["quantity"], flat["expected"], flat["obtained"]) == ("strain_energy", 1.0,
                                                                      1.0 + 1e-6)
    assert not record.passed and record.counts_as_failure  # negative: a moved value fails


def test_a_missing_baseline_is_reported_but_fails_nothing_and_a_failed_run_does():
    check = Check("strain_energy", None, 0.0, 1e-8, "baseline", "non-regression")
    missing = CheckRecord.of(evaluate(check, 1.0), "c/L0/skfem/strain_energy", "c", 0, "skfem")
    assert missing.status == "missing" and not missing.counts_as_failure
    run = CheckRecord.failed("c/L0/skfem/run", "c", 0, "skfem", "run", "the adapter must finish",
                             "FAILED run of skfem: timeout")
    assert run.source == "run" and run.obtained is None and run.counts_as_failure
