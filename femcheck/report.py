"""Reports: what a run writes into its folder under reports/.

- index.md and a self-contained index.html (tables, embedded plots, the verdict first);
- results.csv / results.json: one row per case × level × adapter;
- convergence.csv, checks.json;
- nodal/: each adapter's displacement as NPZ, and one VTU per case and level (meshio)
  with every adapter's field and its difference to the oracle, to open in ParaView;
- plots: error against h with fitted slopes, differences to the oracle, time per phase;
- junit.xml: one test case per check, for CI systems.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import shutil
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pandas as pd

from femcheck.cache import ResultCache
from femcheck.runner import ORACLE, RunResult

NORMS = ("l2", "h1", "energy")
PHASES = ("mesh", "assembly", "solve", "postprocess")


def stage_report_folder(folder: Path) -> Path:
    """The staging folder the report of ``folder`` is written to, made and test-written.

    The harness calls it before anything is solved too, so a report folder that is a file,
    lies under a file or cannot be written stops the run at once (OSError naming the
    path) instead of losing the report at the end. The staging folder sits beside
    the target (same file system, so the final rename is atomic) and its name says it is
    incomplete.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(f"report folder {folder} is a file, expected a folder or a new path")
    staging = folder.parent / f".{folder.name}.partial-{os.getpid()}"
    staging.mkdir(parents=True, exist_ok=True)
    probe = staging / ".write-test"
    probe.write_text("")
    probe.unlink()
    return staging


def publish_report_folder(staging: Path, folder: Path) -> None:
    """Move the finished ``staging`` folder to ``folder``, replacing an earlier report there.

    A reader finds either the old complete report or the new complete one under
    ``folder``, never a half-written one.
    """
    if folder.exists():
        previous = folder.parent / f".{folder.name}.previous-{os.getpid()}"
        folder.rename(previous)
        staging.rename(folder)
        shutil.rmtree(previous, ignore_errors=True)
    else:
        staging.rename(folder)


def write_report(result: RunResult, folder: Path, cache: ResultCache | None = None) -> Path:
    """Write every report file into ``folder``; returns the path of index.md.

    Everything is written into a staging folder (``stage_report_folder``) that is renamed
    to ``folder`` once complete; a failure removes the staging folder and leaves any
    earlier report untouched. Plots already drawn from the same data are copied from
    ``cache`` (none kept without one).
    """
    folder = Path(folder)
    staging = stage_report_folder(folder)
    try:
        _write_report_files(result, staging, cache)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    publish_report_folder(staging, folder)
    return folder / "index.md"


def _write_report_files(result: RunResult, folder: Path, cache: ResultCache | None) -> None:
    rows = pd.DataFrame(result.rows)
    convergence = pd.DataFrame(result.convergence)
    rows.to_csv(folder / "results.csv", index=False)
    (folder / "results.json").write_text(json.dumps(_jsonable(result.rows), indent=1))
    convergence.to_csv(folder / "convergence.csv", index=False)
    (folder / "checks.json").write_text(json.dumps(_jsonable(result.checks), indent=1))
    (folder / "environment.json").write_text(json.dumps(result.environment, indent=1))
    write_nodal_results(result, folder / "nodal")
    plots = write_plots(rows, convergence, folder, cache)
    write_junit(result, folder / "junit.xml")
    markdown = render_markdown(result, rows, convergence, plots)
    (folder / "index.md").write_text(markdown)
    (folder / "index.html").write_text(render_html(result, rows, convergence, plots, folder))


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return None if not math.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


# ---------------------------------------------------------------- nodal results


def write_nodal_results(result: RunResult, folder: Path) -> None:
    """NPZ per (case, level, adapter) and one VTU per (case, level) with all adapters."""
    import meshio

    folder.mkdir(parents=True, exist_ok=True)
    for run in result.runs:
        if run.problem is None:
            continue
        mesh = run.problem.mesh
        stem = f"{run.case}_L{run.level}"
        point_data = {}
        oracle = run.solutions.get(ORACLE)
        for name, solution in run.solutions.items():
            if not solution.ok or solution.displacement is None:
                continue
            np.savez_compressed(folder / f"{stem}_{name}.npz", points=mesh.points, cells=mesh.cells,
                                displacement=solution.displacement)
            point_data[f"u_{name}"] = _as_3d(solution.displacement)
            if oracle is not None and oracle.ok and name != ORACLE:
                point_data[f"u_{name}_minus_{ORACLE}"] = _as_3d(solution.displacement - oracle.displacement)
        if not point_data or mesh.dim == 1:
            continue
        cell_type = {2: "triangle", 3: "tetra"}[mesh.dim]
        meshio.Mesh(_as_3d(mesh.points), [(cell_type, mesh.cells)], point_data=point_data).write(
            folder / f"{stem}.vtu"
        )


