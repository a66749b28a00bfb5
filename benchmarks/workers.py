"""Per-run overhead and parallel speed-up of the run's solves, side by side in one run.

Run (from the checkout, on a quiet machine):  .venv/bin/python benchmarks/workers.py
    [--cases a,b] [--adapters x,y] [--levels 0,1] [--jobs 2] [--skip-cold]

The selection (default: the default suite, every case with default levels through every
registered adapter) is solved without the cache three times, one after the other, with
the harness's own solve loop (``femcheck.runner.solve_all``, what ``femcheck run
--no-cache`` runs before its analysis):

- cold processes, ``--workers fresh --jobs 1``: a new process per solve;
- warm workers, ``--workers warm --jobs 1``;
- warm workers, ``--workers warm --jobs N`` (N = ``--jobs``, default 2).

For each it prints the solve loop's wall time, the runs' summed wall time (each run's
wall as the harness sees it, from handing the job to a worker to its answer), the summed
phases timed inside the solvers (mesh, assembly, solve, postprocess) and the per-run
overhead: Σ(wall − phases) over the runs, as a share of Σ wall. A warm worker is started
ahead, when the harness first finds a run for its adapter that the cache cannot answer,
and imports its framework while earlier runs are solved: its start-up is in a run's wall
only as far as that run had to wait for it, and the workers' own start-up times (spawn to
framework imported) are printed beside, so nothing is hidden. The speed-up is
the jobs-1 loop's wall over the jobs-N loop's, both on warm workers. Targets: overhead
≤ 25 % with warm workers, speed-up ≥ 1.6× with two jobs on two cores.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from femcheck.cache import ResultCache  # noqa: E402
from femcheck.measures import PHASES  # noqa: E402
from femcheck.rendering import markdown_table  # noqa: E402
from femcheck.runner import Selection, solve_all  # noqa: E402

OVERHEAD_TARGET = 0.25
SPEED_UP_TARGET = 1.6


def measure(selection: Selection) -> dict:
    """Wall of the solve loop, and the runs' summed wall, phases and overhead."""
    started = time.perf_counter()
    runs = solve_all(selection, ResultCache(enabled=False))
    loop_wall = time.perf_counter() - started
    solutions = [s for run in runs for s in run.solutions.values() if s.status == "ok"]
    wall = sum(s.timings.get("wall", 0.0) for s in solutions)
    phases = sum(s.timings.get(phase, 0.0) for s in solutions for phase in PHASES)
    failed = sum(s.status in ("failed", "timeout") for run in runs for s in run.solutions.values())
    everything = [s for run in runs for s in run.solutions.values()]
    return {"solved": len(solutions), "failed": failed, "loop wall s": loop_wall,
            "Σ run wall s": wall, "Σ phases s": phases, "Σ overhead s": wall - phases,
            "overhead share": (wall - phases) / wall if wall else float("nan"),
            "workers started": sum(s.extra.get("worker_job") == 1 for s in everything),
            "Σ worker start-up s": sum(s.extra.get("worker_startup", 0.0) for s in everything)}


def main(argv: list[str] | None = None) -> int:
    from femcheck import cases
    from femcheck.adapters import ADAPTERS

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", help="comma-separated cases (default: the default suite)")
    parser.add_argument("--adapters", help="comma-separated adapters (default: all registered)")
    parser.add_argument("--levels", help="comma-separated levels (default: each case's own)")
    parser.add_argument("--jobs", type=int, default=2, help="jobs of the parallel configuration")
    parser.add_argument("--skip-cold", action="store_true", help="no cold-process configuration")
    args = parser.parse_args(argv)
    names = (args.cases.split(",") if args.cases
             else [name for name, info in cases.CASES.items() if info.levels])
    adapters = args.adapters.split(",") if args.adapters else list(ADAPTERS)
    levels = [int(level) for level in args.levels.split(",")] if args.levels else None
    configurations = [("cold processes", "fresh", 1), ("warm workers", "warm", 1),
                      ("warm workers", "warm", args.jobs)]
    if args.skip_cold:
        configurations = configurations[1:]
    rows = []
    for label, workers, jobs in configurations:
        selection = Selection(cases=names, adapters=adapters, levels=levels, jobs=jobs,
                              workers=workers)
        print(f"measuring {label}, --jobs {jobs} ...", file=sys.stderr, flush=True)
        rows.append({"configuration": f"{label}, --jobs {jobs}"} | measure(selection))
    serial, parallel = rows[-2], rows[-1]
    speed_up = serial["loop wall s"] / parallel["loop wall s"]
    print(f"\nSolve loop of {len(names)} cases × {len(adapters)} adapters (levels: "
          f"{args.levels or 'each case own'}), no cache, one configuration after the other:\n")
    print(markdown_table(pd.DataFrame([{k: (f"{v:.1%}" if k == "overhead share" else
                                            f"{v:.1f}" if isinstance(v, float) else v)
                                        for k, v in row.items()} for row in rows])))
    warm = rows[-2]["overhead share"]
    print(f"\nper-run overhead, warm workers: {warm:.1%} (target ≤ {OVERHEAD_TARGET:.0%})"
          + (f"; cold processes: {rows[0]['overhead share']:.1%}" if not args.skip_cold else ""))
    print(f"speed-up of --jobs {args.jobs} over --jobs 1 (warm): {speed_up:.2f}× "
          f"(target ≥ {SPEED_UP_TARGET}× for 2 jobs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
