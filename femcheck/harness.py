"""The harness: solve, analyse, study convergence, check, report — one call.

``run_suite`` is what ``femcheck run`` does. The pieces it strings together live in their
own modules: runner (solves, isolated and cached), compare, convergence, diagnosis,
checks (with the per-case check declarations in cases/case_checks.py) and report.
"""

from __future__ import annotations

import shlex
import shutil
import sys
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from femcheck import environment
from femcheck.cache import ResultCache
from femcheck.check_records import CheckRecord
from femcheck.contracts.problem import Problem
from femcheck.faults import UnusableFolder
from femcheck.measures import NORMS
from femcheck.result_rows import PROBE_ERROR_SUFFIX, ResultRow, group_rows
from femcheck.runner import (
    ORACLE,
    CaseLevel,
    RunResult,
    Selection,
    analyse_run,
    planned_runs,
    solve_all,
)

# Errors below this (relative to the exact solution's norm) are round-off: the case is
# solved exactly (patch tests) and an "order" fitted to them would be noise.
EXACT_TO_ROUNDOFF = 1e-10


def convergence_studies(rows: list[ResultRow], fit_levels: int | None = None) -> list[dict]:
    """Observed orders of the error norms, and three-grid studies of energies and probes.

    One record per (case, adapter, quantity); ``fit_levels`` fits the observed order on
    the finest N levels (by default: the levels in the asymptotic range, whose rates have
    settled; ``fitted_levels`` names them). Level-to-level rates are written back into
    the rows' ``rates`` (deal.II's ConvergenceTable columns, ``rate:<quantity>``).
    """
    from femcheck.convergence import asymptotic_order, grid_convergence, observed_order, rate_table

    records = []
    for (case, adapter), group in group_rows(rows, "case", "adapter").items():
        if len(group) < 2:
            continue
        h = np.array([row.h for row in group], dtype=float)
        levels = ",".join(str(row.level) for row in group)
        errors = _converging_errors(group)
        if errors:
            rates = rate_table(h, errors)
            for index, row in enumerate(group):
                for quantity in errors:
                    row.rates[quantity] = rates[f"{quantity} rate"].iloc[index]
        for quantity, values in errors.items():
            if fit_levels:
                finest = min(fit_levels, len(h))
                order = observed_order(h, values, finest)
                fitted = ",".join(str(row.level) for row in group[-finest:])
            else:  # the levels in the asymptotic range
                fit = asymptotic_order(h, values, [row.level for row in group])
                order, fitted = fit.order, ",".join(str(level) for level in fit.levels)
            records.append({
                "case": case, "adapter": adapter, "quantity": quantity, "study": "observed order",
                "levels": levels, "observed_order": order, "fitted_levels": fitted,
                "last_rate": float(np.log(values[-2] / values[-1]) / np.log(h[-2] / h[-1])),
            })
        if len(group) >= 3:
            probes = dict.fromkeys(f"probe:{name}" for row in group for name in row.probes)
            for quantity in ("strain_energy", *probes):
                values = np.array([_or_nan(row.quantity(quantity)) for row in group])
                if not np.isfinite(values).all():
                    continue
                study = grid_convergence(h, values)
                records.append({
                    "case": case, "adapter": adapter, "quantity": quantity, "study": "GCI",
                    "levels": levels, "observed_order": study.p, "convergence": study.convergence,
                    "extrapolated": study.phi_extrapolated, "gci_fine": study.gci21,
                    "asymptotic_ratio": study.asymptotic_ratio, "message": study.message,
                })
    return records


def _converging_errors(group: list[ResultRow]) -> dict[str, np.ndarray]:
    """The errors of ``group`` (one case and adapter, by level) whose order means something:
    every level has it, positive and above round-off relative to the exact solution (a
    patch test is solved exactly; an "order" fitted to its round-off would be noise)."""
    errors = {}
    for norm in NORMS:
        found = [row.errors.get(norm) for row in group]
        if all(e is not None and e.absolute > 0 and e.relative > EXACT_TO_ROUNDOFF
               for e in found):
            errors[f"{norm}_error"] = np.array([e.absolute for e in found], dtype=float)
    names = dict.fromkeys(name for row in group for name in row.probes)
    for name in names:
        probes = [row.probes.get(name) for row in group]
        if all(p is not None and p.exact is not None
               and p.error > EXACT_TO_ROUNDOFF * abs(p.exact) for p in probes):
            errors[f"probe:{name}{PROBE_ERROR_SUFFIX}"] = np.array([p.error for p in probes])
    return errors


def _or_nan(value: float | None) -> float:
    return np.nan if value is None else value


