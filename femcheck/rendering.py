"""One report page, two renderings: a list of sections as Markdown and as self-contained HTML.

A command builds its page from ``Section``s, each a heading and blocks: a paragraph (str),
an ``Emphasis``, a ``Verdict``, a ``Command`` line, a paragraph ending in a link
(``Linked``), ``Findings``, ``Bullets``, a table
(DataFrame) or plots (a list of PNG paths, embedded in the HTML as base64).
A ``StatusTable`` colours each cell by its status (a summary matrix), ``Collapsed`` folds
blocks away until opened, and every table highlights its failed rows.
``render_markdown`` and ``render_html`` write the same content, so index.md and index.html
never disagree; the HTML has one stylesheet (``CSS``) for every command. ``markdown_table``
formats numbers for reading; ``jsonable`` makes numpy values and non-finite floats JSON-safe.
"""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

import numpy as np
import pandas as pd

CSS = ("body{font-family:sans-serif;margin:2em;max-width:1500px}table{border-collapse:collapse;"
       "font-size:12px;margin-bottom:1em}td,th{border:1px solid #ccc;padding:2px 6px;"
       "text-align:right}th{background:#f3f3f3}img{max-width:100%}"
       ".fail{color:#cf222e}.warn{color:#9a6700}.ok{color:#1a7f37}"
       "tr.failed td{background:#ffebe9}td.s-pass{background:#dafbe1}"
       "td.s-fail{background:#ffcecb;font-weight:bold}td.s-error{background:#fff1a8;"
       "font-weight:bold}td.s-skip{background:#f6f8fa;color:#57606a}td.s-none{color:#8c959f}"
       "td a{color:inherit}details{margin-bottom:1em}summary{cursor:pointer;font-weight:bold}"
       "p.note{font-size:12px;color:#57606a}td:first-child{text-align:left}")
#: the statuses a StatusTable cell can have
CELL_STATUSES = ("pass", "fail", "error", "skip", "none")
#: a row of a table is highlighted when its "passed" column is False or its "status" is one of
FAILED_STATUSES = ("failed", "timeout")
PASS_COLOUR, FAIL_COLOUR = "#1a7f37", "#cf222e"


@dataclass(frozen=True)
class Emphasis:
    """A paragraph in italics (a study's name and time, say)."""

    text: str


@dataclass(frozen=True)
class Verdict:
    """The page's PASS/FAIL line in bold, red in HTML when ``failed``."""

    text: str
    failed: bool


@dataclass(frozen=True)
class Command:
    """The command line that reproduces the page, set as code."""

    text: str


@dataclass(frozen=True)
class Linked:
    """A paragraph ending in a link: ``text``, then ``label`` leading to ``href``."""

    text: str
    label: str
    href: str


@dataclass(frozen=True)
class Findings:
    """(status, text) pairs as a list, status one of ok / warn / fail."""

    items: list[tuple[str, str]]


@dataclass(frozen=True)
class Bullets:
    """Plain items as a bulleted list (a run's failed checks, its environment)."""

    items: list[str]


@dataclass(frozen=True)
class StatusTable:
    """A table whose cells each have a status (``CELL_STATUSES``), coloured in HTML; a cell
    may carry a note shown on hover (``titles``) and a link to its evidence (``links``).
    ``text``, ``statuses``, ``titles`` and ``links`` are frames of the same shape."""

    text: pd.DataFrame
    statuses: pd.DataFrame
    titles: pd.DataFrame | None = None
    links: pd.DataFrame | None = None


@dataclass
class Collapsed:
    """Blocks behind a summary line, folded away in HTML (<details>) until opened."""

    summary: str
    blocks: list = field(default_factory=list)


Block = Union[str, Emphasis, Verdict, Command, Linked, Findings, Bullets, StatusTable,
             Collapsed,
              pd.DataFrame, list]


