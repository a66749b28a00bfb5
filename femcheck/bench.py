"""femcheck bench: the work-precision benchmark — what each framework and solver costs to reach an error.

For every case × level × adapter × solver ("direct", "iterative" or a specific solver
name) the Problem is solved ``--repeats`` times, each run in its own process through
``adapters.isolation.run_isolated`` (never from the result cache: a cached result has no
time). The medians over the repeats (these machines are noisy) of the wall time, of each
phase's time and of the peak memory go into one row, with the errors of the returned
displacement against the exact solution (``reference.errors.error_norms``, computed here
in the parent, identically for every adapter). From these rows:

- the time per dof;
- the scaling exponents p of time ≈ c·dofsᵖ per phase (``femcheck.scaling``);
- for target relative errors, the cheapest (adapter, solver) that reaches each, with log
  time interpolated in log error between levels;
- plots: error against time and against dofs, time against dofs, time per phase.

"wall" is the child process's wall time seen from the harness (interpreter start-up,
imports, rebuilding the Problem from its spec and writing the result included: what one
solve from scratch costs); "compute" is the sum of the phases timed inside the solver
(mesh, assembly, solve, postprocess: what a solve costs once the framework is loaded;
dolfinx's form compilation is in its assembly, from its disk cache after the first run).
"startup" is their difference. The report gives the answer for both.

Exit status: 0 when every attempted run succeeded (a skipped adapter is not a failure),
1 when a run failed or timed out, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from femcheck.measures import NORMS, PHASES
from femcheck.rendering import Section, markdown_table, write_page
from femcheck.scaling import fastest_to_target, scaling_exponent
from femcheck.usage import EXIT_FAIL, EXIT_PASS, UsageError, parse_levels, parse_list, split_list

DEFAULT_CASES = ("manufactured2d", "manufactured3d", "cantilever")
DEFAULT_SOLVERS = ("direct", "iterative")
DEFAULT_TARGETS = (1e-2, 1e-3)
#: cost measures: the column of the results table each one reads
COSTS = {"wall": "time_wall", "compute": "time_compute"}
#: the columns a scaling exponent is fitted for
SCALED = tuple(f"time_{phase}" for phase in PHASES) + ("time_compute", "time_wall")


@dataclass(frozen=True)
class BenchSelection:
    """What to measure. levels=None takes each case's default suite levels."""

    cases: tuple[str, ...]
    adapters: tuple[str, ...]
    solvers: tuple[str, ...]
    levels: tuple[int, ...] | None = None
    repeats: int = 3
    n_ranks: int = 1
    timeout: float = 600.0

    def case_levels(self, case: str) -> tuple[int, ...]:
        import cases

        return self.levels if self.levels is not None else cases.CASES[case].levels


