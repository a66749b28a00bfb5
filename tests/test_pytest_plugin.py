"""femcheck's pytest plugin, tested as a user meets it: test files run by pytest in a
subprocess (pytest's ``pytester``), with the plugin given by ``-p`` so that these tests do
not depend on whether the ``pytest11`` entry point of this checkout is installed."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "python"


@pytest.fixture
def run_tests(pytester, monkeypatch):
    """Run pytest on the files written to ``pytester.path`` with femcheck's plugin."""
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")
    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # this checkout's femcheck, in every process

    def run(*arguments: str):
        return pytester.runpytest_subprocess("-p", "femcheck.pytest_plugin", "-p",
                                             "no:cacheprovider", *arguments)

    return run


def test_the_plugin_is_declared_as_a_pytest11_entry_point():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert declared["project"]["entry-points"]["pytest11"] == {"femcheck": "femcheck.pytest_plugin"}


BASELINE_TEST = """
import os

def test_values(femcheck_baseline):
    femcheck_baseline.check({"a": 1.0, "b": float(os.environ.get("B", "2.0"))})
"""


def test_a_baseline_is_written_checked_kept_on_failure_and_regenerated(pytester, run_tests,
                                                                         monkeypatch):
    pytester.makepyfile(test_numbers=BASELINE_TEST)
    stored = pytester.path / "test_numbers" / "test_values.json"
    obtained = stored.with_name("test_values.obtained.json")

    first = run_tests()  # no baseline yet: written, and the test fails so that CI notices
    first.assert_outcomes(failed=1)
    first.stdout.fnmatch_lines(["*no baseline yet; wrote 2 values*re-run*"])
    assert json.loads(stored.read_text())["values"] == {"a": 1.0, "b": 2.0}

    run_tests().assert_outcomes(passed=1)

    monkeypatch.setenv("B", "2.5")  # a changed result: fails, names b only, keeps obtained
    changed = run_tests()
    changed.assert_outcomes(failed=1)
    changed.stdout.fnmatch_lines(["*1 of 2 values differ*", "*b*obtained 2.5*expected 2*"])
    assert "FAILED a" not in changed.stdout.str()
    assert json.loads(obtained.read_text())["values"]["b"] == 2.5
    assert json.loads(stored.read_text())["values"]["b"] == 2.0  # the baseline is untouched

    monkeypatch.setenv("B", str(2.0 * (1 + 1e-12)))  # within the default rtol 1e-8: passes
    run_tests().assert_outcomes(passed=1)

    monkeypatch.setenv("B", "2.5")
    regenerated = run_tests("--femcheck-regen")
    regenerated.assert_outcomes(failed=1)
    regenerated.stdout.fnmatch_lines(["*updated 1 of 2 values*", "*updated b: 2.0 → 2.5*"])
    assert "updated a" not in regenerated.stdout.str()
    assert json.loads(stored.read_text())["values"] == {"a": 1.0, "b": 2.5}
    assert not obtained.exists()

    run_tests().assert_outcomes(passed=1)


CROSSCHECK_TEST = f"""
import sys

import pytest

sys.path.insert(0, {str(EXAMPLES)!r})
from plate_tension import plate  # noqa: E402

from femcheck.contracts.checks import Tolerance  # noqa: E402


def test_plate(femcheck_crosscheck, femcheck_baseline):
    result = femcheck_crosscheck(plate, adapters=["reference", "skfem"], levels=[0])
    zero = Tolerance(1e-9, 0.0, "sigma_yy is 0: round-off of stresses of size 100")
    femcheck_baseline.check_result(result, tolerances={{"probe:sigma_yy": zero}})


def test_plate_against_a_wrong_code(femcheck_crosscheck):
    femcheck_crosscheck(plate, adapters=["reference", "tests.fault_adapters:ShiftedAdapter"],
                        levels=[0])
"""


def test_the_crosscheck_fixture_passes_agreeing_codes_and_fails_a_wrong_one(pytester,
                                                                            run_tests):
    pytester.makepyfile(test_user_plate=CROSSCHECK_TEST)
    first = run_tests("-k", "test_plate and not wrong")
    first.assert_outcomes(failed=1)  # the baseline is written on the first run
    first.stdout.fnmatch_lines(["*no baseline yet*"])
    stored = json.loads((pytester.path / "test_user_plate" / "test_plate.json").read_text())
    assert "plate/L0/skfem:superlu/probe:sigma_xx" in stored["values"]
    run_tests("-k", "test_plate and not wrong").assert_outcomes(passed=1)

    wrong = run_tests("-k", "wrong")
    wrong.assert_outcomes(failed=1)
    wrong.stdout.fnmatch_lines(["*femcheck: * check(s) failed*",
                                "*max_diff_vs_oracle*tolerance*"])