@dataclass
class Section:
    """A heading (none when ``title`` is "") at ``level`` and its blocks in order; ``anchor``
    is the heading's id in HTML, for links to it."""

    title: str
    blocks: list[Block] = field(default_factory=list)
    level: int = 2
    anchor: str = ""


# ------------------------------------------------------------------ Markdown


def markdown_table(frame: pd.DataFrame) -> str:
    """A GitHub-flavoured markdown table (numbers in short scientific form)."""
    if frame.empty:
        return "_(none)_\n"
    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    body = ["| " + " | ".join(_cell(v) for v in row) + " |"
            for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body]) + "\n"


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (float, np.floating)):
        return f"{value:.3g}" if abs(value) >= 1e-2 or value == 0 else f"{value:.2e}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def _markdown_block(block: Block) -> list[str]:
    if isinstance(block, pd.DataFrame):
        return [markdown_table(block)]
    if isinstance(block, StatusTable):
        return [markdown_table(block.text)]
    if isinstance(block, Collapsed):
        lines = ["<details><summary>" + block.summary + "</summary>", ""]
        for inner in block.blocks:
            lines += _markdown_block(inner)
        return lines + ["</details>", ""]
    if isinstance(block, list):
        return [f"![{path.stem}]({path.name})" for path in block] + [""]
    if isinstance(block, Findings):
        return [f"- **{status.upper()}** {text}" for status, text in block.items] + [""]
    if isinstance(block, Bullets):
        return [f"- {item}" for item in block.items] + [""]
    if isinstance(block, Verdict):
        return [f"**{block.text}**", ""]
    if isinstance(block, Emphasis):
        return [f"_{block.text}_", ""]
    if isinstance(block, Command):
        return [f"Command: `{block.text}`", ""]
    if isinstance(block, Linked):
        return [f"{block.text} [{block.label}]({block.href})", ""]
    return [str(block), ""]


def render_markdown(title: str, sections: list[Section]) -> str:
    """The page as Markdown: ``# title``, then each section's heading and blocks."""
    lines = [f"# {title}", ""]
    for section in sections:
        if section.title:
            lines += [f"{'#' * section.level} {section.title}", ""]
        for block in section.blocks:
            lines += _markdown_block(block)
    return "\n".join(lines)


# ------------------------------------------------------------------ HTML


def html_head(title: str) -> str:
    """The document's start up to the open body: charset, title and the one stylesheet."""
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
            f"</title>\n<style>{CSS}</style></head><body>")


def embedded_png(path: Path) -> str:
    """An <img> carrying the PNG itself (the page stays one self-contained file)."""
    data = base64.b64encode(path.read_bytes()).decode()
    return f"<img alt='{html.escape(path.stem)}' src='data:image/png;base64,{data}'/>"


def failed_rows(frame: pd.DataFrame) -> pd.Series:
    """The rows a table highlights: "passed" False, or a "status" of a failed run."""
    failed = pd.Series(False, index=frame.index)
    if "passed" in frame:
        failed |= frame["passed"].eq(False)
    if "status" in frame:
        failed |= frame["status"].isin(FAILED_STATUSES)
    return failed


def _html_cell(value, digits: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (float, np.floating)):
        return f"{value:.{digits}g}"
    return html.escape(str(value))