# ---------------------------------------------------------------- command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``femcheck bench``."""
    parser.add_argument("--cases", default=",".join(DEFAULT_CASES),
                        help="comma-separated cases, each with an exact solution")
    parser.add_argument("--levels", help="comma-separated refinement levels (default: each case's own)")
    parser.add_argument("--adapters", help="comma-separated adapters (default: every adapter)")
    parser.add_argument("--solvers", default=",".join(DEFAULT_SOLVERS),
                        help="comma-separated solvers: direct, iterative, or a specific name (e.g. mumps)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per configuration; medians are reported")
    parser.add_argument("--ranks", type=int, default=1, help="MPI ranks for adapters that run under mpirun")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds before one run is killed")
    parser.add_argument("--targets", default=",".join(f"{t:g}" for t in DEFAULT_TARGETS),
                        help="comma-separated target relative errors for 'fastest to target'")
    parser.add_argument("--norm", choices=NORMS, default="l2", help="the relative error the targets refer to")
    parser.add_argument("--fit-levels", type=int, default=3, metavar="N",
                        help="fit scaling exponents on the N largest levels (0: all levels)")
    parser.add_argument("--report-dir", type=Path, help="report folder (default: reports/bench-<timestamp>)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def selection_from_args(args: argparse.Namespace) -> tuple[BenchSelection, list[float]]:
    """What to measure and the target errors; a UsageError naming the bad option otherwise."""
    import cases
    from adapters import ADAPTERS
    from adapters.base import GENERIC_SOLVERS

    case_names = split_list(args.cases, "--cases")
    for name in case_names:
        if name not in cases.CASES:
            raise UsageError(f"unknown case {name!r}; valid: {', '.join(cases.CASES)}")
        if not cases.CASES[name].has_exact:
            exact = [n for n, info in cases.CASES.items() if info.has_exact]
            raise UsageError(f"case {name!r} has no exact solution, so no error to benchmark; "
                             f"cases with one: {', '.join(exact)}")
    adapter_names = split_list(args.adapters, "--adapters") or list(ADAPTERS)
    unknown = [a for a in adapter_names if a not in ADAPTERS and ":" not in a]
    if unknown:
        raise UsageError(f"unknown adapter(s) {', '.join(unknown)}; valid: {', '.join(ADAPTERS)} or 'module:Class'")
    solvers = split_list(args.solvers, "--solvers")
    known = set(GENERIC_SOLVERS) - {"auto"} | _specific_solvers(adapter_names)
    bad = [s for s in solvers if s not in known]
    if bad:
        raise UsageError(f"unknown solver(s) {', '.join(bad)}; valid: {', '.join(sorted(known))}")
    levels = parse_levels(args.levels)
    levels = None if levels is None else tuple(levels)
    if args.repeats < 1:
        raise UsageError(f"--repeats must be at least 1, got {args.repeats}")
    if args.ranks < 1:
        raise UsageError(f"--ranks must be at least 1, got {args.ranks}")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f"--timeout must be a finite number of seconds > 0, got {args.timeout}")
    if args.fit_levels == 1 or args.fit_levels < 0:
        raise UsageError(f"--fit-levels must be 0 (all) or at least 2, got {args.fit_levels}")
    targets = parse_list(args.targets, "--targets", float, "numbers")
    if not all(0 < t < math.inf for t in targets):
        raise UsageError(f"--targets must be positive errors, got {args.targets!r}")
    return BenchSelection(tuple(case_names), tuple(adapter_names), tuple(solvers), levels,
                          args.repeats, args.ranks, args.timeout), targets


def _specific_solvers(adapter_names: list[str]) -> set[str]:
    from adapters import get_adapter

    names = set()
    for name in adapter_names:
        try:
            adapter = get_adapter(name)
        except Exception:  # a user adapter that fails to load is reported by its runs
            continue
        names |= set(adapter.direct_solvers) | set(adapter.iterative_solvers)
    return names


def command_line(args: argparse.Namespace) -> str:
    """The femcheck bench command that reproduces this benchmark."""
    parts = ["femcheck bench"]
    for option in ("cases", "levels", "adapters", "solvers", "repeats", "ranks", "timeout", "targets",
                   "norm", "fit_levels"):
        value = getattr(args, option)
        if value is not None:
            parts.append(f"--{option.replace('_', '-')} {value}")
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    """``femcheck bench``: measure, write the report folder, print the tables."""
    selection, targets = selection_from_args(args)
    folder = args.report_dir or Path("reports") / time.strftime("bench-%Y%m%d-%H%M%S")
    progress = (lambda message: None) if args.quiet else (lambda message: print(message, file=sys.stderr, flush=True))
    started = time.perf_counter()
    raw, results = measure(selection, progress)
    tables = bench_tables(results, targets, args.norm, args.fit_levels or None)
    context = {"command": command_line(args), "duration": f"{time.perf_counter() - started:.1f} s",
               "norm": args.norm, "fit_levels": args.fit_levels or "all"}
    write_bench_report(folder, raw, tables, context, targets, args.norm)
    for title, table in printed_tables(tables):
        print(f"\n## {title}\n\n{markdown_table(table)}")
    print(f"report: {folder / 'index.html'}")
    # one failed repeat fails the benchmark too: a solver that crashes now and then is a finding
    failed = raw[raw["status"].isin(["failed", "timeout"])]
    for (case, level, adapter, solver, reason), runs in failed.groupby(
            ["case", "level", "adapter", "solver", "reason"], sort=False):
        print(f"  FAILED {case} level {level} {adapter}/{solver} ({len(runs)} of the runs): {reason}", file=sys.stderr)
    return EXIT_FAIL if len(failed) else EXIT_PASS


