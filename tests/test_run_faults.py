"""Faults during a run: MPI ranks without cells, report folders that cannot be written,
a baseline folder that is a file, interrupts, hanging adapter calls and adapters that
fail to import. Each is a result, a recorded failure or a usage error; never a hang, a
traceback, a lost report or a leftover process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from femcheck.adapters import get_adapter
from femcheck.adapters.isolation import run_isolated
from femcheck.adapters.mesh_maps import locate_facets
from femcheck.cli import EXIT_FAIL, EXIT_PASS, EXIT_USAGE, main
from femcheck.contracts.problem import build_problem
from femcheck.harness import run_suite
from femcheck.runner import Selection

ROUND_OFF = 1e-10  # same mesh, same forms, direct solves: only round-off differs


@pytest.mark.fenicsx
@pytest.mark.mpi
@pytest.mark.parametrize("case", ["tetrahedron", "square"])
def test_fenicsx_on_two_ranks_works_when_a_rank_holds_no_cells(case):
    # One tetrahedron cannot be split over two ranks: rank 1 holds no cells and no facets
    # (it used to die in locate_facets: "cannot reshape array of size 0").
    spec = {"factory": "femcheck.cases:build", "args": [case, 0], "kwargs": {}}
    serial = get_adapter("fenicsx").solve(build_problem(spec), {"solver": "direct"})
    parallel = run_isolated("fenicsx", spec, {"solver": "direct"}, timeout=180, n_ranks=2)
    assert parallel.status == "ok", parallel.reason
    assert parallel.n_ranks == 2
    scale = abs(serial.displacement).max()
    assert abs(parallel.displacement - serial.displacement).max() <= ROUND_OFF * scale
    energy = serial.strain_energy
    assert abs(parallel.strain_energy - energy) <= ROUND_OFF * abs(energy)


def test_locate_facets_on_a_rank_without_facets_finds_none():
    wanted = np.array([[0, 1, 2]])
    found = locate_facets(np.zeros((0, 3), dtype=np.int64), wanted, 4, "loaded", require_all=False)
    assert found.shape == (0,)
    with pytest.raises(ValueError, match="boundary group 'loaded': facet with nodes \\[0, 1, 2\\]"):
        locate_facets(np.zeros((0, 3), dtype=np.int64), wanted, 4, "loaded", require_all=True)


# ---------------------------------------------------------------- the report and baseline folders

REPO = Path(__file__).resolve().parent.parent
FAULTS = "tests.fault_adapters"


def _argv(tmp_path, *extra, adapters="reference", report=None, baselines=None):
    return ["run", "--cases", "square", "--levels", "0", "--adapters", adapters, "--quiet",
            "--report-dir", str(report or tmp_path / "report"),
            "--cache-dir", str(tmp_path / "cache"),
            "--baseline-dir", str(baselines or tmp_path / "baselines"), *extra]


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a-file"
    path.write_text("not a folder\n")
    return path


@pytest.mark.parametrize("where", ["is-a-file", "under-a-file"])
def test_an_unwritable_report_folder_is_a_usage_error_before_solving(tmp_path, a_file, where,
                                                                      capsys):
    # as root, permission bits are ignored: a path that is, or lies under, a regular file
    # is what cannot be written whoever runs the test
    report = a_file if where == "is-a-file" else a_file / "report"
    assert main(_argv(tmp_path, report=report)) == EXIT_USAGE
    error = capsys.readouterr().err
    assert error.count("femcheck: error: --report-dir: report folder") == 1 and str(report) in error
    assert not (tmp_path / "cache").exists()  # nothing was solved


@pytest.mark.parametrize("where", ["is-a-file", "under-a-file"])
def test_a_baseline_folder_that_is_a_file_is_a_usage_error(tmp_path, a_file, where, capsys):
    # it used to make every baseline "missing": regression checks silently off, exit 0
    baselines = a_file if where == "is-a-file" else a_file / "baselines"
    assert main(_argv(tmp_path, baselines=baselines)) == EXIT_USAGE
    error = capsys.readouterr().err
    assert f"--baseline-dir: baseline folder {baselines}" in error and "expected a folder" in error
    assert not (tmp_path / "cache").exists()


def test_a_report_that_fails_half_way_leaves_no_half_written_folder(tmp_path, monkeypatch):
    import femcheck.run_report

    report = tmp_path / "report"
    assert main(_argv(tmp_path)) == EXIT_PASS
    first = (report / "index.md").read_text()

    def broken_junit(result, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(femcheck.run_report, "write_junit", broken_junit)
    with pytest.raises(OSError, match="No space left"):
        main(_argv(tmp_path, report=tmp_path / "second"))
    assert not (tmp_path / "second").exists()  # not a folder without index or junit
    with pytest.raises(OSError, match="No space left"):
        main(_argv(tmp_path))
    assert (report / "index.md").read_text() == first  # the earlier complete report is kept
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging left


def test_a_rerun_replaces_the_report_whole(tmp_path):
    report = tmp_path / "report"
    assert main(_argv(tmp_path)) == EXIT_PASS
    (report / "stale.txt").write_text("from an earlier run")
    assert main(_argv(tmp_path)) == EXIT_PASS
    assert (report / "index.md").is_file() and not (report / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


# ---------------------------------------------------------------- a user's adapter module


MY_FEM = """
from femcheck.adapters.reference_adapter import ReferenceAdapter


