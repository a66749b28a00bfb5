"""The "assembly" phase users read in `femcheck run`'s report, oracle and FEniCSx side by side.

Run (from the repository):  .venv/bin/python benchmarks/assembly_phase.py [--n0 6] [--repeats 5]
                            [--in-process]

By default it runs, ``repeats`` times, the issue's command

    femcheck run --cases cantilever3d --levels 2 --param n0=6 --adapters reference,fenicsx
                 --solver iterative --no-cache

(226,875 dofs) and reads each adapter's ``time_assembly`` from the run's results.csv: the
figure users read, measured where they measure it, in a fresh isolated child each (the
oracle: K with its sparsity pattern, f_ext, the constrained dofs and the eliminated
system CG solves; FEniCSx: forms, K with the Dirichlet rows, f and the lifted right-hand
side). Both children run side by side in each run, so every ratio compares one machine
state. Printed: every run, the medians and the median of the runs' ratios.

``--in-process`` instead alternates the two phases in this one process after a warm-up
(``reference.solve.static_system`` with the pattern built anew, ``FenicsxRun.assemble``
after an untimed ``build_mesh``): a profile of the computations alone. A fresh child also
pays to fault in every page it first touches, which on these machines (nested
virtualisation, free pages reported to the host) can cost as much as the computation, so
the in-process figures are lower than the run's, the oracle's more (it touches more memory).
Measure with nothing else running.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPOSITORY))

from femcheck import cases  # noqa: E402
from femcheck.reference import sparsity  # noqa: E402
from femcheck.reference.solve import static_system  # noqa: E402


def oracle_phase(problem) -> float:
    sparsity.clear_cache()  # a fresh child builds the pattern: so does each run here
    start = time.perf_counter()
    static_system(problem, "elimination")
    return time.perf_counter() - start


def fenicsx_phase(problem) -> float:
    from mpi4py import MPI

    from femcheck.adapters.fenicsx.adapter import FenicsxAdapter, FenicsxRun

    run = FenicsxRun(problem, {"solver": "cg+gamg"}, MPI.COMM_WORLD, FenicsxAdapter())
    run.build_mesh()
    start = time.perf_counter()
    run.assemble()
    return time.perf_counter() - start


def run_phases(case: str, level: int, n0: int, options: list[str]) -> dict[str, float]:
    """One `femcheck run --no-cache` of the oracle and FEniCSx: each one's time_assembly."""
    with tempfile.TemporaryDirectory(prefix="femcheck-assembly-phase-") as folder:
        done = subprocess.run([sys.executable, "-m", "femcheck", "run", "--cases", case,
                               "--levels", str(level), "--param", f"n0={n0}",
                               "--adapters", "reference,fenicsx", "--solver", "iterative",
                               "--no-cache", "--quiet", "--report-dir", folder, *options],
                              stdout=subprocess.DEVNULL, cwd=REPOSITORY)
        if not (Path(folder) / "results.csv").exists():
            raise SystemExit(f"femcheck run wrote no results.csv (exit status {done.returncode})")
        with open(Path(folder) / "results.csv", newline="") as stream:
            rows = {row["adapter"]: row for row in csv.DictReader(stream)}
    return {"oracle": float(rows["reference"]["time_assembly"]),
            "fenicsx": float(rows["fenicsx"]["time_assembly"])}


def print_table(times: dict[str, list[float]], ratios: list[float]) -> None:
    medians = {name: statistics.median(runs) for name, runs in times.items()}
    print(f"\n{'assembly phase':22s} {'median s':>9s}   runs (s)")
    for name, runs in times.items():
        print(f"{name:22s} {medians[name]:9.3f}   " + ", ".join(f"{t:.3f}" for t in runs))
    print(f"{'ratio oracle / fenicsx':22s} {statistics.median(ratios):9.2f}   "
          + ", ".join(f"{r:.2f}" for r in ratios) + "   (median of the runs' ratios)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="cantilever3d")
    parser.add_argument("--level", type=int, default=2)
    parser.add_argument("--n0", type=int, default=6, help="the case's n0 parameter")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved runs of each")
    parser.add_argument("--jobs", type=int, default=None,
                        help="femcheck run's --jobs (default: its own, the number of cores: "
                             "the two solves side by side); 1: one after the other")
    parser.add_argument("--workers", choices=("warm", "fresh"), default=None,
                        help="femcheck run's --workers (default: its own, warm: each "
                             "adapter's worker is started ahead, beside the other's solve)")
    parser.add_argument("--in-process", action="store_true",
                        help="alternate the two phases in this process instead (see above)")
    args = parser.parse_args(argv)
    times = {"oracle": [], "fenicsx": []}
    if not args.in_process:
        options = [*([] if args.jobs is None else ["--jobs", str(args.jobs)]),
                   *([] if args.workers is None else ["--workers", args.workers])]
        print(f"femcheck run --cases {args.case} --levels {args.level} --param n0={args.n0} "
              f"--adapters reference,fenicsx --solver iterative --no-cache "
              f"{' '.join(options)}: {args.repeats} runs")
        for _ in range(args.repeats):
            for name, seconds in run_phases(args.case, args.level, args.n0, options).items():
                times[name].append(seconds)
    else:
        problem = cases.build(args.case, args.level, n0=args.n0)
        print(f"{args.case}, level {args.level}, n0 = {args.n0}: {problem.mesh.n_cells} cells, "
              f"{problem.n_dofs} dofs; {args.repeats} interleaved runs each, in this process")
        fenicsx_phase(problem)  # warm-up: JIT forms loaded from the cache
        for _ in range(args.repeats):
            times["oracle"].append(oracle_phase(problem))
            times["fenicsx"].append(fenicsx_phase(problem))
    print_table(times, [o / f for o, f in zip(times["oracle"], times["fenicsx"])])
    return 0


if __name__ == "__main__":
    sys.exit(main())