# ---------------------------------------------------------------- measuring


def measure(selection: BenchSelection, progress=lambda message: None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(one row per run, one row per case × level × adapter × solver with medians and errors).

    The error norms are computed once all runs are done: their quadrature arrays would raise this
    process's peak memory, which the children it starts then report as theirs (see
    ``harness_peak_mb``).
    """
    from adapters import get_adapter

    from femcheck.problem import build_problem
    from femcheck.runner import problem_spec
    from femcheck.solution import failed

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
                                else _repeat(name, spec, solver, selection, get_adapter(name), label, progress))
                    rows = [_run_row(case, level, problem, name, solver, k, s) for k, s in enumerate(runs)]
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
    available, why = adapter.available()
    if not available:
        return why
    capable, why = adapter.can_solve(problem)
    if not capable:
        return why
    if solver not in ("direct", "iterative") and solver not in adapter.direct_solvers + adapter.iterative_solvers:
        return f"{name} has no solver {solver!r}"
    return ""


def _repeat(name, spec, solver, selection: BenchSelection, adapter, label, progress) -> list:
    from adapters.isolation import run_isolated

    n_ranks = selection.n_ranks if "mpi" in adapter.capabilities else 1
    runs = []
    for k in range(selection.repeats):
        solution = run_isolated(name, spec, {"solver": solver}, timeout=selection.timeout, n_ranks=n_ranks)
        runs.append(solution)
        progress(f"{label} run {k + 1}/{selection.repeats}: {solution.status} "
                 f"{solution.timings.get('wall', math.nan):.2f} s {solution.reason[:100]}".rstrip())
    return runs


def harness_peak_mb() -> float:
    """This (the harness) process's peak resident memory in MiB."""
    from femcheck.solution import peak_memory_mb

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
    row = {key: first[key] for key in ("case", "level", "n_dofs", "adapter", "solver", "solver_name", "n_ranks")}
    row["status"] = "ok" if ok else first["status"]
    row["repeats_ok"] = f"{len(ok)}/{len(rows)}"
    row["reason"] = "; ".join(sorted({r["reason"] for r in rows if r["status"] != "ok" and r["reason"]}))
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
    from reference.errors import error_norms

    if not displacements:
        return {}
    try:
        norms = error_norms(problem, displacements[0])
    except ValueError as error:  # a displacement of the wrong shape: the run's own fault
        return {"status": "failed", "reason": f"no error norms: {error}"}
    errors = {}
    for norm in NORMS:
        errors[f"{norm}_error"] = norms[norm]
        errors[f"{norm}_relative_error"] = norms[norm] / norms[f"{norm}_exact"] if norms[f"{norm}_exact"] else math.nan
    scale = float(np.max(np.abs(displacements[0]))) or 1.0
    # the repeats solve the identical system: any spread is a non-deterministic solver
    errors["repeat_difference"] = max((float(np.max(np.abs(u - displacements[0]))) / scale
                                       for u in displacements[1:]), default=0.0)
    return errors


# ---------------------------------------------------------------- tables


def series_label(adapter: str, solver: str) -> str:
    return f"{adapter}/{solver}"


def bench_tables(results: pd.DataFrame, targets: list[float], norm: str = "l2",
                 fit_levels: int | None = 3) -> dict[str, pd.DataFrame]:
    """The benchmark's tables: results, time_per_dof, scaling, fastest."""
    ok = results[results["status"] == "ok"] if not results.empty else results
    return {"results": results, "time_per_dof": time_per_dof_table(ok),
            "scaling": scaling_table(ok, fit_levels), "fastest": fastest_table(ok, targets, norm)}