class MyFem(ReferenceAdapter):
    name = "myfem"
"""


def test_a_users_adapter_is_imported_from_the_current_directory(tmp_path, monkeypatch):
    user = tmp_path / "user"
    user.mkdir()
    (user / "mine.py").write_text(MY_FEM)
    # a stray module of a project package's name must not replace the project's own
    (user / "cases.py").write_text(
        "raise RuntimeError('the user folder shadowed femcheck cases')\n")
    monkeypatch.chdir(user)
    monkeypatch.delenv("PYTHONPATH", raising=False)
    assert main(_argv(tmp_path, adapters="reference,mine:MyFem")) == EXIT_PASS
    rows = pd.read_csv(tmp_path / "report" / "results.csv")
    assert set(rows["status"]) == {"ok"} and set(rows["adapter"]) == {"reference", "mine:MyFem"}
    assert rows["max_diff_vs_oracle"].max() == 0.0  # it is the oracle under another name


@pytest.mark.parametrize("adapter, files, expected", [
    ("nosuch:MyFem", {}, "ModuleNotFoundError: No module named 'nosuch'"),
    ("mine:Missing", {"mine.py": MY_FEM},
     "AttributeError: module 'mine' has no attribute 'Missing'"),
    ("broken:MyFem", {"broken.py": "def f(:\n"}, "SyntaxError"),
    ("failing:MyFem", {"failing.py": "import numpy\nraise ImportError('needs libfoo.so')\n"},
     "ImportError: needs libfoo.so"),
    (f"{FAULTS}:NotAnAdapter", {}, "not a subclass of femcheck.adapters.base.Adapter"),
    ("mine:", {"mine.py": MY_FEM}, "expected 'module:Class'"),
    ("slow:MyFem", {"slow.py": "import time\ntime.sleep(600)\n"},
     "importing it took more than 3 s"),
], ids=["no-module", "no-class", "syntax", "import-error", "not-an-adapter", "no-class-name",
        "hangs"])
def test_an_adapter_that_fails_to_import_is_a_usage_error(tmp_path, monkeypatch, capsys, adapter,
                                                          files, expected):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    monkeypatch.chdir(tmp_path)
    started = time.perf_counter()
    assert main(_argv(tmp_path, "--timeout", "3", adapters=f"reference,{adapter}")) == EXIT_USAGE
    assert time.perf_counter() - started < 3 + 10  # the hanging import is killed at the timeout
    error = capsys.readouterr().err
    assert error.count(f"femcheck: error: --adapters {adapter}: cannot import it: ") == 1
    assert expected in error and "Traceback" not in error
    # before solving
    assert not (tmp_path / "cache").exists() and not (tmp_path / "report").exists()


# ---------------------------------------------------------------- hangs and interrupts


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _femcheck(tmp_path, adapters: str, *extra: str, **env_vars: str) -> subprocess.Popen:
    """``femcheck run`` in its own process, with its temporary folders under tmp_path/tmp."""
    (tmp_path / "tmp").mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"),
               FEMCHECK_TEST_PID_FILE=str(tmp_path / "pids"), **env_vars)
    command = [sys.executable, "-m", "femcheck", *_argv(tmp_path, *extra, adapters=adapters)]
    # Ctrl-C as in a terminal: a suite started in the background (``pytest &`` from a
    # script) runs with SIGINT ignored, which its children inherit, and so would the harness
    return subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _recorded_pids(tmp_path, within: float) -> list[int]:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        pids = (tmp_path / "pids").read_text().split() if (tmp_path / "pids").exists() else []
        if pids:
            return [int(pid) for pid in pids]
        time.sleep(0.2)
    raise AssertionError(f"the hanging adapter did not start within {within} s")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_ends_the_harness_its_children_and_their_folders(tmp_path, signum):
    harness = _femcheck(tmp_path, f"{FAULTS}:HangingSolveAdapter", "--timeout", "600")
    try:
        [worker] = _recorded_pids(tmp_path, within=60)
        assert _alive(worker) and list((tmp_path / "tmp").glob("femcheck-*"))  # mid-solve
        harness.send_signal(signum)
        _, stderr = harness.communicate(timeout=15)  # promptly, not after the 600 s timeout
    finally:
        harness.kill()
    assert harness.returncode == 128 + signum
    assert f"interrupted by {signal.Signals(signum).name}" in stderr and "Traceback" not in stderr
    assert not _alive(worker)  # the isolated child went with the harness
    assert list((tmp_path / "tmp").glob("femcheck-*")) == []  # and its temporary folder too
    assert not (tmp_path / "report").exists()
    assert not any(".partial-" in p.name for p in tmp_path.iterdir())


def test_hanging_available_and_can_solve_are_failures_after_the_timeout(tmp_path):
    adapters = f"reference,{FAULTS}:HangingAvailableAdapter,{FAULTS}:HangingCanSolveAdapter"
    # 10 s, not less: the same timeout bounds the reference's own isolated solve, whose
    # child start-up (imports, Problem) takes 1-2 s quiet and up to ~6 s on a loaded 2-core
    # machine; the hangs themselves are still cut at 10 s.
    harness = _femcheck(tmp_path, adapters, "--timeout", "10")
    try:
        stdout, stderr = harness.communicate(timeout=90)  # it used to hang for ever
    finally:
        harness.kill()
    assert harness.returncode == EXIT_FAIL, stderr
    rows = pd.read_csv(tmp_path / "report" / "results.csv").set_index("adapter")
    assert rows.loc["reference", "status"] == "ok"
    hung = rows.loc[f"{FAULTS}:HangingAvailableAdapter"]
    assert hung["status"] == "timeout"
    assert "available() did not return within 10 s" in hung["reason"]
    hung = rows.loc[f"{FAULTS}:HangingCanSolveAdapter"]
    assert hung["status"] == "timeout" and "timed out after 10 s" in hung["reason"]
    for pid in (tmp_path / "pids").read_text().split():
        assert not _alive(int(pid))  # each hanging call was killed, not left behind
    assert list((tmp_path / "tmp").glob("femcheck-*")) == []


@pytest.mark.mpi
def test_an_interrupt_ends_an_mpirun_job_with_all_its_ranks(tmp_path):
    # mpirun used to finish its job on its own after the harness was gone, leaving its
    # /tmp/femcheck-* folder behind
    harness = _femcheck(tmp_path, f"{FAULTS}:HangingMpiAdapter", "--timeout", "600", "--ranks", "2")
    try:
        deadline = time.monotonic() + 90
        while len(_recorded_pids(tmp_path, within=90)) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        ranks = _recorded_pids(tmp_path, within=1)
        assert len(ranks) == 2 and all(_alive(pid) for pid in ranks)
        harness.send_signal(signal.SIGTERM)
        _, stderr = harness.communicate(timeout=20)
    finally:
        harness.kill()
    assert harness.returncode == 128 + signal.SIGTERM, stderr
    assert not any(_alive(pid) for pid in ranks)
    assert list((tmp_path / "tmp").glob("femcheck-*")) == []


def test_an_interrupt_during_the_adapter_import_check_ends_the_import_child(tmp_path):
    user = tmp_path / "user"
    user.mkdir()
    (user / "slowimport.py").write_text(
        "import os, time\n"
        "open(os.environ['FEMCHECK_TEST_PID_FILE'], 'a').write(f'{os.getpid()}\\n')\n"
        "time.sleep(3600)\n")
    harness = _femcheck(tmp_path, "reference,slowimport:MyFem", "--timeout", "600",
                        PYTHONPATH=str(user))
    try:
        [importer] = _recorded_pids(tmp_path, within=60)
        harness.send_signal(signal.SIGTERM)
        _, stderr = harness.communicate(timeout=15)
    finally:
        harness.kill()
    assert harness.returncode == 128 + signal.SIGTERM, stderr
    assert not _alive(importer)


def test_a_user_adapter_that_cannot_be_imported_is_tried_once_per_run(tmp_path, monkeypatch):
    # run_suite without the CLI's import check: every case level fails, but the hanging
    # import is waited for once, not once per case level
    imports = tmp_path / "imports.txt"
    (tmp_path / "slow.py").write_text(
        f"import time\nopen({str(imports)!r}, 'a').write('imported\\n')\ntime.sleep(600)\n")
    monkeypatch.chdir(tmp_path)
    selection = Selection(["square"], ["reference", "slow:MyFem"], levels=[0, 1, 2], timeout=2)
    result, _ = run_suite(selection, report_dir=tmp_path / "report", cache_dir=tmp_path / "cache",
                          baseline_dir=tmp_path / "baselines", quiet=True)
    assert imports.read_text().split() == ["imported"]
    slow = [row for row in result.rows if row.adapter == "slow:MyFem"]
    assert len(slow) == 3
    assert all(row.status == "failed" and "importing it took more than 2 s" in row.reason
               for row in slow)
