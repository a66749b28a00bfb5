"""femcheck's pytest plugin (entry point ``pytest11``): fixtures that cross-check a user's
Problem through adapters and guard its results with baselines beside the test file.

- ``femcheck_crosscheck(factory, adapters=..., levels=...)`` runs the factory's Problems
  through the adapters (``femcheck.api.run``: isolated, cached) and fails the test with the
  checks' messages (obtained, expected, difference, tolerance, reason) when any fails;
  it returns the ``api.Result``.
- ``femcheck_baseline.check(values)`` compares named numbers (or ``check_result(result)``:
  a Result's energies and probes) with ``<test folder>/<test module>/<test name>.json``,
  in the manner of pytest-regressions: a missing file is written and the test fails
  ("re-run"); a mismatch fails with every changed value and keeps the obtained values in
  ``<test name>.obtained.json`` beside it; ``--femcheck-regen`` rewrites only the values that
  changed (the others keep their stored bits) and fails naming just those as updated.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Callable, Mapping

import pytest

from femcheck.contracts.checks import DEFAULT_TOLERANCES, Check, Tolerance, evaluate
from femcheck.contracts.solution import atomic_write

#: the default tolerance of a baseline value: a re-run of the same code (contracts.checks)
BASELINE_TOLERANCE = DEFAULT_TOLERANCES["baseline"]


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("femcheck")
    group.addoption("--femcheck-regen", action="store_true", default=False,
                    help="rewrite the femcheck_baseline values that changed (only those)")


def _cache_dir(request: pytest.FixtureRequest, tmp_path_factory) -> Path:
    """femcheck's result cache inside pytest's cache folder (kept between sessions), or a
    temporary folder when pytest's cache is off."""
    cache = getattr(request.config, "cache", None)
    if cache is not None:
        return Path(cache.mkdir("femcheck-results"))
    return tmp_path_factory.mktemp("femcheck-results")


@pytest.fixture
def femcheck_crosscheck(request, tmp_path, tmp_path_factory) -> Callable:
    """A function that runs Problems through adapters and fails the test on a failed check."""
    from femcheck import api

    def crosscheck(problems, *, adapters=api.DEFAULT_ADAPTERS, levels=(0,), **run_options):
        run_options.setdefault("cache_dir", _cache_dir(request, tmp_path_factory))
        # baselines are femcheck_baseline's job: the run's own go to a scratch folder
        run_options.setdefault("baseline_dir", tmp_path / "run-baselines")
        result = api.run(problems, adapters=adapters, levels=levels,
                         report_dir=tmp_path / "femcheck-report", **run_options)
        if not result.passed:
            messages = "\n".join(f"  {message}" for message in result.failures)
            pytest.fail(f"femcheck: {len(result.failures)} check(s) failed "
                        f"(report: {result.report}):\n{messages}", pytrace=False)
        return result

    return crosscheck


def result_values(result, quantities: tuple[str, ...] | None = None) -> dict[str, float]:
    """A Result's baseline values: ``L<level>/<adapter>:<solver>/<quantity>`` for every
    finished row, quantity the strain energy and every probe (or ``quantities``)."""
    rows = result.rows
    if quantities is None:
        quantities = ("strain_energy", *(c for c in rows.columns
                                         if c.startswith("probe:") and c.count(":") == 1))
    values = {}
    for row in rows[rows["status"] == "ok"].to_dict("records"):
        for quantity in quantities:
            value = row.get(quantity)
            if value is not None and not (isinstance(value, float) and math.isnan(value)):
                key = f"{row['case']}/L{row['level']}/{row['adapter']}:{row['solver']}/{quantity}"
                values[key] = float(value)
    return values


