"""The benchmark's measurements: every run of a selection, and one row of medians per series point.

For every case × level × adapter × solver the Problem is solved ``repeats`` times, each run
in its own process through ``adapters.isolation.run_isolated`` (never from the result
cache: a cached result has no time). "wall" is the child's wall time seen from the harness
(start-up, imports, rebuilding the Problem and writing the result included); "compute" is
the sum of the phases timed inside the solver; "startup" is their difference. The errors of
the returned displacement against the exact solution are computed here, in the parent,
identically for every adapter.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from femcheck.measures import NORMS, PHASES

from .selection import BenchSelection

#: the columns a scaling exponent is fitted for
SCALED = tuple(f"time_{phase}" for phase in PHASES) + ("time_compute", "time_wall")


def measure(selection: BenchSelection, progress=lambda message: None
            ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(one row per run, one row per case × level × adapter × solver with medians and errors).

    The error norms are computed once all runs are done: their quadrature arrays would raise this
    process's peak memory, which the children it starts then report as theirs (see
    ``harness_peak_mb``).
    """
    from femcheck.adapters import get_adapter
    from femcheck.contracts.problem import build_problem
    from femcheck.contracts.solution import failed
    from femcheck.runner import problem_spec

    raw, results, pending = [], [], []
    for case in selection.cases:
        for level in selection.case_levels(case):
            spec = problem_spec(case, level, {})
            try:
                problem = build_problem(spec)
            except Exception as error:  # a level too large or a bad case: recorded, not raised
                problem, why = None, f"building the problem failed: {type(error).__name__}: {error}"
            for name in selection.adapters:
                for solver in selection.solvers:
                    label = f"{case} level {level} · {name}/{solver}"
                    if problem is None:
                        runs = [failed(name, case, level, why)]
                    else:
                        skip = _skip_reason(get_adapter, name, solver, problem)
                        runs = ([failed(name, case, level, skip, status="skipped")] if skip
                                else _repeat(name, spec, solver, selection, get_adapter(name),
                                             label, progress))
                    rows = [_run_row(case, level, problem, name, solver, k, s)
                            for k, s in enumerate(runs)]
                    raw += rows
                    results.append(_result_row(rows))
                    pending.append((results[-1], problem, [s.displacement for s in runs
                                                           if s.ok and s.displacement is not None]))
                    if runs[0].status == "skipped":
                        progress(f"{label}: skipped ({runs[0].reason[:100]})")
    for row, problem, displacements in pending:
        row.update(_errors(problem, displacements))
    return pd.DataFrame(raw), pd.DataFrame(results)


def _skip_reason(get_adapter, name: str, solver: str, problem) -> str:
    """Why ``name`` cannot run ``solver`` on ``problem`` here, or "" when it can."""
    try:
        adapter = get_adapter(name)
    except Exception as error:
        return f"adapter {name!r} not loadable: {type(error).__name__}: {error}"
    from femcheck.adapters.skips import skip_reason

    skip = skip_reason(adapter, problem)
    if skip is not None:
        return skip
    known = ("direct", "iterative", *adapter.direct_solvers, *adapter.iterative_solvers)
    if solver not in known:
        return f"{name} has no solver {solver!r}"
    return ""


def _repeat(name, spec, solver, selection: BenchSelection, adapter, label, progress) -> list:
    from femcheck.adapters.isolation import run_isolated

    n_ranks = adapter.ranks(selection.n_ranks)
    runs = []
    for k in range(selection.repeats):
        solution = run_isolated(name, spec, {"solver": solver}, timeout=selection.timeout,
                                n_ranks=n_ranks)
        runs.append(solution)
        progress(f"{label} run {k + 1}/{selection.repeats}: {solution.status} "
                 f"{solution.timings.get('wall', math.nan):.2f} s {solution.reason[:100]}".rstrip())
    return runs


def harness_peak_mb() -> float:
    """This (the harness) process's peak resident memory in MiB."""
    from femcheck.contracts.solution import peak_memory_mb

    return peak_memory_mb()


def compute_time(timings: dict[str, float]) -> float:
    """Seconds spent in the solver's own phases (mesh, assembly, solve, postprocess)."""
    present = [timings[phase] for phase in PHASES if phase in timings]
    return float(sum(present)) if present else math.nan


def _run_row(case, level, problem, adapter, solver, repeat, solution) -> dict:
    info = solution.solver
    row = {"case": case, "level": level, "n_dofs": problem.n_dofs if problem else None,
           "adapter": adapter, "solver": solver, "repeat": repeat, "status": solution.status,
           "reason": solution.reason, "solver_name": info.name if info else None,
           "iterations": info.iterations if info else None, "n_ranks": solution.n_ranks,
           "peak_memory_mb": solution.peak_memory_mb,
           # Linux carries a process's peak RSS (ru_maxrss) over fork + exec into its children,
           # so a child's peak_memory_mb is never below this; a value equal to it is a floor
           "harness_peak_mb": harness_peak_mb()}
    for phase in PHASES:
        row[f"time_{phase}"] = solution.timings.get(phase, math.nan)
    row["time_compute"] = compute_time(solution.timings)
    row["time_wall"] = solution.timings.get("wall", math.nan)
    return row


def _result_row(rows: list[dict]) -> dict:
    """Medians over the successful repeats (the errors are added by ``measure``)."""
    ok = [row for row in rows if row["status"] == "ok"]
    first = ok[0] if ok else rows[0]
    keys = ("case", "level", "n_dofs", "adapter", "solver", "solver_name", "n_ranks")
    row = {key: first[key] for key in keys}
    row["status"] = "ok" if ok else first["status"]
    row["repeats_ok"] = f"{len(ok)}/{len(rows)}"
    reasons = {r["reason"] for r in rows if r["status"] != "ok" and r["reason"]}
    row["reason"] = "; ".join(sorted(reasons))
    if not ok:
        return row
    for column in SCALED + ("iterations", "peak_memory_mb", "harness_peak_mb"):
        values = [r[column] for r in ok if r[column] is not None and not _isnan(r[column])]
        row[column] = float(np.median(values)) if values else math.nan
    row["time_startup"] = row["time_wall"] - row["time_compute"]
    row["wall_per_dof_us"] = 1e6 * row["time_wall"] / row["n_dofs"]
    row["compute_per_dof_us"] = 1e6 * row["time_compute"] / row["n_dofs"]
    return row


def _isnan(value) -> bool:
    return isinstance(value, float) and math.isnan(value)


def _errors(problem, displacements: list[np.ndarray]) -> dict:
    """Absolute and relative error norms of the first displacement; the spread of the repeats."""
    from femcheck.reference.errors import error_norms

    if not displacements:
        return {}
    try:
        norms = error_norms(problem, displacements[0])
    except ValueError as error:  # a displacement of the wrong shape: the run's own fault
        return {"status": "failed", "reason": f"no error norms: {error}"}
    errors = {}
    for norm in NORMS:
        errors[f"{norm}_error"] = norms[norm]
        exact = norms[f"{norm}_exact"]
        errors[f"{norm}_relative_error"] = norms[norm] / exact if exact else math.nan
    scale = float(np.max(np.abs(displacements[0]))) or 1.0
    # the repeats solve the identical system: any spread is a non-deterministic solver
    errors["repeat_difference"] = max((float(np.max(np.abs(u - displacements[0]))) / scale
                                       for u in displacements[1:]), default=0.0)
    return errors
