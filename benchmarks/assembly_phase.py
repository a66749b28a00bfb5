"""The "assembly" phase users read in `femcheck run`'s report, oracle and FEniCSx side by side.

Run (from the repository):  .venv/bin/python benchmarks/assembly_phase.py [--n0 6] [--repeats 5]

One process builds the case once (default: cantilever3d, level 2, n0 = 6: 226,875 dofs, the
issue's mesh) and then alternates, ``repeats`` times, the two phases exactly as the adapters
time them in `femcheck run`:

- the oracle: ``reference.solve.static_system`` (K with its sparsity pattern built anew,
  as in a fresh child, f_ext, the constrained dofs and the eliminated system CG solves);
- FEniCSx: ``FenicsxRun.assemble`` after an untimed ``build_mesh`` (forms, K with the
  Dirichlet rows, f and the lifted right-hand side), serial like `femcheck run` without
  --ranks; one warm-up run first loads the JIT-compiled forms.

Printed: the median of each, every run, and their ratio (oracle / FEniCSx), so the ratio
comes from runs interleaved in one process. Measure with nothing else running.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="cantilever3d")
    parser.add_argument("--level", type=int, default=2)
    parser.add_argument("--n0", type=int, default=6, help="the case's n0 parameter")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved runs of each")
    args = parser.parse_args(argv)
    problem = cases.build(args.case, args.level, n0=args.n0)
    print(f"{args.case}, level {args.level}, n0 = {args.n0}: {problem.mesh.n_cells} cells, "
          f"{problem.n_dofs} dofs; {args.repeats} interleaved runs each")
    fenicsx_phase(problem)  # warm-up: JIT forms loaded from the cache
    times = {"oracle": [], "fenicsx": []}
    for _ in range(args.repeats):
        times["oracle"].append(oracle_phase(problem))
        times["fenicsx"].append(fenicsx_phase(problem))
    medians = {name: statistics.median(runs) for name, runs in times.items()}
    print(f"\n{'assembly phase':22s} {'median s':>9s}   runs (s)")
    for name, runs in times.items():
        print(f"{name:22s} {medians[name]:9.3f}   " + ", ".join(f"{t:.3f}" for t in runs))
    print(f"\nratio oracle / fenicsx (medians): {medians['oracle'] / medians['fenicsx']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
