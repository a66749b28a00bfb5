"""Work-precision arithmetic: how run time grows with problem size, and who reaches an error first.

- ``scaling_exponent``: the least-squares slope p of log t against log n, for run times
  t ≈ c·nᵖ measured on refined meshes of n dofs (assembly ≈ 1; a direct solve > 1 since
  factorisation fill grows faster than n; an AMG-preconditioned CG solve ≈ 1);
- ``cost_to_reach``: the cost (seconds) at which one solver's series of refinement levels
  first reaches a target error, interpolating log cost linearly in log error between the
  two levels that bracket the target;
- ``fastest_to_target``: for each target error, the cheapest of several series.

Pure functions of numbers: the benchmark (``femcheck.work_precision.measurement``) supplies
the measurements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from femcheck.convergence import positive_finite

#: times below this are timer resolution and per-call overhead, not scaling: left out of fits
MIN_FIT_SECONDS = 1e-3


def scaling_exponent(n: Sequence[float], t: Sequence[float], largest: int | None = None,
                     min_seconds: float = MIN_FIT_SECONDS) -> float:
    """Least-squares slope p of log t on log n (t ≈ c·nᵖ) over the ``largest`` sizes.

    Points with t < ``min_seconds`` are left out first (they measure overheads, not
    growth); then the ``largest`` remaining n are used (all by default). NaN when fewer
    than two distinct sizes remain, since no slope can be fitted.
    """
    n_array = positive_finite(n, "n")
    t_array = np.asarray(t, dtype=float)
    if t_array.shape != n_array.shape:
        raise ValueError(f"n has {n_array.size} sizes but t has {t_array.size} times")
    bad = np.flatnonzero(~np.isfinite(t_array) | (t_array < 0.0))
    if bad.size:
        raise ValueError(f"t[{bad[0]}] = {t_array[bad[0]]!r} must be a finite time ≥ 0")
    if largest is not None and largest < 2:
        raise ValueError(f"largest = {largest} must be at least 2 to fit a slope")
    keep = np.flatnonzero(t_array >= min_seconds)
    keep = keep[np.argsort(n_array[keep])][-largest if largest else None:]
    if np.unique(n_array[keep]).size < 2:
        return math.nan
    slope, _ = np.polyfit(np.log(n_array[keep]), np.log(t_array[keep]), 1)
    return float(slope)


@dataclass(frozen=True)
class Reach:
    """Where a series reaches a target error.

    cost: the (interpolated) cost; level: index of the first level at or below the target;
    upper_bound: True when already the coarsest level meets the target, so the true cost
    of reaching it may be lower (nothing coarser was measured).
    """

    cost: float
    level: int
    upper_bound: bool = False


def cost_to_reach(cost: Sequence[float], error: Sequence[float], target: float) -> Reach | None:
    """The cost at which the series first reaches ``error <= target``, or None if it never does.

    ``cost`` and ``error`` are per level, coarse to fine; a level with a NaN (a failed run)
    is skipped. Between the last level above the target and the first at or below it, log
    cost is interpolated linearly in log error (errors and costs follow power laws of h).
    """
    if not target > 0.0:
        raise ValueError(f"target error {target!r} must be positive")
    cost_array, error_array = np.asarray(cost, dtype=float), np.asarray(error, dtype=float)
    if cost_array.shape != error_array.shape:
        raise ValueError(f"cost has {cost_array.size} levels but error has {error_array.size}")
    measured = np.flatnonzero(np.isfinite(cost_array) & np.isfinite(error_array))
    for position, index in enumerate(measured):
        if error_array[index] > target:
            continue
        if position == 0:
            return Reach(float(cost_array[index]), int(index), upper_bound=True)
        before = measured[position - 1]
        e0, e1 = error_array[before], error_array[index]
        c0, c1 = cost_array[before], cost_array[index]
        if e1 <= 0.0 or c0 <= 0.0 or c1 <= 0.0:  # no logarithm: the finer level's cost
            return Reach(float(c1), int(index))
        fraction = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
        log_cost = math.log(c0) + fraction * (math.log(c1) - math.log(c0))
        return Reach(float(math.exp(log_cost)), int(index))
    return None


def fastest_to_target(series: Mapping[str, tuple[Sequence[float], Sequence[float]]],
                      targets: Sequence[float]) -> list[dict]:
    """For each target error, the cheapest series that reaches it.

    series: label -> (cost per level, error per level), coarse to fine.
    Returns one record per target: "target", "fastest" (a label, or None when no series
    reaches the target), "cost", "upper_bound", and "costs" (label -> Reach or None).
    """
    records = []
    for target in targets:
        reaches = {label: cost_to_reach(cost, error, target)
                   for label, (cost, error) in series.items()}
        reached = {label: reach for label, reach in reaches.items() if reach is not None}
        fastest = min(reached, key=lambda label: reached[label].cost) if reached else None
        records.append({
            "target": float(target),
            "fastest": fastest,
            "cost": reached[fastest].cost if fastest else math.nan,
            "upper_bound": reached[fastest].upper_bound if fastest else False,
            "costs": reaches,
        })
    return records
