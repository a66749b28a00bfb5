"""What ``femcheck bench`` measures: its options, checked, as a ``BenchSelection``.

Every bad option is a ``UsageError`` naming it, raised before anything is solved.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

from femcheck.measures import NORMS
from femcheck.usage import UsageError, parse_levels, parse_list, split_list

DEFAULT_CASES = ("manufactured2d", "manufactured3d", "cantilever")


DEFAULT_SOLVERS = ("direct", "iterative")


DEFAULT_TARGETS = (1e-2, 1e-3)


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
        from femcheck import cases

        return self.levels if self.levels is not None else cases.CASES[case].levels


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``femcheck bench``."""
    parser.add_argument("--cases", default=",".join(DEFAULT_CASES),
                        help="comma-separated cases, each with an exact solution")
    parser.add_argument("--levels",
                        help="comma-separated refinement levels (default: each case's own)")
    parser.add_argument("--adapters", help="comma-separated adapters (default: every adapter)")
    parser.add_argument("--solvers", default=",".join(DEFAULT_SOLVERS),
                        help="comma-separated solvers: direct, iterative, or a specific name "
                             "(e.g. mumps)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="runs per configuration; medians are reported")
    parser.add_argument("--ranks", type=int, default=1,
                        help="MPI ranks for adapters that run under mpirun")
    parser.add_argument("--timeout", type=float, default=600.0,
                        help="seconds before one run is killed")
    parser.add_argument("--targets", default=",".join(f"{t:g}" for t in DEFAULT_TARGETS),
                        help="comma-separated target relative errors for 'fastest to target'")
    parser.add_argument("--norm", choices=NORMS, default="l2",
                        help="the relative error the targets refer to")
    parser.add_argument("--fit-levels", type=int, default=3, metavar="N",
                        help="fit scaling exponents on the N largest levels (0: all levels)")
    parser.add_argument("--report-dir", type=Path,
                        help="report folder (default: reports/bench-<timestamp>)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    scale = parser.add_argument_group("--scale: cantilever3d from 1e4 to 1e6 dofs, CG + AMG")
    scale.add_argument("--scale", action="store_true",
                       help="print the scale table (dofs, wall per phase, iterations, memory) "
                            "per adapter and ranks instead (default adapters: reference, "
                            "fenicsx)")
    scale.add_argument("--max-dofs", type=float, default=1.1e6,
                       help="--scale: the largest level to run")
    scale.add_argument("--rtol", type=float, default=1e-8,
                       help="--scale: CG's relative residual, every adapter")
    parser.add_argument("--nonlinear", action="store_true",
                        help="print the time per Newton step per dof of the hyperelastic cases "
                             "(bending2d, compression2d, bending3d) against each adapter's "
                             "linear assembly instead (--levels, --adapters, --repeats apply)")


def selection_from_args(args: argparse.Namespace) -> tuple[BenchSelection, list[float]]:
    """What to measure and the target errors; a UsageError naming the bad option otherwise."""
    from femcheck import cases
    from femcheck.adapters import ADAPTERS
    from femcheck.adapters.base import GENERIC_SOLVERS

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
        raise UsageError(f"unknown adapter(s) {', '.join(unknown)}; "
                         f"valid: {', '.join(ADAPTERS)} or 'module:Class'")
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
    from femcheck.adapters import get_adapter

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
    for option in ("cases", "levels", "adapters", "solvers", "repeats", "ranks", "timeout",
                   "targets", "norm", "fit_levels"):
        value = getattr(args, option)
        if value is not None:
            parts.append(f"--{option.replace('_', '-')} {value}")
    return " ".join(parts)
