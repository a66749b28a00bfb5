"""The benchmark's tables from its result rows: time per dof, scaling exponents, fastest to a
target."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .cost_fits import fastest_to_target, scaling_exponent
from .measurement import SCALED

#: cost measures: the column of the results table each one reads
COSTS = {"wall": "time_wall", "compute": "time_compute"}


def series_label(adapter: str, solver: str) -> str:
    return f"{adapter}/{solver}"


def bench_tables(results: pd.DataFrame, targets: list[float], norm: str = "l2",
                 fit_levels: int | None = 3) -> dict[str, pd.DataFrame]:
    """The benchmark's tables: results, time_per_dof, scaling, fastest."""
    ok = results[results["status"] == "ok"] if not results.empty else results
    return {"results": results, "time_per_dof": time_per_dof_table(ok),
            "scaling": scaling_table(ok, fit_levels), "fastest": fastest_table(ok, targets, norm)}


def measured_series(ok: pd.DataFrame):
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
    for case, adapter, solver, group in measured_series(ok):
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
        series = {series_label(a, s): g for c, a, s, g in measured_series(case_rows)}
        smallest = min(((g[column].min(), label) for label, g in series.items()),
                       default=(math.nan, ""))
        for cost, cost_column in COSTS.items():
            answers = fastest_to_target(
                {label: (g[cost_column].to_numpy(float), g[column].to_numpy(float))
                 for label, g in series.items()},
                targets)
            for answer in answers:
                record = {"case": case, "cost": cost, f"target {norm}": f"{answer['target']:g}"}
                if answer["fastest"] is None:
                    record["fastest"] = (f"not reached by any (smallest: {smallest[0]:.2e}, "
                                         f"{smallest[1]})")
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
    columns = ["case", "level", "n_dofs", "adapter", "solver", "solver_name", "status",
               "repeats_ok", "time_wall", "time_compute", "time_assembly", "time_solve",
               "time_startup", "iterations", "peak_memory_mb", "harness_peak_mb",
               "l2_relative_error", "h1_relative_error", "energy_relative_error"]
    results = tables["results"]
    return [
        ("Fastest to a target error (cost: wall = from scratch, compute = solver phases)",
         tables["fastest"]),
        ("Scaling exponents p of time ≈ c·dofsᵖ", tables["scaling"]),
        ("Time per dof", tables["time_per_dof"]),
        ("Results (medians over the repeats; times in s, memory in MiB)",
         results[[c for c in columns if c in results]]),
    ]
