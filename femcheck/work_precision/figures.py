"""The benchmark's plots: error against cost, time against size, and the time per phase."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from femcheck.measures import PHASES

from .tables import measured_series, series_label


def write_bench_plots(ok: pd.DataFrame, targets: list[float], norm: str,
                      folder: Path) -> list[Path]:
    """Work-precision and scaling plots per case, and the time per phase; the PNG paths."""
    import matplotlib

    matplotlib.use("Agg")
    paths = []
    for case, rows in ok.groupby("case", sort=False):
        paths.append(_plot_work_precision(case, rows, targets, norm, folder))
        paths.append(_plot_scaling(case, rows, folder))
    if not ok.empty:
        paths.append(_plot_phases(ok, folder))
    return paths


def _plot_work_precision(case, rows, targets, norm, folder: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    column = f"{norm}_relative_error"
    axes_x = [("time_wall", "median wall time (s)"), ("time_compute", "median compute time (s)"),
              ("n_dofs", "dofs")]
    figure, axes = plt.subplots(1, len(axes_x), figsize=(4.4 * len(axes_x), 3.8))
    for axis, (x, xlabel) in zip(axes, axes_x):
        for _, adapter, solver, group in measured_series(rows):
            axis.loglog(group[x], group[column], "o-", label=series_label(adapter, solver),
                        alpha=0.8)
        for target in targets:
            axis.axhline(target, color="k", ls=":", lw=0.8)
        axis.set_xlabel(xlabel)
        axis.set_ylabel(f"relative {norm} error")
        # a range under a decade would label every minor tick
        axis.xaxis.set_minor_formatter(NullFormatter())
        axis.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    figure.suptitle(f"{case}: error against cost (dotted: targets)")
    return _save(figure, folder / f"work_precision_{case}.png")


def _plot_scaling(case, rows, folder: Path) -> Path:
    import matplotlib.pyplot as plt

    panels = ("time_assembly", "time_solve", "time_wall")
    figure, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.8))
    for axis, column in zip(axes, panels):
        for _, adapter, solver, group in measured_series(rows):
            axis.loglog(group["n_dofs"], group[column], "o-",
                        label=series_label(adapter, solver), alpha=0.8)
        dofs = np.sort(rows["n_dofs"].unique()).astype(float)
        anchor = rows[column].median()
        if len(dofs) >= 2 and np.isfinite(anchor) and anchor > 0:
            middle = np.median(dofs)
            axis.loglog(dofs, anchor * dofs / middle, "k--", lw=1, label="∝ dofs")
        axis.set_xlabel("dofs")
        axis.set_ylabel(f"{column.removeprefix('time_')} time (s)")
        axis.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    figure.suptitle(f"{case}: time against size")
    return _save(figure, folder / f"scaling_{case}.png")


def _plot_phases(ok: pd.DataFrame, folder: Path) -> Path:
    """Stacked median phase times at each series' finest level, per case (start-up in the label).

    The start-up (wall − compute: interpreter, imports, Problem, I/O) is written, not drawn: at
    these sizes it is often ten times the phases and would flatten them.
    """
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(ok["case"]))
    figure, axes = plt.subplots(1, len(cases), figsize=(4.6 * len(cases), 4.6), squeeze=False)
    segments = [f"time_{phase}" for phase in PHASES]
    for axis, case in zip(axes[0], cases):
        finest = [group.iloc[-1] for _, _, _, group in measured_series(ok[ok["case"] == case])]
        bottom = np.zeros(len(finest))
        for segment in segments:
            times = np.array([row[segment] for row in finest], dtype=float)
            values = np.nan_to_num(times).clip(min=0)
            axis.bar(range(len(finest)), values, bottom=bottom, label=segment.removeprefix("time_"))
            bottom += values
        labels = [f"{series_label(r['adapter'], r['solver'])} L{r['level']}\n"
                  f"+{r['time_startup']:.2f} s start-up" for r in finest]
        axis.set_xticks(range(len(finest)), labels, rotation=90, fontsize=7)
        axis.set_ylabel("median seconds")
        axis.set_title(f"{case}: finest level", fontsize=9)
    axes[0][0].legend(fontsize=7)
    return _save(figure, folder / "phases.png")


def _save(figure, path: Path) -> Path:
    import matplotlib.pyplot as plt

    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path