def _as_3d(array: np.ndarray) -> np.ndarray:
    """ParaView wants 3-component points and vectors."""
    if array.shape[1] == 3:
        return array
    return np.hstack([array, np.zeros((array.shape[0], 3 - array.shape[1]))])


# ---------------------------------------------------------------- plots


def write_plots(rows: pd.DataFrame, convergence: pd.DataFrame, folder: Path,
                cache: ResultCache | None = None) -> dict[str, list[Path]]:
    """PNG plots; returns {section: [paths]}."""
    import matplotlib

    matplotlib.use("Agg")
    plots: dict[str, list[Path]] = {"convergence": [], "differences": [], "timings": []}
    if rows.empty:
        return plots
    ok = rows[rows["status"] == "ok"]
    for case, group in ok.groupby("case", sort=False):
        # a case solved exactly (errors at round-off, e.g. a patch test) has no convergence to plot
        relative = group.get(f"{NORMS[0]}_relative_error")
        if relative is not None and (relative > 1e-10).sum() >= 2:
            columns = ["adapter", "level", "h", *(f"{n}_error" for n in NORMS)]
            plots["convergence"].append(_cached_plot(cache, folder / f"convergence_{case}.png",
                                                     _plot_convergence, case, group[columns], convergence))
        if "max_diff_vs_oracle" in group and group["max_diff_vs_oracle"].notna().any():
            columns = ["adapter", "level", "max_diff_vs_oracle", "energy_diff_vs_oracle"]
            plots["differences"].append(_cached_plot(cache, folder / f"differences_{case}.png",
                                                     _plot_differences, case, group[columns]))
    timing_columns = ["case", "adapter", "level", *(f"time_{p}" for p in PHASES if f"time_{p}" in ok)]
    plots["timings"].append(_cached_plot(cache, folder / "timings.png", _plot_timings, ok[timing_columns]))
    return plots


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
        digest.update(item.to_csv().encode() if isinstance(item, pd.DataFrame) else repr(item).encode())
    key = digest.hexdigest()[:32]
    if cache is not None and cache.fetch_plot(key, path):
        return path
    draw(*data, path)
    if cache is not None:
        cache.store_plot(key, path)
    return path


def _plot_convergence(case: str, group: pd.DataFrame, convergence: pd.DataFrame, path: Path) -> Path:
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(NORMS), figsize=(4.2 * len(NORMS), 3.6), squeeze=False)
    for axis, norm in zip(axes[0], NORMS):
        column = f"{norm}_error"
        for adapter, series in group.groupby("adapter", sort=False):
            series = series[series[column] > 0].sort_values("h")
            if len(series) < 2:
                continue
            fit = _fitted_order(convergence, case, adapter, norm)
            label = f"{adapter} (slope {fit[0]:.2f}, finest {fit[1]} levels)" if fit else adapter
            axis.loglog(series["h"], series[column], "o-", label=label, alpha=0.8)
        expected = 2.0 if norm == "l2" else 1.0
        h = np.sort(group["h"].dropna().unique())
        errors = group[column][group[column] > 0]
        if len(h) >= 2 and not errors.empty:
            anchor = errors.min()
            axis.loglog(h, anchor * (h / h[0]) ** expected, "k--", lw=1, label=f"slope {expected:g}")
        axis.set_xlabel("h (largest edge)")
        axis.set_ylabel(f"{norm} error")
        axis.set_title(f"{case}: {norm}")
        axis.grid(True, which="both", alpha=0.3)
        if axis.get_legend_handles_labels()[0]:
            axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _fitted_order(convergence: pd.DataFrame, case: str, adapter: str, norm: str) -> tuple[float, int] | None:
    if convergence.empty:
        return None
    match = convergence[(convergence["case"] == case) & (convergence["adapter"] == adapter)
                        & (convergence["quantity"] == f"{norm}_error")]
    if match.empty or pd.isna(match["observed_order"].iloc[0]):
        return None
    return float(match["observed_order"].iloc[0]), int(match["fitted_levels"].iloc[0])