def diagnose_differences(runs: list[CaseLevel], rows: list[ResultRow],
                         checks: list[CheckRecord]) -> None:
    """Attach a diagnosis to every row whose cross-check against the oracle failed.

    The oracle's stiffness is passed along, so a misplaced load is located by where the
    force difference K·d sits, not only by where the displacement difference does.
    """
    from femcheck.diagnosis import diagnose
    from femcheck.reference import stiffness_matrix

    failed = {(c.case, c.level, c.adapter) for c in checks
              if c.source == "oracle" and not c.passed}
    by_key = {(r.case, r.level, r.adapter): r for r in rows}
    for run in runs:
        oracle = run.solutions.get(ORACLE)
        if run.problem is None or oracle is None or not oracle.ok:
            continue
        stiffness = None
        for name, solution in run.solutions.items():
            if (run.case, run.level, name) not in failed:
                continue
            if run.problem.nonlinear:  # another law, or a linear solve labelled nonlinear
                from femcheck.nonlinear_steps import diagnose_nonlinear

                named = diagnose_nonlinear(run.problem, solution, oracle)
                if named is not None:
                    by_key[(run.case, run.level, name)].diagnosis = named
                    continue
            if stiffness is None:
                stiffness = stiffness_matrix(run.problem)
            found = diagnose(run.problem, solution.displacement, oracle.displacement,
                             stiffness=stiffness)
            by_key[(run.case, run.level, name)].diagnosis = found.summary


def case_file_baseline_roots(selection: Selection) -> dict[str, tuple[Path, str]]:
    """A case file's baselines live beside it, in ``<its folder>/baselines/<file name>.json``
    (``plate.toml.json``): they belong to the user's benchmark, not to femcheck's own
    ``baselines/``, and a file name is unique in its folder whatever else the run holds."""
    from femcheck.runner import case_file_labels, file_name_safe

    return {label: (Path(path).resolve().parent / "baselines", file_name_safe(Path(path).name))
            for label, path in zip(case_file_labels(selection.case_files), selection.case_files)}


class Progress:
    """A progress bar on a terminal, one line per finished run otherwise."""

    def __init__(self, total: int, quiet: bool = False):
        self.total, self.done, self.quiet = total, 0, quiet
        self.started = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def __call__(self, message: str) -> None:
        self.done += 1
        if self.quiet:
            return
        elapsed = time.perf_counter() - self.started
        if self.tty:
            filled = int(30 * self.done / max(self.total, 1))
            sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} "
                             f"{elapsed:6.1f}s {message[:70]:70s}")
            if self.done == self.total:
                sys.stderr.write("\n")
        else:
            sys.stderr.write(f"[{self.done}/{self.total} {elapsed:6.1f}s] {message}\n")
        sys.stderr.flush()


