"""The example in ``femcheck --help`` passes, and its order checks say which levels they
fitted; the pre-asymptotic levels it once used fail, saying they were two levels only."""

from __future__ import annotations

import json
import shlex

import pytest

from femcheck.cli import DESCRIPTION, main
from femcheck.usage import EXIT_FAIL, EXIT_PASS

[EXAMPLE] = [line.strip() for line in DESCRIPTION.splitlines()
             if "femcheck run --cases" in line]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One result cache for both runs: level 2 is solved once."""
    return tmp_path_factory.mktemp("example-cache")


def run_example(arguments: list[str], folder, cache) -> tuple[int, list[dict]]:
    status = main([*arguments, "--report-dir", str(folder / "report"), "--cache-dir",
                   str(cache), "--baseline-dir", str(folder / "baselines"), "--quiet"])
    checks = json.loads((folder / "report" / "checks.json").read_text())
    return status, [c for c in checks if c["quantity"].startswith("order:")]


@pytest.mark.slow
def test_the_help_example_passes_and_names_the_levels_it_fitted(tmp_path, cache):
    arguments = shlex.split(EXAMPLE)[1:]  # without the program name
    status, orders = run_example(arguments, tmp_path, cache)
    assert status == EXIT_PASS
    assert orders and all(c["passed"] for c in orders)
    for check in orders:  # rates 1.94, 1.98 at levels 2-4 (cases/case_checks.py): all three used
        assert "fitted over levels 2,3,4" in check["reason"], check["reason"]


@pytest.mark.slow
def test_pre_asymptotic_levels_fail_the_order_check_and_say_two_levels(tmp_path, cache):
    arguments = shlex.split(EXAMPLE)[1:]
    arguments[arguments.index("--levels") + 1] = "0,1,2"  # rates 1.39, 1.79: not settled
    status, orders = run_example(arguments, tmp_path, cache)
    assert status == EXIT_FAIL
    [l2] = [c for c in orders if c["quantity"] == "order:l2_error" and c["adapter"] == "skfem"]
    assert not l2["passed"] and l2["obtained"] == pytest.approx(1.79, abs=0.01)
    assert "fitted over two levels only (1,2)" in l2["reason"]
