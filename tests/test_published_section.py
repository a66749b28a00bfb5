"""The report's "Reference values (published)" section: every published check of the run,
with its value, the published value, its tolerance, where it was checked and its source,
in index.md and index.html alike, and nothing else (no baseline, no oracle check)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from femcheck.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "macneal_harder"
RIGHT = 'expected = "0.5*(3*2000*1e-3 + 2*3*400*0.5e-3)"'
SECTION = "## Reference values (published)"


def run_patch(folder: Path, energy: str | None = None) -> tuple[int, Path]:
    """MacNeal & Harder's patch test through the oracle, its published energy replaced by
    ``energy`` when given; (exit status, report folder)."""
    folder.mkdir()
    source = (EXAMPLE / "patch.toml").read_text()
    if energy is not None:
        source = source.replace(RIGHT, f"expected = {energy}")
    (folder / "patch.toml").write_text(source)
    (folder / "patch.msh").write_bytes((EXAMPLE / "patch.msh").read_bytes())
    status = main(["run", "--case-file", str(folder / "patch.toml"), "--adapters", "reference",
                   "--report-dir", str(folder / "report"), "--baseline-dir",
                   str(folder / "baselines"), "--no-cache", "--quiet"])
    return status, folder / "report"


def section_rows(markdown: str) -> list[list[str]]:
    """The cells of each row of the published section's Markdown table."""
    section = markdown.split(SECTION, 1)[1].split("\n## ", 1)[0]
    lines = [line for line in section.splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


@pytest.fixture(scope="module")
def right(tmp_path_factory):
    return run_patch(tmp_path_factory.mktemp("published") / "right")


def test_the_section_lists_each_published_check_and_nothing_else(right):
    status, report = right
    assert status == 0
    checks = json.loads((report / "checks.json").read_text())
    published = {c["name"]: c for c in checks if c["source"] == "published"}
    assert sorted(published) == ["patch/reference/published:probe:inner1_ux@L0",
                                 "patch/reference/published:strain_energy@L0"]
    assert any(c["source"] != "published" for c in checks)  # baselines, oracle: not listed
    markdown = (report / "index.md").read_text()
    header = markdown.split(SECTION, 1)[1].splitlines()
    assert "| case | adapter | quantity | at | obtained | expected |" in "\n".join(header[:4])
    rows = {row[2]: row for row in section_rows(markdown)}
    assert sorted(rows) == ["probe:inner1_ux", "strain_energy"]
    energy = rows["strain_energy"]
    assert energy[:4] == ["patch", "reference", "strain_energy", "level 0"]
    assert float(energy[5]) == pytest.approx(3.6, rel=1e-12)  # 0.5 (6 + 1.2): the source's U
    assert float(energy[7]) == 1e-10  # the case's rtol
    assert energy[10] == "passed" and "MacNeal & Harder (1985)" in energy[11]
    html = (report / "index.html").read_text()
    assert "Reference values (published)</h2>" in html
    table = html.split("Reference values (published)</h2>", 1)[1].split("</table>", 1)[0]
    assert len(re.findall(r"<tr>", table)) == 1 + len(published)


def test_a_wrong_published_value_shows_failed_in_the_section(tmp_path):
    """Negative test: a wrong published energy is a failed row of the section, the run fails."""
    status, report = run_patch(tmp_path / "wrong", energy="3.7")
    assert status == 1
    rows = {row[2]: row for row in section_rows((report / "index.md").read_text())}
    assert rows["strain_energy"][10] == "failed" and float(rows["strain_energy"][5]) == 3.7
    assert rows["probe:inner1_ux"][10] == "passed"


def test_a_run_without_published_values_has_no_such_section(tmp_path):
    status = main(["run", "--cases", "square", "--levels", "0", "--adapters", "reference",
                   "--report-dir", str(tmp_path / "report"), "--baseline-dir",
                   str(tmp_path / "baselines"), "--no-cache", "--quiet"])
    assert status == 0
    assert SECTION not in (tmp_path / "report" / "index.md").read_text()