class Baseline:
    """Named values against the JSON file of one test (see the module docstring)."""

    def __init__(self, path: Path, regen: bool):
        self.path, self.regen = path, regen

    @property
    def obtained_path(self) -> Path:
        return self.path.with_name(self.path.stem + ".obtained.json")

    def stored(self) -> dict[str, float] | None:
        if not self.path.exists():
            return None
        data = json.loads(self.path.read_text())
        if not isinstance(data, dict) or not isinstance(data.get("values"), dict):
            raise ValueError(f"baseline {self.path} is not a femcheck_baseline file")
        return data["values"]

    def _write(self, path: Path, values: Mapping[str, float]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"test": self.path.stem, "values": dict(sorted(values.items()))},
                          indent=2)
        atomic_write(path, lambda stream: stream.write((text + "\n").encode()))

    def check(self, values: Mapping[str, float], *,
              tolerances: Mapping[str, Tolerance | Mapping] | None = None,
              default_tolerance: Tolerance = BASELINE_TOLERANCE) -> None:
        """Fail the test unless every value matches its stored one within its tolerance.

        tolerances: value name, or the quantity ending it (``probe:sigma_yy``), ->
        Tolerance(atol, rtol, reason) (or a dict of those keys), e.g. an atol for a
        quantity that is zero up to round-off. Default: rtol 1e-8 (a re-run's round-off).
        """
        values = {str(k): float(v) for k, v in values.items()}
        bad = [k for k, v in values.items() if not math.isfinite(v)]
        if bad:
            pytest.fail(f"femcheck_baseline: non-finite values {bad}", pytrace=False)
        stored = self.stored()
        if stored is None:
            self._write(self.path, values)
            pytest.fail(f"femcheck_baseline: no baseline yet; wrote {len(values)} values to "
                        f"{self.path}: re-run to check against it", pytrace=False)
        results = {}
        tolerances = dict(tolerances or {})
        for name, obtained in values.items():
            quantity = name.rsplit("/", 1)[-1]  # a tolerance may be given per quantity
            tol = _tolerance(tolerances.get(name, tolerances.get(quantity, default_tolerance)))
            check = Check(name, stored.get(name), tol.atol, tol.rtol, "baseline", tol.reason)
            results[name] = evaluate(check, obtained)
        failed = {name: r for name, r in results.items() if not r.passed}
        if not failed:
            self.obtained_path.unlink(missing_ok=True)
            return
        if self.regen:
            updated = {**stored, **{name: values[name] for name in failed}}
            self._write(self.path, updated)
            self.obtained_path.unlink(missing_ok=True)
            listing = "\n".join(f"  updated {name}: {_number(stored.get(name))} → "
                                f"{_number(values[name])}" for name in sorted(failed))
            pytest.fail(f"femcheck_baseline: --femcheck-regen updated {len(failed)} of "
                        f"{len(values)} values in {self.path} (the others unchanged):\n"
                        f"{listing}", pytrace=False)
        self._write(self.obtained_path, values)
        listing = "\n".join(f"  {r.message}" for r in failed.values())
        pytest.fail(f"femcheck_baseline: {len(failed)} of {len(values)} values differ from "
                    f"{self.path} (obtained values kept in {self.obtained_path}; "
                    f"--femcheck-regen rewrites the changed ones):\n{listing}", pytrace=False)

    def check_result(self, result, quantities: tuple[str, ...] | None = None,
                     **tolerance_options) -> None:
        """``check`` on a Result's energies and probes (``result_values``)."""
        self.check(result_values(result, quantities), **tolerance_options)


def _tolerance(given: Tolerance | Mapping) -> Tolerance:
    if isinstance(given, Tolerance):
        return given
    return Tolerance(float(given.get("atol", 0.0)), float(given.get("rtol", 0.0)),
                     str(given.get("reason", "stated by the test")))


def _number(value: float | None) -> str:
    return "missing" if value is None else repr(value)


@pytest.fixture
def femcheck_baseline(request) -> Baseline:
    """The baseline of this test: ``<test folder>/<test module>/<test name>.json``."""
    test_file = Path(str(request.node.fspath))
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", request.node.name).strip("._-")
    path = test_file.parent / test_file.stem / f"{name}.json"
    return Baseline(path, bool(request.config.getoption("femcheck_regen")))


__all__ = ["BASELINE_TOLERANCE", "Baseline", "femcheck_baseline", "femcheck_crosscheck",
           "pytest_addoption", "result_values"]
