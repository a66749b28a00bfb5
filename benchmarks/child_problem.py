"""The FEniCSx child under mpirun: its Problem rebuilt from the spec, or mapped from the file.

Run (from the repository; at 1e6 dofs each child takes both cores and ~3.5 GB):

    .venv/bin/python benchmarks/child_problem.py --n0 10 --level 2 --pairs 2

The harness's side is built once (cantilever3d, validated); then ``run_isolated`` starts
the child on ``--ranks`` ranks, alternately without the Problem (every rank runs the
factory, as before contracts/problem_file.py) and with it (every rank maps the harness's
file), ``--pairs`` times. One line per child: its wall time as the harness sees it
(start-up included), the Problem's build or load on rank 0 (``problem s``), the adapter's
phases, the KSP set-up inside the solve, CG iterations, peak memory summed over ranks.
Measure with nothing else running; compare the lines of one run.
"""

from __future__ import annotations

import argparse
import math

from femcheck.adapters.isolation import run_isolated
from femcheck.contracts.problem import build_problem
from femcheck.runner import child_spec, problem_spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n0", type=int, default=10)
    parser.add_argument("--level", type=int, default=1)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--pairs", type=int, default=1)
    parser.add_argument("--solver", default="iterative")
    arguments = parser.parse_args()
    spec = problem_spec("cantilever3d", arguments.level, {"n0": arguments.n0})
    problem = build_problem(spec)
    print(f"{problem.n_dofs:,} dofs, {arguments.ranks} ranks, solver {arguments.solver}")
    print("| Problem from | wall s | problem s | mesh s | assembly s | solve s | KSP set-up s "
          "| postprocess s | CG its | peak MB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for _ in range(arguments.pairs):
        for source in ("spec", "file"):
            solution = run_isolated("fenicsx", child_spec(spec), {"solver": arguments.solver},
                                    timeout=1800, n_ranks=arguments.ranks,
                                    problem=problem if source == "file" else None)
            if not solution.ok:
                print(f"| {source} | {solution.status}: {solution.reason[-300:]} |")
                continue
            timings, extra = solution.timings, solution.extra
            print(f"| {source} | {timings['wall']:.1f} | "
                  f"{extra.get('problem_seconds', math.nan):.2f} | {timings['mesh']:.1f} | "
                  f"{timings['assembly']:.1f} | {timings['solve']:.1f} | "
                  f"{extra.get('ksp_setup_seconds', math.nan):.1f} | "
                  f"{timings['postprocess']:.1f} | {solution.solver.iterations} | "
                  f"{solution.peak_memory_mb:.0f} |", flush=True)


if __name__ == "__main__":
    main()
