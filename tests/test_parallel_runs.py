"""Runs side by side (--jobs), on warm or fresh workers, and on a Dask LocalCluster: the
same results, checks, reports and exit code as one solve at a time, and the cache works
unchanged under every backend."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from femcheck.cli import main
from femcheck.harness import run_suite
from femcheck.runner import Selection, problem_spec

# Columns that describe how a run went, not what it computed: times, memory, and whether
# the result came from the cache.
RUN_COLUMNS = ("time_", "peak_memory_mb", "cached")

needs_dask = pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                                reason="Dask distributed is not installed (bash scripts/setup)")


def report_of(folder: Path) -> tuple[pd.DataFrame, list[dict]]:
    """The computed part of a report: result rows without run columns, and the checks."""
    rows = pd.read_csv(folder / "results.csv")
    rows = rows[[c for c in rows.columns if not c.startswith(RUN_COLUMNS)]]
    checks = json.loads((folder / "checks.json").read_text())
    return rows, checks


def assert_same_report(obtained: Path, expected: Path) -> None:
    rows, checks = report_of(obtained)
    expected_rows, expected_checks = report_of(expected)
    pd.testing.assert_frame_equal(rows, expected_rows)  # exact: the same solves, bit for bit
    assert checks == expected_checks
    assert (obtained / "junit.xml").exists() and (obtained / "index.html").exists()


SELECTION = dict(cases=["square", "cantilever", "tetrahedron"], levels=[0, 1],
                 adapters=["reference", "skfem"])


def test_jobs_and_workers_do_not_change_the_results_or_the_report(tmp_path):
    folders = {}
    for name, jobs, workers in [("serial", 1, "fresh"), ("warm1", 1, "warm"),
                                ("warm2", 2, "warm"), ("fresh2", 2, "fresh")]:
        selection = Selection(**SELECTION, jobs=jobs, workers=workers)
        result, index = run_suite(selection, report_dir=tmp_path / name,
                                  baseline_dir=tmp_path / "baselines", use_cache=False, quiet=True)
        assert all(row.status == "ok" for row in result.rows)
        folders[name] = index.parent
        assert [(run.case, run.level, list(run.solutions)) for run in result.runs] == [
            (case, level, SELECTION["adapters"]) for case in SELECTION["cases"] for level in (0, 1)]
    for name in ("warm1", "warm2", "fresh2"):
        assert_same_report(folders[name], folders["serial"])


def test_the_exit_code_is_the_same_with_one_or_two_jobs(tmp_path):
    base = ["run", "--cases", "square", "--levels", "0,1", "--no-cache", "--quiet",
            "--baseline-dir", str(tmp_path / "baselines")]
    wrong = ["--adapters", "reference,tests.fault_adapters:ShiftedAdapter"]
    codes = {}
    for jobs in ("1", "2"):
        good = main(base + ["--adapters", "reference,skfem", "--jobs", jobs,
                            "--report-dir", str(tmp_path / f"good{jobs}")])
        bad = main(base + wrong + ["--jobs", jobs, "--report-dir", str(tmp_path / f"bad{jobs}")])
        codes[jobs] = (good, bad)
    assert codes["1"] == codes["2"] == (0, 1)  # a wrong adapter fails the run either way
    assert_same_report(tmp_path / "bad2", tmp_path / "bad1")


@pytest.mark.parametrize("value", ["0", "-2"])
def test_jobs_below_one_is_a_usage_error(value, capsys):
    assert main(["run", "--cases", "square", "--jobs", value]) == 2
    assert f"--jobs must be at least 1, got {value}" in capsys.readouterr().err


@needs_dask
@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_serial_checks_and_fills_the_cache(tmp_path):
    from femcheck import cases

    default = [name for name, info in cases.CASES.items() if info.levels]
    coarsest = sorted({min(cases.CASES[name].levels) for name in default})
    selection = dict(cases=default, levels=coarsest, adapters=["reference", "skfem", "fenicsx"])
    serial, serial_index = run_suite(Selection(**selection, jobs=1), report_dir=tmp_path / "serial",
                                     baseline_dir=tmp_path / "baselines", use_cache=False,
                                     quiet=True)
    dask, dask_index = run_suite(Selection(**selection, jobs=2, scheduler="local"),
                                 report_dir=tmp_path / "dask", cache_dir=tmp_path / "cache",
                                 baseline_dir=tmp_path / "baselines", quiet=True)
    assert_same_report(dask_index.parent, serial_index.parent)
    statuses = {row.status for row in dask.rows}
    assert "ok" in statuses and statuses <= {"ok", "skipped"}
    # what the cluster's tasks sent back is cached like any result: a serial rerun reuses it
    again, again_index = run_suite(Selection(**selection, jobs=1), report_dir=tmp_path / "again",
                                   cache_dir=tmp_path / "cache",
                                   baseline_dir=tmp_path / "baselines", quiet=True)
    solved = [row for row in again.rows if row.status == "ok"]
    assert solved and all(row.cached for row in solved)
    assert_same_report(again_index.parent, serial_index.parent)
    for run, dask_run in zip(serial.runs, dask.runs):
        for name, solution in run.solutions.items():
            if solution.ok:
                assert np.array_equal(dask_run.solutions[name].displacement,
                                      solution.displacement)


@needs_dask
@pytest.mark.mpi
def test_mpi_tasks_ask_dask_for_as_many_cores_as_ranks_where_workers_offer_them():
    from distributed import LocalCluster

    from femcheck.backends import DaskBackend

    # one worker with 2 threads and 2 "cores": a 2-rank run asks for both, a serial one
    # for one; 3 ranks is more than any worker offers, so it is sent without the request
    # (it would otherwise wait for ever)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                      dashboard_address=None, resources={"cores": 2}) as cluster:
        backend = DaskBackend(cluster.scheduler_address, jobs=2)
        try:
            assert backend.task_resources(2) == {"cores": 2}
            assert backend.task_resources(1) == {"cores": 1}
            assert backend.task_resources(3) is None
            spec = problem_spec("square", 1, {})
            serial = backend.solve("reference", spec, {}, timeout=120, n_ranks=1)
            assert serial.ok, serial.reason
            # the request is one the worker can grant: the 2-rank run starts and finishes
            parallel = backend.solve("fenicsx", spec, {"solver": "direct"}, timeout=180,
                                     n_ranks=2)
            assert parallel.ok, parallel.reason
        finally:
            backend.close()
    # workers that offer no cores: no request, only --jobs bounds the runs
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        backend = DaskBackend(cluster.scheduler_address, jobs=1)
        try:
            assert backend.task_resources(2) is None
        finally:
            backend.close()


@needs_dask
def test_an_unreachable_scheduler_is_a_usage_error_naming_it(tmp_path, capsys):
    code = main(["run", "--cases", "square", "--levels", "0", "--adapters", "reference",
                 "--scheduler", "tcp://127.0.0.1:9", "--report-dir", str(tmp_path / "report")])
    assert code == 2
    error = capsys.readouterr().err
    assert "--scheduler tcp://127.0.0.1:9: cannot reach a Dask scheduler there" in error
    assert "Traceback" not in error and not (tmp_path / "report").exists()


def test_two_harnesses_writing_one_cache_at_once_leave_it_whole(tmp_path):
    import subprocess
    import sys

    repo = Path(__file__).resolve().parent.parent
    common = ["run", "--cases", "square,tetrahedron", "--levels", "0,1", "--adapters",
              "reference,skfem", "--jobs", "2", "--quiet", "--cache-dir", str(tmp_path / "cache"),
              "--baseline-dir", str(tmp_path / "baselines")]
    harnesses = [subprocess.Popen([sys.executable, "-m", "femcheck", *common, "--report-dir",
                                   str(tmp_path / f"run{k}")], cwd=repo,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                 for k in (1, 2)]
    for harness in harnesses:
        _, stderr = harness.communicate(timeout=600)
        assert harness.returncode == 0, stderr
    assert_same_report(tmp_path / "run2", tmp_path / "run1")
    assert list((tmp_path / "cache").glob(".*.tmp")) == []  # no half-written entry left
    again = main([*common, "--report-dir", str(tmp_path / "again")])
    assert again == 0
    rows = pd.read_csv(tmp_path / "again" / "results.csv")
    assert rows["cached"].all()  # every entry either writer left is whole and verified
    assert_same_report(tmp_path / "again", tmp_path / "run1")