def _plot_differences(case: str, group: pd.DataFrame, path: Path) -> Path:
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(5.5, 3.6))
    floor = np.finfo(float).eps
    for adapter, series in group.groupby("adapter", sort=False):
        if adapter == ORACLE:
            continue
        series = series.sort_values("level")
        axis.semilogy(series["level"], np.maximum(series["max_diff_vs_oracle"], floor), "o-", label=f"{adapter}: u")
        axis.semilogy(series["level"], np.maximum(series["energy_diff_vs_oracle"].abs(), floor), "s:",
                      label=f"{adapter}: energy")
    axis.set_xlabel("level")
    axis.axhline(1e-10, color="k", ls="--", lw=1, label="1e-10: direct-solve tolerance floor")
    axis.set_ylabel("relative difference to the oracle")
    axis.set_title(f"{case}: frameworks against the oracle")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=7)
    figure.tight_layout()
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
    axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


# ---------------------------------------------------------------- tables


def markdown_table(frame: pd.DataFrame) -> str:
    """A GitHub-flavoured markdown table (numbers in short scientific form)."""
    if frame.empty:
        return "_(none)_\n"
    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    body = ["| " + " | ".join(_cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body]) + "\n"


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (float, np.floating)):
        return f"{value:.3g}" if abs(value) >= 1e-2 or value == 0 else f"{value:.2e}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def _summary_tables(rows: pd.DataFrame) -> dict[str, pd.DataFrame]:
    columns = ["level", "adapter", "status", "n_dofs", "max_diff_vs_oracle", "energy_diff_vs_oracle",
               "l2_relative_error", "h1_relative_error", "strain_energy", "solver", "iterations",
               "time_assembly", "time_solve", "time_wall", "cached"]
    tables = {}
    for case, group in rows.groupby("case", sort=False):
        present = [c for c in columns if c in group and group[c].notna().any()]
        probes = [c for c in group.columns if c.startswith("probe:") and group[c].notna().any()]
        rates = [c for c in group.columns if c.startswith("rate:") and group[c].notna().any()]
        tables[case] = group[present + probes + rates]
    return tables


def verdict_line(result: RunResult) -> str:
    """PASS/FAIL with the counts, the first thing every report says."""
    failed = len(result.failures)
    missing = sum(c["status"] == "missing" for c in result.checks)
    passed = sum(bool(c["passed"]) for c in result.checks)
    line = (f"{'PASS' if not failed else 'FAIL'}: {passed} checks passed, {failed} failed"
            + (f", {missing} without a stored baseline (run with --update-baselines to store them)" if missing else ""))
    return f"{line}; {len(result.runs)} case levels, adapters {', '.join(result.selection.adapters)}, {result.duration:.1f} s"


def render_markdown(result: RunResult, rows: pd.DataFrame, convergence: pd.DataFrame,
                    plots: dict[str, list[Path]]) -> str:
    failed = result.failures
    lines = ["# femcheck report", "", f"**{verdict_line(result)}**", ""]
    if failed:
        lines += ["## Failed checks", ""]
        lines += [f"- `{c['name']}`: {c['message']}" for c in failed]
        lines.append("")
    diagnoses = [r for r in result.rows if r.get("diagnosis")]
    if diagnoses:
        lines += ["## What the differences look like", ""]
        lines += [f"- {r['case']} level {r['level']}, {r['adapter']}: {r['diagnosis']}" for r in diagnoses]
        lines.append("")
    not_run = rows[rows["status"] != "ok"] if not rows.empty else rows
    if not not_run.empty:
        lines += ["## Not run or failed", "", markdown_table(not_run[["case", "level", "adapter", "status", "reason"]])]
    lines += ["## Results per case", ""]
    for case, table in _summary_tables(rows).items():
        lines += [f"### {case}", "", markdown_table(table)]
    if not convergence.empty:
        lines += ["## Convergence", "", markdown_table(convergence), ""]
    lines += ["## Checks", "", markdown_table(pd.DataFrame(result.checks).drop(columns=["message"], errors="ignore")), ""]
    for section, paths in plots.items():
        if paths:
            lines += [f"## Plots: {section}", ""] + [f"![{p.stem}]({p.name})" for p in paths] + [""]
    lines += ["## Environment", ""]
    lines += [f"- {k}: {v}" for k, v in result.environment.items()]
    lines += ["", "Files: results.csv, results.json, convergence.csv, checks.json, junit.xml, nodal/ (NPZ, VTU).", ""]
    return "\n".join(lines)


