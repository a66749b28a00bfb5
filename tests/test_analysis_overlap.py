"""Analysing each case level while later ones solve gives the sequential analysis's report."""

import json
from pathlib import Path

import numpy as np
import pandas as pd

from femcheck.harness import run_suite
from femcheck.runner import Selection

# how a run went, not what it computed (times, memory, cache hits)
RUN_COLUMNS = ("time_", "peak_memory_mb", "cached")

# a smooth exact solution (error norms by difference), a patch test (by quadrature), a case
# without one, and a wrong adapter (failed checks and their diagnosis)
SELECTION = dict(cases=["manufactured2d", "patch2d", "square"], levels=[0, 1],
                 adapters=["reference", "skfem", "tests.fault_adapters:ShiftedAdapter"], jobs=2)


def computed(folder: Path) -> tuple[pd.DataFrame, list[dict]]:
    """results.csv without the run columns, and checks.json (junit.xml is made from them)."""
    rows = pd.read_csv(folder / "results.csv")
    checks = json.loads((folder / "checks.json").read_text())
    return rows[[c for c in rows.columns if not c.startswith(RUN_COLUMNS)]], checks


def test_overlapped_and_sequential_analysis_give_identical_reports(tmp_path):
    folders = {}
    for overlap in (False, True):
        result, index = run_suite(Selection(**SELECTION), report_dir=tmp_path / str(overlap),
                                  baseline_dir=tmp_path / "baselines", use_cache=False,
                                  quiet=True, analyse_while_solving=overlap)
        folders[overlap] = index.parent
        assert result.failures  # the shifted adapter fails: failures and diagnoses compared too
        assert any(row.diagnosis for row in result.rows)
    rows, checks = computed(folders[True])
    expected_rows, expected_checks = computed(folders[False])
    pd.testing.assert_frame_equal(rows, expected_rows)  # bit for bit
    assert checks == expected_checks
    nodal = sorted(path.name for path in (folders[True] / "nodal").iterdir())
    assert nodal == sorted(path.name for path in (folders[False] / "nodal").iterdir())
    assert "manufactured2d_L1.vtu" in nodal
    for name in (n for n in nodal if n.endswith(".npz")):
        with np.load(folders[True] / "nodal" / name) as new, \
                np.load(folders[False] / "nodal" / name) as old:
            assert new.files == old.files
            assert all(np.array_equal(new[key], old[key]) for key in new.files), name
    # each case's plots, drawn from its own rows while later cases solved, are the very
    # images drawn from the whole run's table (Agg renders the same data to the same bytes)
    plots = sorted(path.name for path in folders[True].glob("*.png"))
    assert plots == sorted(path.name for path in folders[False].glob("*.png"))
    assert "convergence_manufactured2d.png" in plots and "differences_square.png" in plots
    for name in (n for n in plots if n != "timings.png"):  # that one plots the run's times
        assert (folders[True] / name).read_bytes() == (folders[False] / name).read_bytes(), name
    # nothing is left beside the report: the staging folder was renamed into place
    assert sorted(p.name for p in tmp_path.iterdir()) == ["False", "True"]


def test_nodal_files_that_fail_fail_the_run_and_leave_no_report(tmp_path, monkeypatch):
    # the nodal files are written in a thread of their own, beside the rest of the report:
    # their error still reaches the caller, and no half-written report folder is left
    import pytest

    from femcheck import run_report

    def disk_full(run, folder):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run_report, "write_nodal_level", disk_full)
    with pytest.raises(OSError, match="No space left"):
        run_suite(Selection(cases=["square"], levels=[0, 1], adapters=["reference"]),
                  report_dir=tmp_path / "report", baseline_dir=tmp_path / "baselines",
                  use_cache=False, quiet=True)
    assert [path.name for path in tmp_path.iterdir() if path.name != "baselines"] == []