def _series(ok: pd.DataFrame):
    """(case, adapter, solver, rows coarse to fine) of every measured series."""
    for (case, adapter, solver), group in ok.groupby(["case", "adapter", "solver"], sort=False):
        yield case, adapter, solver, group.sort_values("n_dofs")


def time_per_dof_table(ok: pd.DataFrame) -> pd.DataFrame:
    """Microseconds per dof (compute / wall) per case level, one column per adapter/solver."""
    if ok.empty:
        return pd.DataFrame()
    frame = ok.assign(series=[series_label(a, s) for a, s in zip(ok["adapter"], ok["solver"])])
    table = frame.pivot_table(index=["case", "level", "n_dofs"], columns="series", sort=False,
                              values=["compute_per_dof_us", "wall_per_dof_us"])
    table.columns = [f"{series} {'compute' if value.startswith('compute') else 'wall'} µs/dof"
                     for value, series in table.columns]
    return table[sorted(table.columns, key=lambda c: ("wall" in c, c))].reset_index()


def scaling_table(ok: pd.DataFrame, fit_levels: int | None = 3) -> pd.DataFrame:
    """The fitted exponent p of time ≈ c·dofsᵖ per phase, per case × adapter × solver."""
    records = []
    for case, adapter, solver, group in _series(ok):
        fitted = group.tail(fit_levels) if fit_levels else group
        record = {"case": case, "adapter": adapter, "solver": solver,
                  "levels": f"{fitted['level'].min()}-{fitted['level'].max()}",
                  "dofs": f"{fitted['n_dofs'].min()}-{fitted['n_dofs'].max()}"}
        for column in SCALED:
            times = group[column].to_numpy(dtype=float)
            usable = np.isfinite(times)
            record[f"p_{column.removeprefix('time_')}"] = (
                scaling_exponent(group["n_dofs"].to_numpy()[usable], times[usable], fit_levels)
                if usable.sum() >= 2 else math.nan)
        records.append(record)
    return pd.DataFrame(records)


def fastest_table(ok: pd.DataFrame, targets: list[float], norm: str = "l2") -> pd.DataFrame:
    """Per case, cost measure and target: the cheapest adapter/solver and every one's cost."""
    column = f"{norm}_relative_error"
    records = []
    if ok.empty or column not in ok:
        return pd.DataFrame()
    for case, case_rows in ok.groupby("case", sort=False):
        series = {series_label(a, s): g for c, a, s, g in _series(case_rows)}
        smallest = min(((g[column].min(), label) for label, g in series.items()), default=(math.nan, ""))
        for cost, cost_column in COSTS.items():
            answers = fastest_to_target(
                {label: (g[cost_column].to_numpy(float), g[column].to_numpy(float)) for label, g in series.items()},
                targets)
            for answer in answers:
                record = {"case": case, "cost": cost, f"target {norm}": f"{answer['target']:g}"}
                if answer["fastest"] is None:
                    record["fastest"] = f"not reached by any (smallest: {smallest[0]:.2e}, {smallest[1]})"
                    record["seconds"] = math.nan
                else:
                    record["fastest"] = answer["fastest"]
                    record["seconds"] = answer["cost"]
                for label, reach in answer["costs"].items():
                    record[label] = ("not reached" if reach is None
                                     else f"{'≤' if reach.upper_bound else ''}{reach.cost:.3g} s")
                records.append(record)
    return pd.DataFrame(records)


def printed_tables(tables: dict[str, pd.DataFrame]) -> list[tuple[str, pd.DataFrame]]:
    """The tables a reader wants first, in order, with the results trimmed to key columns."""
    columns = ["case", "level", "n_dofs", "adapter", "solver", "solver_name", "status", "repeats_ok",
               "time_wall", "time_compute", "time_assembly", "time_solve", "time_startup", "iterations",
               "peak_memory_mb", "harness_peak_mb", "l2_relative_error", "h1_relative_error",
               "energy_relative_error"]
    results = tables["results"]
    return [
        ("Fastest to a target error (cost: wall = from scratch, compute = solver phases)", tables["fastest"]),
        ("Scaling exponents p of time ≈ c·dofsᵖ", tables["scaling"]),
        ("Time per dof", tables["time_per_dof"]),
        ("Results (medians over the repeats; times in s, memory in MiB)",
         results[[c for c in columns if c in results]]),
    ]


