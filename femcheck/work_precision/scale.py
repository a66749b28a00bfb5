"""``femcheck bench --scale``: cantilever3d from 1e4 to 1e6 dofs, per adapter and ranks.

Each level runs as ``femcheck run`` runs it: the harness builds (and so validates) the
Problem, then every adapter's isolated child maps it from the file the harness wrote
(``contracts.problem_file``; not validated again, ``runner.child_spec``), under ``mpirun
-n RANKS`` for MPI adapters, and solves with its iterative solver (CG + AMG) to the
relative residual ``--rtol``. One table row per level × adapter: dofs, ranks, the child's
wall time (start-up and imports included), its Problem's loading and its phases, CG
iterations, peak memory (summed over ranks) and per million dofs, and the strain
energy's relative difference to the first adapter's. Measure on a quiet machine:
nothing else running.
"""

from __future__ import annotations

import math
import sys

import pandas as pd

from femcheck.measures import PHASES
from femcheck.rendering import markdown_table

CASE = "cantilever3d"
#: (n0, level) of cantilever3d: 3 (5n+1)(n+1)² dofs with n = n0·2^level, 1e4 to 1e6
LEVELS = ((2, 2), (10, 0), (2, 3), (10, 1), (2, 4), (10, 2))
DEFAULT_ADAPTERS = ("reference", "fenicsx")


def cantilever3d_dofs(n0: int, level: int) -> int:
    n = n0 * 2**level
    return 3 * (5 * n + 1) * (n + 1) ** 2


def scale_levels(max_dofs: float) -> list[tuple[int, int]]:
    """The (n0, level) pairs up to ``max_dofs`` dofs, smallest first."""
    return [(n0, level) for n0, level in LEVELS if cantilever3d_dofs(n0, level) <= max_dofs]


def scale_row(n_dofs: int, solution, ranks: int) -> dict:
    """One table row of a Solution (a failed or skipped one keeps its reason)."""
    row = {"dofs": n_dofs, "adapter": solution.adapter, "ranks": ranks,
           "status": solution.status}
    if not solution.ok:
        return {**row, "reason": solution.reason[-200:]}
    timings = solution.timings
    memory = solution.peak_memory_mb
    row.update({"mesh path": solution.extra.get("mesh", ""),
                "wall s": timings.get("wall", math.nan),
                # the child's Problem: mapped from the harness's file, or rebuilt from the spec
                "problem s": solution.extra.get("problem_seconds", math.nan)})
    row.update({f"{phase} s": timings.get(phase, math.nan) for phase in PHASES})
    row.update({"CG its": solution.solver.iterations, "peak MB": memory,
                "MB per 1e6 dofs": memory / (n_dofs / 1e6) if memory else math.nan,
                "energy": solution.strain_energy})
    return row


def measure_scale(adapters: list[str], ranks: int, max_dofs: float, rtol: float,
                  timeout: float, progress=lambda message: None) -> pd.DataFrame:
    """Run every level × adapter; one row each, in the order run."""
    from femcheck.adapters import get_adapter
    from femcheck.adapters.isolation import run_isolated
    from femcheck.adapters.skips import skip_reason
    from femcheck.contracts.problem import build_problem
    from femcheck.contracts.solution import failed
    from femcheck.runner import child_spec, problem_spec

    rows = []
    for n0, level in scale_levels(max_dofs):
        spec = problem_spec(CASE, level, {"n0": n0})
        problem = build_problem(spec)  # validated here, as by `femcheck run`
        first_energy = None
        for name in adapters:
            adapter = get_adapter(name)
            n_ranks = adapter.ranks(ranks)
            skip = skip_reason(adapter, problem)
            if skip is None and not adapter.iterative_solvers:
                skip = f"{name} has no iterative solver"
            if skip is not None:
                solution = failed(name, CASE, level, skip, status="skipped")
            else:
                progress(f"{problem.n_dofs:,} dofs · {name} on {n_ranks} rank(s)")
                solution = run_isolated(name, child_spec(spec),
                                        {"solver": "iterative", "rtol": rtol},
                                        timeout=timeout, n_ranks=n_ranks, problem=problem)
            row = scale_row(problem.n_dofs, solution, n_ranks)
            if solution.ok:
                first_energy = solution.strain_energy if first_energy is None else first_energy
                row["Δenergy"] = abs(solution.strain_energy / first_energy - 1.0)
            rows.append(row)
        del problem
    return pd.DataFrame(rows)


def run_scale(args) -> int:
    """``femcheck bench --scale``: print the table; exit 1 if a run failed or timed out."""
    from femcheck.adapters import ADAPTERS
    from femcheck.usage import EXIT_FAIL, EXIT_PASS, UsageError, split_list

    adapters = split_list(args.adapters, "--adapters") or list(DEFAULT_ADAPTERS)
    unknown = [name for name in adapters if name not in ADAPTERS]
    if unknown:  # registered adapters only: the harness imports none of a user's itself
        raise UsageError(f"--adapters: unknown adapter {unknown[0]!r} for --scale; "
                         f"valid: {', '.join(ADAPTERS)}")
    if args.max_dofs < cantilever3d_dofs(*LEVELS[0]):
        raise UsageError(f"--max-dofs {args.max_dofs:g} is below the smallest level "
                         f"({cantilever3d_dofs(*LEVELS[0]):,} dofs)")
    if not 0 < args.rtol < 1:
        raise UsageError(f"--rtol {args.rtol:g} must be in (0, 1)")

    def progress(message: str) -> None:
        if not args.quiet:
            print(message, file=sys.stderr, flush=True)

    table = measure_scale(adapters, args.ranks, args.max_dofs, args.rtol, args.timeout, progress)
    print(f"\n## {CASE}, CG + AMG to rtol {args.rtol:g}, MPI adapters on {args.ranks} rank(s)\n")
    print(markdown_table(table))
    return EXIT_FAIL if table["status"].isin(["failed", "timeout"]).any() else EXIT_PASS
