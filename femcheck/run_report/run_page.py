"""The run's page: index.md and index.html, the verdict first, built as
``femcheck.rendering`` sections so both renderings hold the same content.

Sections in order: the verdict and how the run went (version, commit, command, cache hits,
wall time per phase); the matrix of case levels × adapters (each cell pass, FAIL, error or
skip with the worst difference to the oracle, its diagnosis on hover, a failure linked to
its evidence; with a StVK compression case, the law's weakness there, linked to the
stress study); the failed checks grouped by case and adapter with their diagnosis; the
published reference values, each check with its source (apart from the baselines: "as
the literature says", not "as before"); what was not run; a convergence table per case
(deal.II's ConvergenceTable); then, folded away, the results per case, the convergence
studies and every check; the plots; the environment.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd

from femcheck import rendering
from femcheck.oracle import ORACLE
from femcheck.published_checks import published_quantity
from femcheck.rendering import Bullets, Collapsed, Linked, Section, StatusTable, Verdict
from femcheck.runner import RunResult

from .convergence_tables import convergence_tables

TITLE = "femcheck report"

#: the columns of a case's results table, in order (shown when any row has a value)
SUMMARY_COLUMNS = ("level", "adapter", "status", "n_dofs", "max_diff_vs_oracle",
                   "energy_diff_vs_oracle", "l2_relative_error", "h1_relative_error",
                   "strain_energy", "solver", "iterations", "time_assembly", "time_solve",
                   "time_wall", "cached")

#: the columns of the published reference values' table, in order
PUBLISHED_COLUMNS = ("case", "adapter", "quantity", "at", "obtained", "expected", "difference",
                     "rtol", "atol", "tolerance", "status", "source")

#: the columns of a failed check in its group
FAILED_COLUMNS = ("level", "quantity", "obtained", "expected", "difference", "tolerance",
                  "message")

FILES = ("Files: results.csv, results.json, convergence.csv, convergence_<case>.txt|.tex, "
         "checks.json, junit.xml, nodal/ (NPZ, VTU), baselines/ (a failed baseline's expected "
         "and obtained values). Units: those of the case (the built-in cases are SI); time_* "
         "in seconds, *_diff_vs_oracle and *_relative_error relative.")


def verdict_line(result: RunResult) -> str:
    """PASS/FAIL with the counts, the first thing every report says."""
    failed = len(result.failures)
    missing = sum(c.status == "missing" for c in result.checks)
    passed = sum(c.passed for c in result.checks)
    line = f"{'PASS' if not failed else 'FAIL'}: {passed} checks passed, {failed} failed"
    if missing:
        line += (f", {missing} without a stored baseline (run with --update-baselines to "
                 "store them)")
    return (f"{line}; {len(result.runs)} case levels, adapters "
            f"{', '.join(result.selection.adapters)}, {result.duration:.1f} s")


def run_facts(result: RunResult, rows: pd.DataFrame) -> list[str]:
    """Version and commit, command line, cache hits, wall time per phase."""
    environment = result.environment
    facts = [f"{environment.get('femcheck', 'femcheck')}",
             f"command: {environment.get('command', '(not run from the command line)')}"]
    solved = rows[rows["status"].isin(["ok", "failed", "timeout"])] if not rows.empty else rows
    if not solved.empty:
        hits = int(solved["cached"].fillna(False).astype(bool).sum())
        facts.append(f"cache: {hits} of {len(solved)} solves reused unchanged results, "
                     f"{len(solved) - hits} solved now")
    phases = getattr(result, "phases", None) or {}
    if phases:
        facts.append("wall time: " + ", ".join(f"{name} {seconds:.1f} s"
                                               for name, seconds in phases.items()))
    return facts


def anchor(*parts) -> str:
    """An HTML id from ``parts`` (letters, digits and '-')."""
    return re.sub(r"[^A-Za-z0-9]+", "-", "-".join(str(p) for p in parts)).strip("-").lower()


def _worst(values) -> float | None:
    finite = [float(v) for v in values if v is not None and v == v]
    return max(finite) if finite else None


def summary_matrix(rows: pd.DataFrame, checks: pd.DataFrame) -> StatusTable | None:
    """Case levels (and "all" for checks over the levels) × adapters, a status per cell.

    A cell fails when a check of that case, level and adapter failed, is an error when the
    adapter failed to run, a skip when it did not run; it shows the worst relative
    difference to the oracle, and the diagnosis or the first failed check on hover.
    """
    if rows.empty:
        return None
    adapters = list(dict.fromkeys(rows["adapter"]))
    failing = checks[checks["failing"]] if not checks.empty else checks
    keys = list(dict.fromkeys(zip(rows["case"], rows["level"])))
    cases_with_all = [] if checks.empty else list(dict.fromkeys(
        checks.loc[checks["level"].astype(str) == "all", "case"]))
    for case in cases_with_all:  # the row of checks over every level, after the case's levels
        last = max(i for i, key in enumerate(keys) if key[0] == case)
        keys.insert(last + 1, (case, "all"))
    text, statuses, titles, links = [], [], [], []
    by_key = {(r.case, r.level, r.adapter): r for r in rows.itertuples()}
    solved = {(r.case, r.adapter): True for r in rows.itertuples() if r.status == "ok"}
    for case, level in keys:
        line, status_line, title_line, link_line = [f"{case} L{level}" if level != "all"
                                                     else f"{case} (all levels)"], [""], [""], [""]
        for adapter in adapters:
            cell_failures = failing[(failing["case"] == case) & (failing["adapter"] == adapter)
                                    & (failing["level"].astype(str) == str(level))] \
                if not failing.empty else failing
            row = by_key.get((case, level, adapter))
            if level == "all":  # solved on some level of the case, or no check over them
                row = True if solved.get((case, adapter)) else None
            status, shown, title, link = _cell(row, cell_failures, level, adapter)
            if status == "fail":
                link = anchor("failed", case, adapter)
            line.append(shown)
            status_line.append(status)
            title_line.append(title)
            link_line.append(link)
        text.append(line)
        statuses.append(status_line)
        titles.append(title_line)
        links.append(link_line)
    columns = ["case level", *adapters]
    return StatusTable(*(pd.DataFrame(data, columns=columns)
                         for data in (text, statuses, titles, links)))


def _cell(row, failures: pd.DataFrame, level, adapter: str) -> tuple[str, str, str, str]:
    """(status, text, note on hover, link) of one matrix cell."""
    if level == "all":
        if row is None and failures.empty:
            return "none", "", "", ""
        if failures.empty:
            return "pass", "pass", "", ""
        return ("fail", f"FAIL ({len(failures)})",
                "; ".join(failures["quantity"].astype(str)), "")
    if row is None:
        return "none", "", "", ""
    if row.status == "skipped":
        return "skip", "skip", str(row.reason), ""
    if row.status != "ok":  # crashed, timed out, or a result the harness had to reject
        return "error", "ERROR" if row.status == "failed" else row.status.upper(), \
            str(row.reason)[:300], anchor("failed", row.case, adapter)
    difference = getattr(row, "max_diff_vs_oracle", None)
    shown = "oracle" if adapter == ORACLE else (
        f"{difference:.1e}" if difference is not None and difference == difference else "")
    diagnosis = getattr(row, "diagnosis", None)
    if not failures.empty:
        note = diagnosis if isinstance(diagnosis, str) and diagnosis else failures.iloc[0][
            "message"]
        return "fail", f"FAIL {shown}".strip(), str(note)[:300], ""
    return "pass", f"pass {shown}".strip(), "", ""


def failed_groups(rows: pd.DataFrame, checks: pd.DataFrame) -> list[Section]:
    """One section per case and adapter with failed checks: the diagnosis, then the checks."""
    if checks.empty or not checks["failing"].any():
        return []
    failing = checks[checks["failing"]]
    diagnoses = {} if rows.empty or "diagnosis" not in rows else {
        (r.case, r.level, r.adapter): r.diagnosis for r in rows.itertuples()
        if isinstance(r.diagnosis, str) and r.diagnosis}
    sections = []
    cases = list(dict.fromkeys(rows["case"])) if not rows.empty else []
    adapters = list(dict.fromkeys(rows["adapter"])) if not rows.empty else []

    def place(key: tuple[str, str]) -> tuple[int, int]:  # the matrix's order
        case, adapter = key
        return (cases.index(case) if case in cases else len(cases),
                adapters.index(adapter) if adapter in adapters else len(adapters))

    groups = dict(sorted(failing.groupby(["case", "adapter"], sort=False),
                         key=lambda item: place(item[0])))
    for (case, adapter), group in groups.items():
        blocks = [f"diagnosis, level {level}: {diagnoses[(case, level, adapter)]}"
                  for level in dict.fromkeys(group["level"])
                  if (case, level, adapter) in diagnoses]
        if (group["source"] == "run").all():
            blocks.append("the adapter did not finish: nothing of it was compared")
        elif not blocks:
            blocks.append("no diagnosis: not a difference to the oracle on one level (an order, "
                          "an equilibrium, a baseline or an exactness check)")
        # "passed" False: every row here is highlighted as failed
        blocks.append(group[[c for c in FAILED_COLUMNS if c in group]].assign(passed=False))
        sections.append(Section(f"{case} · {adapter}: {len(group)} failed", blocks, level=3,
                                anchor=anchor("failed", case, adapter)))
    return sections


def summary_tables(rows: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """One table per case: the summary columns, then its probes and rates (those with values)."""
    tables = {}
    for case, group in rows.groupby("case", sort=False):
        present = [c for c in SUMMARY_COLUMNS if c in group and group[c].notna().any()]
        probes = [c for c in group.columns if c.startswith("probe:") and group[c].notna().any()]
        rates = [c for c in group.columns if c.startswith("rate:") and group[c].notna().any()]
        tables[case] = group[present + probes + rates]
    return tables


def checks_frame(result: RunResult) -> pd.DataFrame:
    """Every check record as a table, with ``failing`` (it fails the run)."""
    frame = pd.DataFrame([check.as_flat_dict() for check in result.checks])
    if frame.empty:
        return pd.DataFrame(columns=["case", "level", "adapter", "quantity", "source", "passed",
                                     "status", "message", "failing"])
    frame["failing"] = [check.counts_as_failure for check in result.checks]
    return frame


def published_values(checks: pd.DataFrame) -> pd.DataFrame:
    """The published checks (source "published"): value obtained, published value, rtol and
    atol, at which level or against the Richardson extrapolation, and where it is published."""
    published = checks[checks["source"] == "published"] if not checks.empty else checks
    if published.empty:
        return pd.DataFrame(columns=list(PUBLISHED_COLUMNS))
    table = published.assign(
        quantity=[published_quantity(name) for name in published["name"]],
        at=["extrapolated (Richardson, GCI study)" if level == "all" else f"level {level}"
            for level in published["level"]],
        source=published["reason"])
    return table[list(PUBLISHED_COLUMNS)].reset_index(drop=True)


#: the built-in hyperelastic compression cases, whose StVK solves meet the law's weakness
STVK_COMPRESSION_CASES = ("compression2d",)


def stvk_compression_note(result: RunResult, folder: Path | None) -> list:
    """The sentence on StVK under strong compression when the run solves a compression case
    with StVK, linked to the newest stress report beside this one (``femcheck stress``
    writes reports/stress-<time>) that holds the compression study, else naming its command."""
    if not any(run.problem is not None and run.problem.name in STVK_COMPRESSION_CASES
               and run.problem.material.law == "stvk" for run in result.runs):
        return []
    sentence = ("StVK loses convexity under strong compression: in uniaxial strain its force "
                "peaks at stretch s = 1/√3 and falls beyond, so past that limit load it has no "
                "equilibrium with every element right side out, and a StVK compression solve "
                "that fails or inverts an element may be the law's weakness, not the code's "
                "(Neo-Hookean's energy grows without bound as J → 0).")
    reports = sorted(folder.parent.glob("stress-*/results.json"), key=lambda p: p.stat().st_mtime,
                     reverse=True) if folder is not None else []
    for path in reports:
        try:
            if "compression" in json.loads(path.read_text()):
                return [Linked(sentence + " The study:", f"strong compression ({path.parent.name})",
                               f"../{path.parent.name}/index.html#compression")]
        except (OSError, ValueError):  # a report being written or damaged: not the link
            continue
    return [sentence + " The study: `femcheck stress --studies compression`."]


def page_sections(result: RunResult, rows: pd.DataFrame, convergence: pd.DataFrame,
                  plots: dict[str, list[Path]],
                  tables: dict[str, pd.DataFrame] | None = None,
                  folder: Path | None = None) -> list[Section]:
    """The page's sections (see the module docstring); a section with nothing to say is left
    out. ``folder``: where the page is written (the stress reports beside it are linked)."""
    checks = checks_frame(result)
    failed = result.failures
    sections = [Section("", [Verdict(verdict_line(result), bool(failed)),
                             Bullets(run_facts(result, rows))])]
    matrix = summary_matrix(rows, checks)
    if matrix is not None:
        sections.append(Section("Summary: case levels × adapters", [
            matrix, rendering_note(), *stvk_compression_note(result, folder)]))
    groups = failed_groups(rows, checks)
    if groups:
        sections.append(Section("Failed checks, by case and adapter"))
        sections += groups
    published = published_values(checks)
    if not published.empty:
        sections.append(Section("Reference values (published)", [
            published, "Each published value checked for each adapter that solved the case, "
            "within the tolerance the case states; never a baseline."]))
    not_run = rows[rows["status"] != "ok"] if not rows.empty else rows
    if not not_run.empty:
        sections.append(Section("Not run or failed",
                                [not_run[["case", "level", "adapter", "status", "reason"]]]))
    if tables:
        sections.append(Section("Convergence tables (error and rate per level, as deal.II's "
                                "ConvergenceTable)"))
        sections += [Section(title, [table], level=3) for title, table in tables.items()]
    passed = checks[~checks["failing"]] if not checks.empty else checks
    folded = [Section("Details", [
        Collapsed(f"Results per case ({len(rows)} rows)",
                  [block for case, table in summary_tables(rows).items()
                   for block in (f"{case}:", table)]),
        Collapsed(f"Convergence studies ({len(convergence)})", [convergence]),
        Collapsed(f"Passing and unchecked checks ({len(passed)})",
                  [passed.drop(columns=["message", "failing"], errors="ignore")]),
    ])]
    sections += folded
    sections += [Section(f"Plots: {name}", [paths]) for name, paths in plots.items() if paths]
    environment = [f"{key}: {value}" for key, value in result.environment.items()]
    sections.append(Section("Environment", [Bullets(environment), FILES]))
    return sections


def rendering_note() -> str:
    return ("Each cell: pass, FAIL, ERROR (the adapter crashed or timed out) or skip, with the "
            "largest nodal displacement difference to the oracle relative to the oracle's "
            "largest displacement; hover for the diagnosis, click a failure for its checks. "
            "'all levels' holds the checks over every level (convergence orders).")


def write_page(result: RunResult, rows: pd.DataFrame, convergence: pd.DataFrame,
               plots: dict[str, list[Path]], folder: Path) -> Path:
    """index.md and index.html (and the convergence tables as text and LaTeX) into
    ``folder``; returns index.md's path."""
    tables = convergence_tables(rows, folder)
    return rendering.write_page(folder, TITLE,
                                page_sections(result, rows, convergence, plots, tables, folder))


__all__ = ["anchor", "failed_groups", "page_sections", "published_values", "summary_matrix",
           "summary_tables", "verdict_line", "write_page"]
