"""The stress report folder: the page (verdict, findings, tables, plots), one CSV per table
and results.json."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from femcheck.rendering import Command, Emphasis, Findings, Section, Verdict, jsonable, write_page

from .studies import STATUSES, StudyResult

#: Columns shown with all their digits (markdown_table's 3 significant digits turn ν = 0.4999
#: into 0.5).
EXACT_COLUMNS = ("nu", "parameter", "E", "length_scale")


def display(table: pd.DataFrame) -> pd.DataFrame:
    """The table for reading: parameters written in full (%g), not rounded."""
    shown = table.copy()
    for column in EXACT_COLUMNS:
        if column in shown and pd.api.types.is_float_dtype(shown[column]):
            shown[column] = shown[column].map(lambda v: f"{v:g}")
    return shown


TITLE = "femcheck stress report"


def verdict(results: list[StudyResult]) -> Verdict:
    """PASS unless a finding failed, with the counts of each status."""
    counts = {s: sum(status == s for r in results for status, _ in r.findings) for s in STATUSES}
    return Verdict(f"{'FAIL' if counts['fail'] else 'PASS'}: {counts['ok']} ok, {counts['warn']} "
                   f"warnings, {counts['fail']} failures", failed=bool(counts["fail"]))


def report_sections(results: list[StudyResult], command: str) -> list[Section]:
    """The page: the verdict and command, then per study its findings, tables and plots."""
    sections = [Section("", [verdict(results), Command(command)])]
    for result in results:
        sections.append(Section(result.title, [Emphasis(f"{result.name}, {result.seconds:.1f} s"),
                                               Findings(result.findings)], anchor=result.name))
        sections += [Section(name, [display(table)], level=3)
                     for name, table in result.tables.items()]
        sections.append(Section("", [result.plots]))
    return sections


def write_report(results: list[StudyResult], folder: Path, command: str) -> Path:
    """index.md, index.html, one CSV per table and results.json; returns index.md's path."""
    folder.mkdir(parents=True, exist_ok=True)
    record = {}
    for result in results:
        for name, table in result.tables.items():
            table.to_csv(folder / f"{name}.csv", index=False)
        record[result.name] = {"title": result.title, "seconds": result.seconds,
                               "findings": [{"status": s, "text": t} for s, t in result.findings],
                               "tables": {n: t.to_dict(orient="records")
                                          for n, t in result.tables.items()}}
    (folder / "results.json").write_text(json.dumps(jsonable(record), indent=1))
    return write_page(folder, TITLE, report_sections(results, command), digits=4)
