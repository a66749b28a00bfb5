"""The report of a run: what ``femcheck run`` writes into its folder under reports/.

- index.md and a self-contained index.html (``run_page``: the verdict first, tables, plots);
- results.csv / results.json (one row per case × level × adapter), convergence.csv,
  checks.json, environment.json;
- nodal/ (``nodal``): NPZ per adapter and one VTU per case and level, for ParaView;
- plots (``run_figures``): error against h, differences to the oracle, time per phase;
- junit.xml (``junit``): one test case per solve and per check, for CI systems;
- baselines/<case>.expected.json and .obtained.json (``baseline_diff``) for a case whose
  baseline check failed, to diff.
Everything is written into a staging folder renamed into place when complete (``staging``).
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Callable

import pandas as pd

from femcheck.cache import ResultCache
from femcheck.rendering import jsonable
from femcheck.runner import RunResult

from .baseline_diff import write_baseline_diffs
from .junit import write_junit
from .nodal import write_nodal_level, write_nodal_results
from .run_figures import case_plots, write_plots
from .run_page import verdict_line, write_page
from .staging import publish_report_folder, stage_report_folder


def write_report(result: RunResult, folder: Path, cache: ResultCache | None = None,
                 nodal_written: bool = False, drawn_plots: dict | None = None,
                 nodal_finished: Callable[[], None] | None = None) -> Path:
    """Write every report file into ``folder``; returns the path of index.md.

    Everything is written into a staging folder (``stage_report_folder``) that is renamed
    to ``folder`` once complete; a failure removes the staging folder and leaves any
    earlier report untouched. Plots already drawn from the same data are copied from
    ``cache`` (none kept without one). ``nodal_written``: the staging folder's nodal/
    holds every level's files already (the harness writes them while solving);
    ``drawn_plots``: each case's plots drawn into it already (``run_figures.case_plots``).
    ``nodal_finished``: waits for nodal files still being written (raising their error),
    called once the other files are written, before the folder is renamed into place.
    """
    folder = Path(folder)
    staging = stage_report_folder(folder)
    try:
        write_report_files(result, staging, cache, nodal_written, drawn_plots, nodal_finished)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    publish_report_folder(staging, folder)
    return folder / "index.md"


def write_report_files(result: RunResult, folder: Path, cache: ResultCache | None,
                       nodal_written: bool = False, drawn_plots: dict | None = None,
                       nodal_finished: Callable[[], None] | None = None) -> None:
    """Every report file into the existing ``folder``, in place (no staging); nodal/ only
    unless ``nodal_written``, the plots of the cases not in ``drawn_plots``. The page is
    written last, once ``nodal_finished`` has returned: its phases and the run's
    ``duration`` then count every file but the page itself."""
    started = time.perf_counter()
    flat_rows = [row.as_flat_dict() for row in result.rows]
    rows = pd.DataFrame(flat_rows)
    convergence = pd.DataFrame(result.convergence)
    rows.to_csv(folder / "results.csv", index=False)
    (folder / "results.json").write_text(json.dumps(jsonable(flat_rows), indent=1))
    convergence.to_csv(folder / "convergence.csv", index=False)
    checks = [check.as_flat_dict() for check in result.checks]
    (folder / "checks.json").write_text(json.dumps(jsonable(checks), indent=1))
    (folder / "environment.json").write_text(json.dumps(result.environment, indent=1))
    if not nodal_written:
        write_nodal_results(result, folder / "nodal")
    plots = write_plots(rows, convergence, folder, cache, drawn_plots)
    write_junit(result, folder / "junit.xml")
    write_baseline_diffs(result, folder / "baselines")
    if nodal_finished is not None:
        nodal_finished()
    result.phases["report files and plots"] = time.perf_counter() - started  # the page is last
    result.duration += result.phases["report files and plots"]
    write_page(result, rows, convergence, plots, folder)


__all__ = ["case_plots", "publish_report_folder", "stage_report_folder", "verdict_line",
           "write_nodal_level", "write_report", "write_report_files"]
