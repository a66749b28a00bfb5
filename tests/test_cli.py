"""The femcheck command and the harness end to end: exit codes, report files, checks,
the cache, and — the negative tests — a framework with a deliberate mistake fails the
run with a diagnosis of what the mistake looks like."""

import dataclasses
import json
import subprocess
import sys
from xml.etree import ElementTree

import pandas as pd
import pytest

from femcheck.cli import EXIT_FAIL, EXIT_PASS, EXIT_USAGE, main
from femcheck.harness import run_suite
from femcheck.runner import Selection

FAULTS = "tests.fault_adapters"


SELECTION_FIELDS = {field.name for field in dataclasses.fields(Selection)}


def _run(tmp_path, **kwargs):
    """run_suite with Selection's fields (cases, adapters, levels, ...) and run keywords
    mixed, writing into tmp_path."""
    what = {key: kwargs.pop(key) for key in list(kwargs) if key in SELECTION_FIELDS}
    how = dict(report_dir=tmp_path / "report", cache_dir=tmp_path / "cache",
               baseline_dir=tmp_path / "baselines", quiet=True)
    return run_suite(Selection(**what), **(how | kwargs))


@pytest.mark.parametrize("argv", [
    ["run", "--cases", "no-such-case"],
    ["run", "--adapters", "no-such-adapter"],
    ["run", "--levels", "one,two"],
    ["run", "--levels", "-1"],
    ["run", "--ranks", "0"],
    ["run", "--solver", "gauss-seidel"],
    ["run", "--param", "E"],
    ["run", "--case-file", "/no/such/file.json"],
    [],
])
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == EXIT_USAGE


def test_argparse_errors_exit_2():
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--no-such-option"])
    assert exit_info.value.code == EXIT_USAGE


def test_help_and_list_work_from_the_console_script():
    help_text = subprocess.run([sys.executable, "-m", "femcheck", "--help"], capture_output=True,
                               text=True)
    assert help_text.returncode == 0 and "femcheck run" in help_text.stdout
    listing = subprocess.run([sys.executable, "-m", "femcheck", "list"], capture_output=True,
                             text=True)
    assert listing.returncode == 0
    for name in ("cantilever", "manufactured3d", "reference", "skfem", "fenicsx"):
        assert name in listing.stdout


def test_a_run_writes_every_report_file_and_passes(tmp_path):
    argv = ["run", "--cases", "square,patch2d", "--adapters", "reference,skfem", "--levels", "0,1",
            "--report-dir", str(tmp_path / "report"), "--cache-dir", str(tmp_path / "cache"),
            "--baseline-dir", str(tmp_path / "baselines"), "--quiet", "--update-baselines"]
    assert main(argv) == EXIT_PASS
    report = tmp_path / "report"
    for name in ("index.md", "index.html", "results.csv", "results.json", "convergence.csv",
                 "checks.json", "junit.xml", "environment.json", "timings.png"):
        assert (report / name).is_file(), name
    rows = pd.read_csv(report / "results.csv")
    assert len(rows) == 2 * 2 * 2  # cases × levels × adapters
    assert set(rows["status"]) == {"ok"}
    assert (report / "nodal" / "square_L1.vtu").is_file()
    assert (report / "nodal" / "square_L1_skfem.npz").is_file()
    html = (report / "index.html").read_text()
    assert "data:image/png;base64," in html and "PASS" in html
    ElementTree.parse(report / "junit.xml")  # well-formed
    # the baselines written above now gate a second run: it passes, from the cache
    assert main(argv[:-1]) == EXIT_PASS
    rows = pd.read_csv(report / "results.csv")
    assert rows["cached"].all()
    checks = json.loads((report / "checks.json").read_text())
    assert any(c["source"] == "baseline" and c["status"] == "passed" for c in checks)


def test_a_changed_baseline_fails_the_run_with_obtained_expected_and_difference(tmp_path):
    result, _ = _run(tmp_path, cases=["square"], adapters=["reference"], levels=[0],
                     update_baselines=True)
    assert not result.failures
    stored = tmp_path / "baselines" / "square.json"
    data = json.loads(stored.read_text())
    entry = data["values"]["0"]["reference:superlu"]
    entry["strain_energy"] *= 1 + 1e-6  # a regression far above the baseline tolerance (1e-8)
    stored.write_text(json.dumps(data))
    result, _ = _run(tmp_path, cases=["square"], adapters=["reference"], levels=[0])
    [failure] = result.failures
    assert failure.source == "baseline" and "strain_energy" in failure.name
    for word in ("obtained", "expected", "difference", "tolerance"):
        assert word in failure.message


