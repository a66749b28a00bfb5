"""``femcheck bench --nonlinear``: what a Newton step costs per dof, against the linear assembly.

For every hyperelastic case (``CASES``, each at its own law) × adapter with that law's
capability, the case is solved ``--repeats`` times, each in its own process
(``adapters.isolation.run_isolated``), and so is its linear twin (``law="linear"``, one
solve). From the phases the adapter times itself: the Newton time is its "solve" phase
(every iteration's residual and tangent assembly and its linear solve), the time per
Newton step that divided by its iterations summed over the load steps, and the ratio is
that against the same adapter's "assembly" phase of the linear solve (its K and f). A
Newton step costs at least one assembly of a tangent (its element work is heavier than
the linear K's) plus a factorisation: the ratio says how much more, per framework. Medians
over the repeats; measure on a quiet machine (nothing else running).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pandas as pd

from femcheck.rendering import markdown_table

#: the hyperelastic cases of the default suite, at their own laws
CASES = ("bending2d", "compression2d", "bending3d")


def _law_of(case: str) -> str:
    from femcheck import cases

    return cases.build(case, 0).material.law


def newton_cost_row(case: str, level: int, adapter: str, runs: list, linear) -> dict:
    """One table row: medians over the successful runs of ``adapter`` on ``case``."""
    row = {"case": case, "level": level, "adapter": adapter}
    ok = [s for s in runs if s.ok]
    if not ok:
        return {**row, "status": runs[0].status, "reason": runs[0].reason[-200:]}
    n_dofs = ok[0].n_dofs or ok[0].displacement.size
    iterations = int(sum(step.iterations for step in ok[0].steps))
    solve = float(np.median([s.timings.get("solve", math.nan) for s in ok]))
    per_step = solve / iterations if iterations else math.nan
    assembly = linear.timings.get("assembly", math.nan) if linear.ok else math.nan
    return {**row, "status": "ok", "reason": "", "dofs": n_dofs,
            "load steps": len(ok[0].steps), "Newton its": iterations,
            "Newton s": solve, "per Newton step s": per_step,
            "per step per dof µs": 1e6 * per_step / n_dofs,
            "linear assembly s": assembly,
            "step / linear assembly": per_step / assembly if assembly else math.nan,
            "repeats ok": f"{len(ok)}/{len(runs)}"}


def measure_newton_cost(cases=CASES, levels=(0,), adapters=None, repeats: int = 3,
                        timeout: float = 600.0, progress=lambda message: None) -> pd.DataFrame:
    """Every case × level × capable adapter; one row each."""
    from femcheck.adapters.isolation import run_isolated
    from femcheck.runner import problem_spec
    from femcheck.stress.framework_solves import capable_adapters

    rows = []
    for case in cases:
        law = _law_of(case)
        for level in levels:
            for name in capable_adapters((law,), adapters):
                progress(f"{case} level {level} · {name}: {repeats} Newton runs + 1 linear")
                spec = problem_spec(case, level, {})
                runs = [run_isolated(name, spec, {}, timeout=timeout) for _ in range(repeats)]
                linear = run_isolated(name, problem_spec(case, level, {"law": "linear"}), {},
                                      timeout=timeout)
                rows.append(newton_cost_row(case, level, name, runs, linear))
    return pd.DataFrame(rows)


def run_newton_cost(args) -> int:
    """``femcheck bench --nonlinear``: print the table; exit 1 if a run failed or timed out."""
    from femcheck.usage import EXIT_FAIL, EXIT_PASS, parse_levels, split_list

    adapters = split_list(args.adapters, "--adapters")
    levels = tuple(parse_levels(args.levels)) if args.levels else (0,)

    def progress(message: str) -> None:
        if not args.quiet:
            print(message, file=sys.stderr, flush=True)

    table = measure_newton_cost(CASES, levels, tuple(adapters) if adapters else None,
                                args.repeats, args.timeout, progress)
    print("\n## Newton steps against the linear assembly (medians of "
          f"{args.repeats} runs per adapter)\n")
    print(markdown_table(table))
    return EXIT_FAIL if table["status"].isin(["failed", "timeout"]).any() else EXIT_PASS