# ---------------------------------------------------------------- plots


def write_bench_plots(ok: pd.DataFrame, targets: list[float], norm: str, folder: Path) -> list[Path]:
    """Work-precision and scaling plots per case, and the time per phase; the PNG paths."""
    import matplotlib

    matplotlib.use("Agg")
    paths = []
    for case, rows in ok.groupby("case", sort=False):
        paths.append(_plot_work_precision(case, rows, targets, norm, folder))
        paths.append(_plot_scaling(case, rows, folder))
    if not ok.empty:
        paths.append(_plot_phases(ok, folder))
    return paths


def _plot_work_precision(case, rows, targets, norm, folder: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    column = f"{norm}_relative_error"
    axes_x = [("time_wall", "median wall time (s)"), ("time_compute", "median compute time (s)"),
              ("n_dofs", "dofs")]
    figure, axes = plt.subplots(1, len(axes_x), figsize=(4.4 * len(axes_x), 3.8))
    for axis, (x, xlabel) in zip(axes, axes_x):
        for _, adapter, solver, group in _series(rows):
            axis.loglog(group[x], group[column], "o-", label=series_label(adapter, solver), alpha=0.8)
        for target in targets:
            axis.axhline(target, color="k", ls=":", lw=0.8)
        axis.set_xlabel(xlabel)
        axis.set_ylabel(f"relative {norm} error")
        axis.xaxis.set_minor_formatter(NullFormatter())  # a range under a decade labels every minor tick
        axis.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    figure.suptitle(f"{case}: error against cost (dotted: targets)")
    return _save(figure, folder / f"work_precision_{case}.png")


def _plot_scaling(case, rows, folder: Path) -> Path:
    import matplotlib.pyplot as plt

    panels = ("time_assembly", "time_solve", "time_wall")
    figure, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.8))
    for axis, column in zip(axes, panels):
        for _, adapter, solver, group in _series(rows):
            axis.loglog(group["n_dofs"], group[column], "o-", label=series_label(adapter, solver), alpha=0.8)
        dofs = np.sort(rows["n_dofs"].unique()).astype(float)
        anchor = rows[column].median()
        if len(dofs) >= 2 and np.isfinite(anchor) and anchor > 0:
            middle = np.median(dofs)
            axis.loglog(dofs, anchor * dofs / middle, "k--", lw=1, label="∝ dofs")
        axis.set_xlabel("dofs")
        axis.set_ylabel(f"{column.removeprefix('time_')} time (s)")
        axis.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    figure.suptitle(f"{case}: time against size")
    return _save(figure, folder / f"scaling_{case}.png")


def _plot_phases(ok: pd.DataFrame, folder: Path) -> Path:
    """Stacked median phase times at each series' finest level, per case (start-up in the label).

    The start-up (wall − compute: interpreter, imports, Problem, I/O) is written, not drawn: at these
    sizes it is often ten times the phases and would flatten them.
    """
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(ok["case"]))
    figure, axes = plt.subplots(1, len(cases), figsize=(4.6 * len(cases), 4.6), squeeze=False)
    segments = [f"time_{phase}" for phase in PHASES]
    for axis, case in zip(axes[0], cases):
        finest = [group.iloc[-1] for _, _, _, group in _series(ok[ok["case"] == case])]
        bottom = np.zeros(len(finest))
        for segment in segments:
            values = np.nan_to_num(np.array([row[segment] for row in finest], dtype=float)).clip(min=0)
            axis.bar(range(len(finest)), values, bottom=bottom, label=segment.removeprefix("time_"))
            bottom += values
        labels = [f"{series_label(r['adapter'], r['solver'])} L{r['level']}\n+{r['time_startup']:.2f} s start-up"
                  for r in finest]
        axis.set_xticks(range(len(finest)), labels, rotation=90, fontsize=7)
        axis.set_ylabel("median seconds")
        axis.set_title(f"{case}: finest level", fontsize=9)
    axes[0][0].legend(fontsize=7)
    return _save(figure, folder / "phases.png")


