"""Usage errors of the femcheck command: each bad option or input is exit 2, said once,
naming the option or file, before anything is solved; and case files that share a name
keep their own labels, nodal output and baselines."""

import shutil
from pathlib import Path

import pytest

from femcheck.cli import EXIT_PASS, EXIT_USAGE, main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _copy_plate(folder: Path, young: float | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(EXAMPLES / "plate.msh", folder / "plate.msh")
    text = (EXAMPLES / "plate.toml").read_text()
    if young is not None:
        text = text.replace("E = 200.0", f"E = {young!r}")
    (folder / "plate.toml").write_text(text)
    return folder / "plate.toml"


@pytest.mark.parametrize("argv, culprit", [
    (["run", "--levels", ""], "--levels"),
    (["run", "--levels", ","], "--levels"),
    (["run", "--levels", "0,-2"], "-2"),
    (["run", "--cases", "mesh_file"], "--case-file"),
    (["run", "--cases", ","], "--cases"),
    # it used to run every adapter ("," read as the default), unlike bench
    (["run", "--cases", "square", "--adapters", ","], "--adapters"),
    (["run", "--timeout", "nan"], "--timeout"),
    (["run", "--timeout", "inf"], "--timeout"),
    (["run", "--timeout", "-1"], "--timeout"),
    (["run", "--cases", "square", "--param", "nosuch=1"], "nosuch"),
    (["run", "--cases", "square", "--param", "nu=0.7"], "nu"),
    (["dynamics", "--levels", "-1"], "--levels"),
    (["dynamics", "--levels", ""], "--levels"),
    (["dynamics", "--levels", "one"], "--levels"),
    # every subcommand raises the one UsageError (femcheck.usage): an option given but naming
    # nothing is refused, never read as "the default"
    (["bench", "--adapters", ","], "--adapters"),
    (["bench", "--cases", ""], "--cases"),
    (["bench", "--solvers", ","], "--solvers"),
    (["bench", "--targets", ","], "--targets"),
    (["bench", "--levels", "0,-1"], "-1"),
    (["stress", "--studies", ","], "--studies"),
    (["stress", "--studies", ""], "--studies"),
    (["stress", "--studies", "locking,nosuch"], "nosuch"),
])
def test_usage_error_names_the_option(argv, culprit, tmp_path, capsys):
    report = tmp_path / "report"
    status = main(argv + (["--report-dir", str(report)]))
    err = capsys.readouterr().err
    assert status == EXIT_USAGE
    assert culprit in err
    assert err.count("femcheck: error:") == 1 and "Traceback" not in err
    assert not report.exists()  # refused before anything ran


def test_invalid_case_file_is_a_usage_error_said_once(tmp_path, capsys):
    """An invalid case file is exit 2 (not 1, as if frameworks disagreed), one message
    naming the file, and nothing is solved or cached."""
    path = _copy_plate(tmp_path / "user")
    path.write_text(path.read_text().replace("nu = 0.25", "nu = 0.75"))
    cache = tmp_path / "cache"
    status = main(["run", "--case-file", str(path), "--adapters", "reference,skfem",
                   "--report-dir", str(tmp_path / "report"), "--cache-dir", str(cache), "--quiet"])
    captured = capsys.readouterr()
    assert status == EXIT_USAGE
    assert captured.err.count(str(path)) == 1 and "nu" in captured.err
    assert "FAILED" not in captured.out + captured.err
    assert not cache.exists() and not (tmp_path / "report").exists()


def test_case_file_given_twice_is_a_usage_error(tmp_path, capsys):
    path = _copy_plate(tmp_path / "user")
    twice = tmp_path / "user" / ".." / "user" / "plate.toml"
    assert main(["run", "--case-file", str(path), "--case-file", str(twice),
                 "--report-dir", str(tmp_path / "report")]) == EXIT_USAGE
    assert "twice" in capsys.readouterr().err


def test_same_named_case_files_do_not_collide(tmp_path, capsys):
    """a/plate.toml (E = 200) and b/plate.toml (E = 400): two labels, two nodal outputs,
    two baseline files beside their case files, and each keeps its own answer."""
    first, second = _copy_plate(tmp_path / "a"), _copy_plate(tmp_path / "b", young=400.0)
    report = tmp_path / "report"
    argv = ["run", "--case-file", str(first), "--case-file", str(second), "--adapters", "reference",
            "--report-dir", str(report), "--cache-dir", str(tmp_path / "cache"), "--quiet"]
    assert main(argv + ["--update-baselines"]) == EXIT_PASS
    nodal = sorted(p.name for p in (report / "nodal").iterdir())
    assert nodal == ["a-plate_L0.vtu", "a-plate_L0_reference.npz",
                     "b-plate_L0.vtu", "b-plate_L0_reference.npz"]
    import json

    stored = {folder: json.loads((tmp_path / folder / "baselines" / "plate.toml.json").read_text())
              for folder in ("a", "b")}
    energy = {folder: stored[folder]["values"]["0"]["reference:superlu"]["strain_energy"]
              for folder in stored}
    # Same load, twice the stiffness: half the strain energy (linear elasticity), to round-off.
    assert energy["b"] == pytest.approx(energy["a"] / 2, rel=1e-12)
    # Each file alone finds its own baseline again, whatever else the run holds.
    shutil.rmtree(report)
    assert main(["run", "--case-file", str(second), "--adapters", "reference", "--report-dir",
                 str(report), "--cache-dir", str(tmp_path / "cache"), "--quiet"]) == EXIT_PASS
    checks = json.loads((report / "checks.json").read_text())
    assert {c["status"] for c in checks if c["source"] == "baseline"} == {"passed"}


def test_failure_lines_are_not_prefixed_twice(tmp_path, capsys):
    """Each failed check is printed once as `name: FAILED quantity: …`, never
    `FAILED name: FAILED …`."""
    status = main(["run", "--cases", "square", "--levels", "0", "--adapters",
                   "reference,tests.fault_adapters:ShiftedAdapter", "--report-dir",
                   str(tmp_path / "report"), "--cache-dir", str(tmp_path / "cache"),
                   "--baseline-dir", str(tmp_path / "baselines"), "--quiet"])
    out = capsys.readouterr().out
    failed = [line for line in out.splitlines() if "FAILED" in line]
    assert status == 1 and failed
    assert all(line.count("FAILED") == 1 for line in failed)


def test_adapters_are_probed_in_the_background_jobs_at_a_time(monkeypatch):
    # femcheck run asks every selected adapter's available() while it validates the
    # Problems, at most --jobs at a time, and waits for the answers before the run (which
    # then finds them remembered instead of probing each framework a second time)
    import threading
    import time

    from femcheck.adapters import ADAPTERS
    from femcheck.adapters.reference_adapter import ReferenceAdapter
    from femcheck.runner import probe_availability

    running, seen, lock = [], [], threading.Lock()

    class SlowToProbe(ReferenceAdapter):
        def available(self):
            with lock:
                running.append(1)
                seen.append((threading.current_thread().name, len(running)))
            time.sleep(0.2)
            with lock:
                running.pop()
            return True, ""

    for name in ("slow_a", "slow_b", "slow_c"):
        monkeypatch.setitem(ADAPTERS, name, SlowToProbe)
    started = time.perf_counter()
    answered = probe_availability(["slow_a", "slow_b", "slow_c", "tests:Mine"], 2)
    assert time.perf_counter() - started < 0.15  # returned before any answer
    answered()
    assert len(seen) == 3  # the built-in names only: a user's adapter is asked in its child
    assert all(thread.startswith("femcheck-probe-") for thread, _ in seen)
    assert max(concurrent for _, concurrent in seen) <= 2
