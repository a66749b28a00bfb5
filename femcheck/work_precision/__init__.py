"""``femcheck bench``: the work-precision benchmark — what each framework and solver costs to
reach an error.

The command reads its options (``selection``), measures every case × level × adapter ×
solver in isolated processes (``measurement``), derives the tables (``tables``: time per
dof, exponents p of time ≈ c·dofsᵖ fitted by ``cost_fits``, the cheapest series to reach
each target error), draws the plots (``figures``) and writes the folder (``page``).
``--scale`` prints the 1e4 → 1e6-dof table of ``scale`` instead; ``--nonlinear`` the time
per Newton step per dof of the hyperelastic cases against the linear assembly
(``newton_cost``).

Exit status: 0 when every attempted run succeeded (a skipped adapter is not a failure),
1 when a run failed or timed out, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from femcheck.rendering import markdown_table
from femcheck.usage import EXIT_FAIL, EXIT_PASS

from .measurement import measure
from .newton_cost import run_newton_cost
from .page import write_bench_report
from .scale import run_scale
from .selection import add_arguments, command_line, selection_from_args
from .tables import bench_tables, printed_tables


def run(args: argparse.Namespace) -> int:
    """``femcheck bench``: measure, write the report folder, print the tables."""
    if args.scale:
        return run_scale(args)
    if args.nonlinear:
        return run_newton_cost(args)
    selection, targets = selection_from_args(args)
    folder = args.report_dir or Path("reports") / time.strftime("bench-%Y%m%d-%H%M%S")

    def progress(message: str) -> None:
        if not args.quiet:
            print(message, file=sys.stderr, flush=True)

    started = time.perf_counter()
    raw, results = measure(selection, progress)
    tables = bench_tables(results, targets, args.norm, args.fit_levels or None)
    context = {"command": command_line(args), "duration": f"{time.perf_counter() - started:.1f} s",
               "norm": args.norm, "fit_levels": args.fit_levels or "all"}
    write_bench_report(folder, raw, tables, context, targets, args.norm)
    write_bench_junit(raw, folder / "junit.xml")
    for title, table in printed_tables(tables):
        print(f"\n## {title}\n\n{markdown_table(table)}")
    print(f"report: {folder / 'index.html'}")
    # one failed repeat fails the benchmark too: a solver that crashes now and then is a finding
    failed = raw[raw["status"].isin(["failed", "timeout"])]
    for (case, level, adapter, solver, reason), runs in failed.groupby(
            ["case", "level", "adapter", "solver", "reason"], sort=False):
        print(f"  FAILED {case} level {level} {adapter}/{solver} ({len(runs)} of the runs): "
              f"{reason}", file=sys.stderr)
    return EXIT_FAIL if len(failed) else EXIT_PASS


def write_bench_junit(raw, path: Path) -> Path:
    """junit.xml: a test case per measured run (case/L<level>/adapter/solver/repeat n) with
    its wall time: a crash or timeout is an error, a skip skipped (the benchmark judges no
    numbers, so nothing is a failure)."""
    from femcheck.junit_xml import JunitCase, write_junit_file

    cases = []
    for row in raw.to_dict("records"):
        suite = f"bench/{row['case']}"
        name = (f"{row['case']}/L{row['level']}/{row['adapter']}/{row['solver']}/"
                f"repeat {row['repeat']}")
        seconds = row.get("time_wall") or 0.0
        reason = str(row.get("reason") or "")
        outcome = {"ok": "passed", "skipped": "skipped"}.get(row["status"], "error")
        cases.append(JunitCase(suite, name, outcome, seconds if seconds == seconds else 0.0,
                               reason if outcome != "passed" else ""))
    return write_junit_file(cases, path, "femcheck bench")


__all__ = ["add_arguments", "run", "write_bench_junit"]