def html_table(frame: pd.DataFrame, digits: int = 3) -> str:
    """The table as HTML, floats to ``digits`` significant digits, blanks for missing values,
    failed rows (``failed_rows``) highlighted."""
    if frame.empty:
        return "<p><i>(none)</i></p>"
    failed = failed_rows(frame).to_numpy()
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in frame.columns)
    body = []
    for bad, row in zip(failed, frame.itertuples(index=False)):
        cells = "".join(f"<td>{_html_cell(v, digits)}</td>" for v in row)
        body.append(f"<tr class='failed'>{cells}</tr>" if bad else f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def status_table_html(table: StatusTable) -> str:
    """A StatusTable as HTML: each cell's class ``s-<status>``, its note and its link."""
    text = table.text
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in text.columns)
    body = []
    for i in range(len(text)):
        cells = []
        for j in range(text.shape[1]):
            status = str(table.statuses.iat[i, j]) if j else ""
            value = html.escape(str(text.iat[i, j]))
            link = table.links.iat[i, j] if table.links is not None else None
            if link:
                value = f"<a href='#{html.escape(str(link))}'>{value}</a>"
            title = table.titles.iat[i, j] if table.titles is not None else None
            attributes = f" class='s-{status}'" if status in CELL_STATUSES else ""
            if title:
                attributes += f" title='{html.escape(str(title))}'"
            cells.append(f"<td{attributes}>{value}</td>")
        body.append(f"<tr>{''.join(cells)}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _html_block(block: Block, digits: int) -> list[str]:
    if isinstance(block, pd.DataFrame):
        return [html_table(block, digits)]
    if isinstance(block, StatusTable):
        return [status_table_html(block)]
    if isinstance(block, Collapsed):
        inner = [part for item in block.blocks for part in _html_block(item, digits)]
        return [f"<details><summary>{html.escape(block.summary)}</summary>", *inner, "</details>"]
    if isinstance(block, list):
        return [embedded_png(path) for path in block]
    if isinstance(block, Findings):
        return (["<ul>"] + [f"<li class='{status}'><b>{status.upper()}</b> {html.escape(text)}</li>"
                            for status, text in block.items] + ["</ul>"])
    if isinstance(block, Bullets):
        return ["<ul>"] + [f"<li>{html.escape(item)}</li>" for item in block.items] + ["</ul>"]
    if isinstance(block, Verdict):
        colour = FAIL_COLOUR if block.failed else PASS_COLOUR
        return [f"<p style='font-size:1.3em;color:{colour}'><b>{html.escape(block.text)}</b></p>"]
    if isinstance(block, Emphasis):
        return [f"<p><i>{html.escape(block.text)}</i></p>"]
    if isinstance(block, Command):
        return [f"<p>Command: <code>{html.escape(block.text)}</code></p>"]
    if isinstance(block, Linked):
        return [f"<p>{html.escape(block.text)} <a href='{html.escape(block.href)}'>"
                f"{html.escape(block.label)}</a></p>"]
    return [f"<p>{html.escape(str(block))}</p>"]


def render_html(title: str, sections: list[Section], digits: int = 3) -> str:
    """The page as one self-contained HTML document (plots embedded)."""
    parts = [html_head(title), f"<h1>{html.escape(title)}</h1>"]
    for section in sections:
        if section.title:
            level = min(section.level, 6)
            anchor = f" id='{html.escape(section.anchor)}'" if section.anchor else ""
            parts.append(f"<h{level}{anchor}>{html.escape(section.title)}</h{level}>")
        for block in section.blocks:
            parts += _html_block(block, digits)
    parts.append("</body></html>")
    return "\n".join(parts)


def write_page(folder: Path, title: str, sections: list[Section], digits: int = 3) -> Path:
    """index.md and index.html of the page into ``folder``; returns index.md's path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.md").write_text(render_markdown(title, sections))
    (folder / "index.html").write_text(render_html(title, sections, digits))
    return folder / "index.md"


# ------------------------------------------------------------------ JSON


def jsonable(value):
    """``value`` with numpy scalars as Python numbers, tuples as lists, keys as strings and
    non-finite floats as None (JSON has no NaN), recursively."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return None if not math.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


__all__ = ["CELL_STATUSES", "CSS", "Bullets", "Collapsed", "Command", "Emphasis", "Findings",
           "Section", "StatusTable", "Verdict", "failed_rows", "status_table_html",
           "embedded_png", "html_head", "html_table", "jsonable", "markdown_table", "render_html",
           "render_markdown", "write_page"]