def render_html(result: RunResult, rows: pd.DataFrame, convergence: pd.DataFrame,
                plots: dict[str, list[Path]], folder: Path) -> str:
    """The same content as index.md, as one self-contained HTML page (plots embedded)."""
    failed = result.failures
    colour = "#1a7f37" if not failed else "#cf222e"
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>femcheck report</title>",
        "<style>body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;"
        "font-size:12px;margin-bottom:1em}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}"
        "th{background:#f3f3f3}.fail{color:#cf222e}</style></head><body>",
        f"<h1>femcheck report</h1><p style='font-size:1.3em;color:{colour}'><b>{html.escape(verdict_line(result))}</b></p>",
    ]
    if failed:
        parts.append("<h2>Failed checks</h2><ul>")
        parts += [f"<li class='fail'><code>{html.escape(c['name'])}</code>: {html.escape(c['message'])}</li>" for c in failed]
        parts.append("</ul>")
    diagnoses = [r for r in result.rows if r.get("diagnosis")]
    if diagnoses:
        parts.append("<h2>What the differences look like</h2><ul>")
        parts += [f"<li>{html.escape(r['case'])} level {r['level']}, {html.escape(r['adapter'])}: "
                  f"{html.escape(r['diagnosis'])}</li>" for r in diagnoses]
        parts.append("</ul>")
    not_run = rows[rows["status"] != "ok"] if not rows.empty else rows
    if not not_run.empty:
        parts += ["<h2>Not run or failed</h2>", not_run[["case", "level", "adapter", "status", "reason"]].to_html(index=False)]
    parts.append("<h2>Results per case</h2>")
    for case, table in _summary_tables(rows).items():
        parts += [f"<h3>{html.escape(case)}</h3>", table.to_html(index=False, float_format=lambda v: f"{v:.3g}", na_rep="")]
    if not convergence.empty:
        parts += ["<h2>Convergence</h2>", convergence.to_html(index=False, float_format=lambda v: f"{v:.3g}", na_rep="")]
    if result.checks:
        parts += ["<h2>Checks</h2>", pd.DataFrame(result.checks).to_html(index=False, na_rep="")]
    for section, paths in plots.items():
        if paths:
            parts.append(f"<h2>Plots: {section}</h2>")
            for path in paths:
                data = base64.b64encode(path.read_bytes()).decode()
                parts.append(f"<img alt='{path.stem}' src='data:image/png;base64,{data}'/>")
    parts.append("<h2>Environment</h2><ul>")
    parts += [f"<li>{html.escape(k)}: {html.escape(str(v))}</li>" for k, v in result.environment.items()]
    parts.append("</ul></body></html>")
    return "\n".join(parts)


# ---------------------------------------------------------------- JUnit


def write_junit(result: RunResult, path: Path) -> None:
    """One <testcase> per check (failure with its message); skipped adapters as skipped."""
    suites = ElementTree.Element("testsuites", name="femcheck")
    by_case: dict[str, list[dict]] = {}
    for check in result.checks:
        by_case.setdefault(check["case"], []).append(check)
    skipped = [r for r in result.rows if r["status"] == "skipped"]
    for case in dict.fromkeys([*by_case, *(r["case"] for r in skipped)]):
        checks = by_case.get(case, [])
        case_skips = [r for r in skipped if r["case"] == case]
        suite = ElementTree.SubElement(
            suites, "testsuite", name=case, tests=str(len(checks) + len(case_skips)),
            failures=str(sum(c in result.failures for c in checks)), skipped=str(len(case_skips)),
        )
        for check in checks:
            testcase = ElementTree.SubElement(suite, "testcase", classname=f"femcheck.{case}", name=check["name"])
            if check in result.failures:
                ElementTree.SubElement(testcase, "failure", message=check["message"][:500]).text = check["message"]
            elif check["status"] == "missing":
                ElementTree.SubElement(testcase, "skipped", message=check["message"][:500])
        for row in case_skips:
            testcase = ElementTree.SubElement(suite, "testcase", classname=f"femcheck.{case}",
                                              name=f"{row['adapter']} level {row['level']}")
            ElementTree.SubElement(testcase, "skipped", message=str(row["reason"])[:500])
    ElementTree.ElementTree(suites).write(path, encoding="utf-8", xml_declaration=True)