def _save(figure, path: Path) -> Path:
    import matplotlib.pyplot as plt

    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


# ---------------------------------------------------------------- report


def write_bench_report(folder: Path, raw: pd.DataFrame, tables: dict[str, pd.DataFrame], context: dict,
                       targets: list[float], norm: str = "l2") -> Path:
    """Every benchmark file into ``folder``; returns the path of index.md."""
    from femcheck.environment import library_versions, machine

    folder.mkdir(parents=True, exist_ok=True)
    raw.to_csv(folder / "runs.csv", index=False)
    for name, table in tables.items():
        table.to_csv(folder / f"{name}.csv", index=False)
    (folder / "bench.json").write_text(json.dumps(
        {name: json.loads(table.to_json(orient="records")) for name, table in tables.items()}, indent=1))
    environment = {**context, **machine(), **library_versions()}
    (folder / "environment.json").write_text(json.dumps(environment, indent=1, default=str))
    results = tables["results"]
    ok = results[results["status"] == "ok"] if not results.empty else results
    plots = write_bench_plots(ok, targets, norm, folder)
    return write_page(folder, TITLE, report_sections(tables, plots, environment))


TITLE = "femcheck bench: work-precision"
EXPLANATION = (
    "wall: the run's process from start to end as seen from the harness (interpreter start-up, "
    "imports, rebuilding the Problem, writing the result included: one solve from scratch). compute: "
    "the sum of the solver's own phases (mesh, assembly, solve, postprocess: a solve once the "
    "framework is loaded). startup = wall − compute. Times are medians "
    "over the repeats. 'Fastest to a target' interpolates log time linearly in log error between "
    "the two levels that bracket the target; '≤' marks a target met already on the coarsest level. "
    "peak_memory_mb is the solving process's peak RSS as the adapter reports it (ru_maxrss); Linux "
    "carries the harness's own peak (harness_peak_mb) into every child, so a peak equal to "
    "harness_peak_mb only says 'at most that much'."
)
SCALING_NOTE = (
    "Least-squares slope of log time against log dofs over the largest levels fitted; times below "
    "1 ms are left out (timer resolution and overheads). Expected: assembly ≈ 1; a direct solve > 1 "
    "(fill-in: ≈ 1.5 in 2D, ≈ 2 in 3D for nested dissection); CG + AMG ≈ 1 (a bounded iteration "
    "count). wall includes the constant start-up, so its exponent is smaller."
)


def report_sections(tables: dict[str, pd.DataFrame], plots: list[Path], environment: dict
                    ) -> list[Section]:
    """The page: the command, how to read it, the tables, what did not run, plots, environment."""
    results = tables["results"]
    not_ok = results[results["status"] != "ok"] if not results.empty else results
    sections = [Section("Command", [f"{environment['command']} ({environment['duration']})"]),
                Section("Reading it", [EXPLANATION])]
    for title, table in printed_tables(tables):
        sections.append(Section(title, [table]))
        if title.startswith("Scaling"):
            sections.append(Section("", [SCALING_NOTE]))
    if not not_ok.empty:
        sections.append(Section("Not run or failed",
                                [not_ok[["case", "level", "adapter", "solver", "status", "reason"]]]))
    sections += [Section("Plots", [plots]),
                 Section("Environment", ["; ".join(f"{k}: {v}" for k, v in environment.items())]),
                 Section("Files", ["results.csv (medians and errors), runs.csv (every run), "
                                   "time_per_dof.csv, scaling.csv, fastest.csv, bench.json, "
                                   "environment.json, *.png"])]
    return sections
