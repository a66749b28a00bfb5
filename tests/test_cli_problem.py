"""``femcheck run --problem module:function``: a Python factory (femcheck.api's
``module:function``) through the command, with its checks and report, solved in isolated
children like any case; usage errors (exit 2) that name the bad module or function."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from femcheck.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "python" / "plate_tension.py"

#: a factory stating a published value of its probe 1 % off the exact one: it must fail
WRONG_PUBLISHED = '''
from dataclasses import replace

import numpy as np

from femcheck.contracts.reference_values import ReferenceValue
from {module} import exact_displacement, plate


def wrong_plate(level):
    exact = exact_displacement(np.array([[1.3, 0.4]]))[0, 0]  # the probe's point
    return replace(plate(level), published=(ReferenceValue(
        "probe:ux_at_point", 1.01 * exact, 0.0, 1e-6, "a wrong book", "finest"),))
'''


@pytest.fixture
def factories(tmp_path, monkeypatch):
    """The plate example under a module name of this test's own (cached imports of another
    test's folder cannot answer), in the current directory, as a user would have it."""
    module = f"plates_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{module}.py").write_text(EXAMPLE.read_text())
    (tmp_path / f"wrong_{module}.py").write_text(WRONG_PUBLISHED.format(module=module))
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    return module


def test_a_factory_may_be_called_cases_now_that_femchecks_floors_are_under_its_name(
        tmp_path, monkeypatch):
    """femcheck claims no top-level ``cases``, ``reference``, ``adapters`` or ``contracts``:
    a user's own ``cases.py`` is the one imported, in the harness and in every child."""
    (tmp_path / "cases.py").write_text(EXAMPLE.read_text())
    (tmp_path / "reference").mkdir()  # a user's folder of the oracle's name: not femcheck's
    (tmp_path / "reference" / "__init__.py").write_text("raise RuntimeError('not femcheck')\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(__import__("sys").modules, "cases", raising=False)
    assert run(tmp_path, "--problem", "cases:plate", "--adapters", "reference,skfem") == 0
    rows = json.loads((tmp_path / "report" / "results.json").read_text())
    assert {(r["adapter"], r["status"]) for r in rows} == {("reference", "ok"), ("skfem", "ok")}


def run(tmp_path: Path, *arguments: str) -> int:
    return main(["run", *arguments, "--levels", "0", "--report-dir", str(tmp_path / "report"),
                 "--baseline-dir", str(tmp_path / "baselines"), "--no-cache", "--quiet"])


def test_a_factory_runs_with_its_checks_and_report(tmp_path, factories):
    status = run(tmp_path, "--problem", f"{factories}:plate", "--adapters", "reference,skfem")
    assert status == 0
    checks = json.loads((tmp_path / "report" / "checks.json").read_text())
    assert {c["case"] for c in checks} == {"plate"}  # the label: the function's name
    assert {c["adapter"] for c in checks} >= {"reference", "skfem"}
    oracle = [c for c in checks if c["adapter"] == "skfem" and c["source"] == "oracle"]
    analytic = [c for c in checks if c["source"] == "analytic"]
    assert oracle and analytic and all(c["passed"] for c in oracle + analytic)
    rows = json.loads((tmp_path / "report" / "results.json").read_text())
    assert {(r["case"], r["adapter"], r["status"]) for r in rows} == {
        ("plate", "reference", "ok"), ("plate", "skfem", "ok")}
    assert "plate" in (tmp_path / "report" / "index.md").read_text()


def test_a_factory_with_a_wrong_published_value_fails_the_run(tmp_path, factories):
    """Negative test: the factory's published probe value, 1 % off, fails the run."""
    status = run(tmp_path, "--problem", f"wrong_{factories}:wrong_plate", "--adapters",
                 "reference")
    assert status == 1
    checks = json.loads((tmp_path / "report" / "checks.json").read_text())
    failed = [c["name"] for c in checks if not c["passed"] and c["status"] != "missing"]
    assert failed == ["wrong_plate/reference/published:probe:ux_at_point@L0"]


@pytest.mark.parametrize("spec,named", [
    ("no_such_module_here:plate", "no module 'no_such_module_here'"),
    ("{module}:no_such_function", "has no function 'no_such_function'"),
    ("{module}", "expected module:function"),
])
def test_a_missing_module_or_function_is_a_usage_error_naming_it(tmp_path, factories, capsys,
                                                                  spec, named):
    status = run(tmp_path, "--problem", spec.format(module=factories), "--adapters", "reference")
    assert status == 2
    error = capsys.readouterr().err
    assert f"--problem {spec.format(module=factories)}" in error and named in error
    assert not (tmp_path / "report").exists()  # refused before anything ran


def test_a_factory_that_raises_is_a_usage_error_naming_it(tmp_path, factories, capsys):
    (tmp_path / f"raising_{factories}.py").write_text(
        "def plate(level):\n    raise ValueError('no mesh for this level')\n")
    status = run(tmp_path, "--problem", f"raising_{factories}:plate", "--adapters", "reference")
    assert status == 2
    error = capsys.readouterr().err
    assert f"--problem raising_{factories}:plate (level 0)" in error
    assert "no mesh for this level" in error


def test_two_factories_of_one_name_are_refused(tmp_path, factories, capsys):
    status = run(tmp_path, "--problem", f"{factories}:plate", "--problem",
                 f"wrong_{factories}:plate", "--adapters", "reference")
    assert status == 2
    error = capsys.readouterr().err
    assert f"factory wrong_{factories}:plate would have the case label 'plate', as factory " \
           f"{factories}:plate" in error


SLOW_PLATE = '''
import time

from {module} import plate as quick_plate


def plate(level):
    time.sleep(1.5)  # a Problem that takes a while to build, as a million-dof one does
    return quick_plate(level)
'''


def test_the_runs_wall_time_counts_building_the_problem_and_every_report_file(
        tmp_path, factories, capsys):
    """The time femcheck reports is the run's: the Problems built and validated before the
    solves (here 1.5 s of it) and every report file, not only the solves and analysis."""
    import time

    (tmp_path / f"slow_{factories}.py").write_text(SLOW_PLATE.format(module=factories))
    started = time.perf_counter()
    assert run(tmp_path, "--problem", f"slow_{factories}:plate", "--adapters", "reference") == 0
    elapsed = time.perf_counter() - started
    page = (tmp_path / "report" / "index.md").read_text()
    [line] = [line for line in page.splitlines() if line.startswith("- wall time:")]
    built = float(line.split("problems built and validated ")[1].split(" s")[0])
    reported = float(page.split(" s**")[0].rsplit(", ", 1)[1])
    assert built >= 1.5  # the factory's own sleep, in the parent, before any solve
    # everything but the page itself and the folder's rename: well under 0.5 s here; the
    # page shows one decimal, so the shown time may exceed the elapsed one by 0.05 s
    assert elapsed - 0.5 <= reported <= elapsed + 0.05