def test_wrong_plane_mode_fails_and_is_diagnosed(tmp_path):
    result, index = _run(tmp_path, cases=["cantilever"], levels=[2, 3],
                         adapters=["reference", "skfem", f"{FAULTS}:WrongPlaneModeAdapter"])
    failed = {(c.adapter, c.quantity) for c in result.failures}
    wrong = f"{FAULTS}:WrongPlaneModeAdapter"
    assert (wrong, "max_diff_vs_oracle") in failed
    assert not any(adapter == "skfem" for adapter, _ in failed)  # the correct framework passes
    diagnosed = [r.diagnosis for r in result.rows if r.adapter == wrong]
    assert diagnosed and all("plane" in d for d in diagnosed), diagnosed
    assert "plane" in index.read_text()
    argv = ["run", "--cases", "cantilever", "--levels", "2", "--adapters", f"reference,{wrong}",
            "--report-dir", str(tmp_path / "r2"), "--cache-dir", str(tmp_path / "cache"),
            "--baseline-dir", str(tmp_path / "baselines"), "--quiet"]
    assert main(argv) == EXIT_FAIL


def test_rigid_shift_is_diagnosed_as_a_boundary_condition_mismatch(tmp_path):
    result, _ = _run(tmp_path, cases=["square"], levels=[2],
                     adapters=["reference", f"{FAULTS}:ShiftedAdapter"])
    [row] = [r for r in result.rows if r.adapter.endswith("ShiftedAdapter")]
    assert "rigid" in row.diagnosis


def test_a_crashing_adapter_fails_the_run_but_keeps_the_others(tmp_path):
    result, _ = _run(tmp_path, cases=["square"], levels=[0],
                     adapters=["reference", "tests.test_adapters_isolation:CrashingAdapter",
                               "skfem"])
    statuses = {r.adapter: r.status for r in result.rows}
    assert statuses["reference"] == "ok" and statuses["skfem"] == "ok"
    assert statuses["tests.test_adapters_isolation:CrashingAdapter"] == "failed"
    assert [c.quantity for c in result.failures] == ["run"]


def test_a_case_loaded_from_a_mesh_file_runs_through_every_adapter(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parent.parent / "examples" / "plate.toml"
    argv = ["run", "--case-file", str(example), "--report-dir", str(tmp_path / "report"),
            "--cache-dir", str(tmp_path / "cache"), "--baseline-dir", str(tmp_path / "baselines"),
            "--quiet"]
    assert main(argv) == EXIT_PASS
    rows = pd.read_csv(tmp_path / "report" / "results.csv")
    assert set(rows["case"]) == {"plate"}
    assert set(rows["status"]) == {"ok"}
    from femcheck.adapters import ADAPTERS, get_adapter

    # every available adapter (the optional frameworks too, where installed)
    assert set(rows["adapter"]) == {name for name in ADAPTERS if get_adapter(name).available()[0]}
    assert {"reference", "skfem", "fenicsx"} <= set(rows["adapter"])
    assert rows["probe:corner_uy"].notna().all()
    # the frameworks really were compared with the oracle (not skipped)
    assert rows.loc[rows["adapter"] != "reference", "max_diff_vs_oracle"].max() < 1e-10


def test_the_cli_builds_each_case_file_and_coarsest_level_once(tmp_path, monkeypatch):
    """The build that validates the input before the run is the one the run uses: each case
    file and each case's coarsest level is built once in the harness (the isolated children
    rebuild their own from the spec); finer levels are built by the run."""
    from pathlib import Path

    from femcheck import cases

    built = []

    def counted(original, label):
        def build(*args, **kwargs):
            built.append(label(*args, **kwargs))
            return original(*args, **kwargs)
        return build

    monkeypatch.setattr(cases.mesh_file, "load_case",
                        counted(cases.mesh_file.load_case, lambda path, *level: Path(path).name))
    monkeypatch.setattr(cases, "build",
                        counted(cases.build, lambda name, level, **params: f"{name}@{level}"))
    example = Path(__file__).resolve().parent.parent / "examples" / "plate.toml"
    argv = ["run", "--case-file", str(example), "--cases", "square", "--levels", "0,1",
            "--adapters", "reference", "--report-dir", str(tmp_path / "report"),
            "--cache-dir", str(tmp_path / "cache"), "--baseline-dir", str(tmp_path / "baselines"),
            "--quiet"]
    assert main(argv) == EXIT_PASS
    assert sorted(built) == ["plate.toml", "square@0", "square@1"]
