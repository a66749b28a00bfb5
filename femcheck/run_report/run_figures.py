"""The run's plots (PNG): error against h with fitted slopes, differences to the oracle, and
time per phase; each drawn once per data and kept in the result cache's plot folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from femcheck.cache import ResultCache
from femcheck.measures import NORMS, PHASES
from femcheck.oracle import ORACLE


def write_plots(rows: pd.DataFrame, convergence: pd.DataFrame, folder: Path,
                cache: ResultCache | None = None,
                drawn: dict[str, dict[str, list[Path]]] | None = None) -> dict[str, list[Path]]:
    """PNG plots; returns {section: [paths]}. ``drawn``: the plots of the cases drawn
    already (``case_plots``, by case: the harness draws a case's once its last level is in)."""
    plots: dict[str, list[Path]] = {"convergence": [], "differences": [], "timings": []}
    if rows.empty:
        return plots
    ok = rows[rows["status"] == "ok"]
    for case, group in ok.groupby("case", sort=False):
        found = (drawn or {}).get(case)
        for section, paths in (found if found is not None else case_plots(
                case, group, convergence, folder, cache)).items():
            plots[section] += paths
    _use_agg()
    timed = [f"time_{phase}" for phase in PHASES if f"time_{phase}" in ok]
    plots["timings"].append(_cached_plot(cache, folder / "timings.png", _plot_timings,
                                         ok[["case", "adapter", "level", *timed]]))
    return plots


def case_plots(case: str, group: pd.DataFrame, convergence: pd.DataFrame, folder: Path,
               cache: ResultCache | None = None) -> dict[str, list[Path]]:
    """The convergence and difference plots of one case from its rows with status "ok"
    (and its convergence studies); {section: [paths]}. The plotted columns are taken as
    floats, so a case's rows alone draw what the whole run's table draws."""
    _use_agg()
    plots: dict[str, list[Path]] = {"convergence": [], "differences": []}
    # a case solved exactly (errors at round-off, e.g. a patch test) has no convergence to plot
    relative = _floats(group, f"{NORMS[0]}_relative_error")
    if relative is not None and (relative > 1e-10).sum() >= 2:
        columns = ["adapter", "level", "h", *(f"{n}_error" for n in NORMS)]
        plots["convergence"].append(_cached_plot(
            cache, folder / f"convergence_{case}.png", _plot_convergence, case,
            _numeric(group, columns), convergence))
    differences = _floats(group, "max_diff_vs_oracle")
    if differences is not None and differences.notna().any():
        columns = ["adapter", "level", "max_diff_vs_oracle", "energy_diff_vs_oracle"]
        plots["differences"].append(_cached_plot(cache, folder / f"differences_{case}.png",
                                                 _plot_differences, case,
                                                 _numeric(group, columns)))
    return plots


def _use_agg() -> None:
    import matplotlib

    matplotlib.use("Agg")


def _floats(frame: pd.DataFrame, column: str) -> pd.Series | None:
    """``frame[column]`` as floats (None → NaN), or None when there is no such column."""
    return frame[column].astype(float) if column in frame else None


def _numeric(frame: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """``frame[columns]`` with the measured columns as floats (a column all None in one
    case's rows is float NaN in the whole run's table: the same data either way)."""
    return frame[columns].astype({c: float for c in columns if c not in ("adapter", "level")})


def _cached_plot(cache: ResultCache | None, path: Path, draw, *data) -> Path:
    """draw(*data, path) unless the same plot of the same data is in the cache.

    Drawing is most of a cached rerun's time (matplotlib's layout); the key is the
    plotting function's source and the data it is given, so any change redraws. The
    plots live in the result cache's folder (``ResultCache.plot_directory``).
    """
    import hashlib
    import inspect

    digest = hashlib.sha256(inspect.getsource(draw).encode())
    for item in data:
        text = item.to_csv() if isinstance(item, pd.DataFrame) else repr(item)
        digest.update(text.encode())
    key = digest.hexdigest()[:32]
    if cache is not None and cache.fetch_plot(key, path):
        return path
    draw(*data, path)
    if cache is not None:
        cache.store_plot(key, path)
    return path


def _plot_convergence(case: str, group: pd.DataFrame, convergence: pd.DataFrame,
                      path: Path) -> Path:
    """Error against h per norm: every adapter with its fitted slope, and the theory slope."""
    import matplotlib.pyplot as plt

    adapters = list(dict.fromkeys(group["adapter"]))
    figure, axes = plt.subplots(1, len(NORMS), figsize=(4.2 * len(NORMS), 3.0), squeeze=False)
    for axis, norm in zip(axes[0], NORMS):
        column = f"{norm}_error"
        for adapter, series in group.groupby("adapter", sort=False):
            series = series[series[column] > 0].sort_values("h")
            if len(series) < 2:
                continue
            fit = _fitted_order(convergence, case, adapter, norm)
            label = f"{adapter} (slope {fit[0]:.2f}, levels {fit[1]})" if fit else adapter
            # identical discretisations overlap exactly: markers shrink so each stays visible
            size = 7 - 4 * adapters.index(adapter) / max(len(adapters), 1)
            axis.loglog(series["h"], series[column], "o-", ms=size, label=label, alpha=0.8)
        expected = 2.0 if norm == "l2" else 1.0
        h = np.sort(group["h"].dropna().unique())
        errors = group[column][group[column] > 0]
        if len(h) >= 2 and not errors.empty:
            anchor = errors.min()
            axis.loglog(h, anchor * (h / h[0]) ** expected, "k--", lw=1,
                        label=f"theory: slope {expected:g}")
        axis.set_xlabel("h (largest edge)")
        axis.set_ylabel(f"{norm} error")
        axis.set_title(f"{case}: {norm}")
        _light_grid(axis)
        _legend_below(axis)
    _reserve_for_legends(figure, axes[0])
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _light_grid(axis) -> None:
    """Major grid lines only: minor log ticks cost most of a plot's drawing time."""
    axis.minorticks_off()
    axis.grid(True, which="major", alpha=0.3)


def _legend_below(axis) -> None:
    """The legend under the axes, where it cannot cover a data point."""
    if axis.get_legend_handles_labels()[0]:
        axis.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)


def _reserve_for_legends(figure, axes) -> None:
    """Fixed margins with room below for the tallest legend (no tight_layout: it measures
    every tick label, which took seconds per figure)."""
    entries = max((len(axis.get_legend_handles_labels()[0]) for axis in axes), default=0)
    height = figure.get_figheight()
    legend = 0.16 * entries + 0.75  # inches: one line per entry, the axis label and ticks
    figure.set_figheight(height + legend)
    figure.subplots_adjust(left=0.07, right=0.98, top=1 - 0.35 / (height + legend),
                           bottom=legend / (height + legend), wspace=0.3)


def _fitted_order(convergence: pd.DataFrame, case: str, adapter: str,
                  norm: str) -> tuple[float, str] | None:
    """(observed order, levels fitted) of ``norm``'s error, or None when none was fitted."""
    if convergence.empty:
        return None
    match = convergence[(convergence["case"] == case) & (convergence["adapter"] == adapter)
                        & (convergence["quantity"] == f"{norm}_error")]
    if match.empty or pd.isna(match["observed_order"].iloc[0]):
        return None
    return float(match["observed_order"].iloc[0]), str(match["fitted_levels"].iloc[0])


def _plot_differences(case: str, group: pd.DataFrame, path: Path) -> Path:
    """Each framework's relative difference to the oracle (displacement and energy) per level."""
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(5.5, 3.2))
    floor = np.finfo(float).eps
    for adapter, series in group.groupby("adapter", sort=False):
        if adapter == ORACLE:
            continue
        series = series.sort_values("level")
        displacement = np.maximum(series["max_diff_vs_oracle"], floor)
        energy = np.maximum(series["energy_diff_vs_oracle"].abs(), floor)
        line, = axis.semilogy(series["level"], displacement, "o-", label=f"{adapter}: u")
        axis.semilogy(series["level"], energy, "s:", color=line.get_color(),
                      label=f"{adapter}: energy")
    axis.set_xlabel("level")
    axis.xaxis.get_major_locator().set_params(integer=True)
    axis.axhline(1e-10, color="k", ls="--", lw=1, label="1e-10: direct-solve tolerance")
    axis.set_ylabel("relative difference to the oracle")
    axis.set_title(f"{case}: frameworks against the oracle")
    _light_grid(axis)
    _legend_below(axis)
    _reserve_for_legends(figure, [axis])
    figure.subplots_adjust(left=0.15)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _plot_timings(ok: pd.DataFrame, path: Path) -> Path:
    """Time per phase of each adapter at each case's finest level (stacked bars)."""
    import matplotlib.pyplot as plt

    finest = ok.loc[ok.groupby(["case", "adapter"])["level"].idxmax()] if not ok.empty else ok
    labels = [f"{r.case}\n{r.adapter}" for r in finest.itertuples()]
    figure, axis = plt.subplots(figsize=(max(6, 0.55 * len(labels)), 4))
    bottom = np.zeros(len(finest))
    for phase in PHASES:
        column = f"time_{phase}"
        if column not in finest:
            continue
        values = finest[column].fillna(0).to_numpy(dtype=float)
        axis.bar(range(len(finest)), values, bottom=bottom, label=phase)
        bottom += values
    axis.set_xticks(range(len(finest)), labels, rotation=90, fontsize=6)
    axis.set_ylabel("seconds")
    axis.set_title("time per phase at the finest level")
    axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    width = figure.get_figwidth()
    figure.subplots_adjust(left=0.8 / width, right=1 - 1.3 / width, bottom=0.35, top=0.92)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


__all__ = ["case_plots", "write_plots"]