def run_suite(
    selection: Selection,
    *,
    report_dir: Path,
    cache_dir: Path | None = None,
    baseline_dir: Path | None = None,
    use_cache: bool = True,
    update_baselines: bool = False,
    quiet: bool = False,
    fit_levels: int | None = None,
    built: Mapping[str, Problem] | None = None,
    analyse_while_solving: bool = True,
    started_at: float | None = None,
    backend=None,
) -> tuple[RunResult, Path]:
    """Run ``selection`` end to end and write the report; returns (result, index.md).

    The selection says what to run; the keywords say how and where to write: the report
    folder, the result cache (off with ``use_cache=False``), the baselines (when
    ``baseline_dir`` is None: baselines/, and each case file's own folder; rewritten with
    ``update_baselines``) and the
    number of finest levels an observed order is fitted on (``fit_levels``, all when None).
    ``built``: Problems the caller built already, by ``runner.spec_key`` (not built again).
    ``analyse_while_solving``: each case level's rows are made in a thread as soon as its
    last adapter is solved (its nodal files in another, waited for before the report is
    published), and a case's plots once its last level is, while later levels solve (the
    result is the same either way: a level's analysis depends on that level alone, a
    case's plots on its levels alone).
    ``started_at``: the ``time.perf_counter()`` the caller's run began at (the CLI's, before
    it built and validated the Problems), so that the run's wall time counts that too.
    ``backend``: the solves' backend opened already (``runner.prewarmed_backend``), which
    the run closes as it closes its own.
    """
    from femcheck.contracts.checks import DEFAULT_BASELINE_DIR
    from femcheck.published_checks import published_checks
    from femcheck.verdict import evaluate_checks

    started = time.perf_counter() if started_at is None else started_at
    cache = (ResultCache(cache_dir, enabled=use_cache) if cache_dir
             else ResultCache(enabled=use_cache))
    check_baseline_folder(Path(baseline_dir or DEFAULT_BASELINE_DIR))  # before anything is solved
    check_report_folder(Path(report_dir))
    progress = Progress(len(planned_runs(selection)) * len(selection.adapters), quiet)
    phases, mark = {}, time.perf_counter()
    if started_at is not None:
        phases["problems built and validated"] = mark - started_at

    def phase(name: str) -> None:
        nonlocal mark
        phases[name] = time.perf_counter() - mark
        mark = time.perf_counter()

    from femcheck.run_report import case_plots, stage_report_folder, write_nodal_level, write_report

    # the nodal files and each case's plots go straight into the report's staging folder
    nodal = stage_report_folder(Path(report_dir)) / "nodal" if analyse_while_solving else None
    analyser = ThreadPoolExecutor(1, thread_name_prefix="femcheck-analysis")
    analysed = {}  # id(run) → the future of its rows
    # a level's nodal files (seconds at 1e6 dofs) are written beside its analysis, the
    # checks and the report's other files; the folder is published once they are in
    nodal_writer = ThreadPoolExecutor(1, thread_name_prefix="femcheck-nodal")
    nodal_levels = []  # the futures of the levels' nodal files
    levels_left = Counter(case for case, _, _ in planned_runs(selection))
    case_rows: dict[str, list[ResultRow]] = {}
    drawn: dict[str, dict[str, list[Path]]] = {}  # each case's plots, once its last level is in

    def analyse_level(run: CaseLevel) -> list[ResultRow]:
        if nodal is not None:  # started first: at 1e6 dofs the longest part of the level's
            nodal.mkdir(exist_ok=True)  # analysis, which reads the same solutions meanwhile
            nodal_levels.append(nodal_writer.submit(write_nodal_level, run, nodal))
        rows = analyse_run(run, cache)
        if nodal is not None:
            case_rows.setdefault(run.case, []).extend(rows)
            levels_left[run.case] -= 1
            if levels_left[run.case] == 0:  # levels are analysed in planned order
                drawn[run.case] = draw_case(run.case, case_rows.pop(run.case))
        return rows

    def draw_case(case: str, rows: list[ResultRow]) -> dict[str, list[Path]]:
        frame = pd.DataFrame([row.as_flat_dict() for row in rows])
        ok = frame[frame["status"] == "ok"]
        if ok.empty:
            return {}
        studies = pd.DataFrame(convergence_studies(rows, fit_levels))  # the case's own
        return case_plots(case, ok, studies, nodal.parent, cache)

    def level_solved(run: CaseLevel) -> None:
        analysed[id(run)] = analyser.submit(analyse_level, run)

    try:
        runs = solve_all(selection, cache, progress, built,
                         level_solved if analyse_while_solving else None, backend)
        phase("solve")
        rows = [row for run in runs for row in (analysed.pop(id(run)).result()
                                                 if id(run) in analysed else analyse_level(run))]
        convergence = convergence_studies(rows, fit_levels)
        phase("analysis")
        checks = evaluate_checks(runs, rows, baseline_dir or DEFAULT_BASELINE_DIR,
                                 update_baselines,
                                 None if baseline_dir else case_file_baseline_roots(selection))
        # published values are judged against the rows and the GCI studies' Richardson values
        checks += published_checks(runs, [row.as_flat_dict() for row in rows], convergence)
        diagnose_differences(runs, rows, checks)
        phase("checks and diagnosis")
        versions = environment.library_versions()
        env = ({"femcheck": environment.femcheck_version(), "command": shlex.join(sys.argv)}
               | environment.machine() | {f"version {k}": v for k, v in versions.items()})
        duration = time.perf_counter() - started
        result = RunResult(selection, runs, rows, convergence, checks, env, duration, phases)
        index = write_report(result, Path(report_dir), cache, nodal_written=nodal is not None,
                             drawn_plots=drawn,
                             nodal_finished=lambda: [level.result() for level in nodal_levels])
    except BaseException:  # an interrupted or failed run leaves no staging folder behind
        analyser.shutdown(wait=True, cancel_futures=True)  # nothing is written after this
        nodal_writer.shutdown(wait=True, cancel_futures=True)
        if nodal is not None:
            shutil.rmtree(nodal.parent, ignore_errors=True)
        raise
    finally:
        analyser.shutdown(wait=True, cancel_futures=True)
        nodal_writer.shutdown(wait=True, cancel_futures=True)
    return result, index


def check_report_folder(folder: Path) -> None:
    """Raise UnusableFolder unless the report of ``folder`` can be written.

    The staging folder is made, test-written and removed again: the report itself is
    staged afresh at the end (run_report.write_report), and an interrupted run leaves nothing.
    """
    from femcheck.run_report import stage_report_folder

    try:
        shutil.rmtree(stage_report_folder(folder))
    except OSError as error:
        raise UnusableFolder("report", f"report folder {folder} cannot be written: "
                             f"{error.strerror or error}{_path_of(error)}") from None


def check_baseline_folder(folder: Path) -> Path:
    """``folder`` when it is a folder or a path that can become one.

    A file there (or above it) used to make every baseline "missing" without a word,
    which switched the regression checks off.
    """
    for path in (folder, *folder.parents):
        if path.exists():
            if not path.is_dir():
                what = "is a file" if path == folder else f"lies under {path}, which is a file"
                raise UnusableFolder("baseline", f"baseline folder {folder} {what}; "
                                     "expected a folder of <case>.json baselines")
            return folder
    return folder


def _path_of(error: OSError) -> str:
    return f" ({error.filename})" if error.filename else ""
