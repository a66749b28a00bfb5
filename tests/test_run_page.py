"""The report page a person reads: the matrix of case levels × adapters first, failures
grouped by case and adapter with their diagnosis before anything that passed, passing
checks folded away, failed rows highlighted, the run's facts, and the convergence tables
as text and LaTeX."""

from __future__ import annotations

import json
import re

import pytest

from femcheck.harness import run_suite
from femcheck.rendering import render_html
from femcheck.run_report.run_page import stvk_compression_note
from femcheck.runner import Selection
from femcheck.stress.studies import StudyResult
from femcheck.stress.study_page import report_sections

SHIFTED = "tests.fault_adapters:ShiftedAdapter"
RAISING = "tests.fault_adapters:RaisingSolveAdapter"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """square and manufactured2d on levels 0-1: the oracle, scikit-fem, a rigidly shifted
    field and a crashing adapter."""
    folder = tmp_path_factory.mktemp("run_page")
    selection = Selection(["square", "manufactured2d"], ["reference", "skfem", SHIFTED, RAISING],
                          levels=[0, 1])
    result, index = run_suite(selection, report_dir=folder / "report", cache_dir=folder / "cache",
                              baseline_dir=folder / "baselines", quiet=True)
    return result, index.parent


def matrix_rows(html: str) -> dict[str, list[tuple[str, str]]]:
    """{first cell: [(class, text) of each adapter cell]} of the summary matrix."""
    table = html.split("Summary: case levels × adapters</h2>")[1].split("</table>")[0]
    rows = {}
    for row in re.findall(r"<tr>(.*?)</tr>", table)[1:]:
        cells = re.findall(r"<td([^>]*)>(.*?)</td>", row)
        status = [(re.search(r"s-(\w+)", a).group(1), re.sub("<[^>]+>", "", t))
                  for a, t in cells[1:]]
        rows[re.sub("<[^>]+>", "", cells[0][1])] = status
    return rows


def test_the_matrix_gives_each_cell_its_status_and_worst_difference(report):
    result, folder = report
    rows = matrix_rows((folder / "index.html").read_text())
    square = rows["square L0"]
    assert [status for status, _ in square] == ["pass", "pass", "fail", "error"]
    [skfem] = [r for r in result.rows if (r.case, r.level, r.adapter)
               == ("square", 0, "skfem")]
    assert square[1][1] == f"pass {skfem.oracle.max_relative:.1e}"
    assert square[2][1].startswith("FAIL ") and square[3][1] == "ERROR"
    # the orders over the levels: a row of their own; the crashing adapter has none
    assert [status for status, _ in rows["manufactured2d (all levels)"]][3] == "none"


def test_a_failed_cell_links_to_its_group_and_shows_the_diagnosis_on_hover(report):
    _, folder = report
    html = (folder / "index.html").read_text()
    cell = re.search(r"<td class='s-fail' title='([^']*)'><a href='#([^']+)'>FAIL", html)
    assert cell and "rigid-body motion" in cell.group(1)
    assert f"id='{cell.group(2)}'" in html  # the link leads to the failures of that adapter


def test_failures_come_grouped_with_their_diagnosis_before_anything_that_passed(report):
    result, folder = report
    markdown = (folder / "index.md").read_text()
    failed_at = markdown.index("## Failed checks, by case and adapter")
    assert markdown.index("## Summary: case levels × adapters") < failed_at
    group = markdown.index(f"### square · {SHIFTED}")
    assert markdown.index("diagnosis, level 0: rigid-body motion", group) > group
    assert f"### square · {RAISING}" in markdown
    assert "the adapter did not finish" in markdown
    details = markdown.index("<details><summary>Passing and unchecked checks")
    for check in result.failures:
        assert 0 < markdown.index(check.message.replace("|", "\\|")) < details


def test_passing_checks_are_folded_and_failed_rows_highlighted(report):
    result, folder = report
    html = (folder / "index.html").read_text()
    passed = sum(1 for c in result.checks if c.passed or c.status == "missing")
    assert f"<details><summary>Passing and unchecked checks ({passed})</summary>" in html
    groups, rest = html.split("Failed checks, by case and adapter</h2>")[1].split(
        "<h2>Not run or failed</h2>")
    assert groups.count("<tr class='failed'>") == len(result.failures)
    not_run = rest.split("</table>")[0]
    crashed = sum(r.status == "failed" for r in result.rows)
    assert crashed == 4 and not_run.count("<tr class='failed'>") == crashed


def test_the_page_records_version_commit_command_cache_and_phase_times(report):
    result, folder = report
    markdown = (folder / "index.md").read_text()
    head = markdown.split("## Summary")[0]
    assert re.search(r"femcheck \S+ \(commit [0-9a-f]{12}", head)
    assert "command: " in head
    solves = sum(r.status in ("ok", "failed", "timeout") for r in result.rows)
    assert f"of {solves} solves reused unchanged results" in head
    for phase in ("solve", "analysis", "checks and diagnosis", "report files and plots"):
        assert re.search(rf"{phase} \d+\.\d s", head), phase


def test_a_convergence_table_per_case_as_text_and_latex(report):
    result, folder = report
    text = (folder / "convergence_manufactured2d.txt").read_text().splitlines()
    assert text[0] == "# manufactured2d (reference)"
    assert text[1].split()[:5] == ["level", "n_dofs", "h", "l2", "error"]
    [l0, l1] = [r for r in result.rows if (r.case, r.adapter) ==
                ("manufactured2d", "reference")]
    assert text[3].split()[3] == f"{l1.errors['l2'].absolute:.3e}"
    latex = (folder / "convergence_manufactured2d.tex").read_text()
    assert "\\begin{tabular}" in latex and latex.count("\\\\") == 3  # header and two levels
    assert not (folder / "convergence_square.txt").exists()  # no exact solution: no table


STVK_WEAKNESS = "StVK loses convexity under strong compression"


def compression_run(folder, law: str):
    """compression2d with ``law`` through the oracle, its report in folder/run."""
    selection = Selection(["compression2d"], ["reference"], levels=[0],
                          params={"law": law, "p": 1.0})
    result, index = run_suite(selection, report_dir=folder / "run", cache_dir=folder / "cache",
                              baseline_dir=folder / "baselines", quiet=True)
    return result, index.parent


def test_a_stvk_compression_case_names_the_weakness_and_links_the_study(tmp_path):
    study = tmp_path / "stress-20261217-120000"  # femcheck stress's default folder name
    study.mkdir()
    (study / "results.json").write_text(json.dumps({"compression": {"findings": []}}))
    other = tmp_path / "stress-20261217-130000"  # newer, but without the compression study
    other.mkdir()
    (other / "results.json").write_text(json.dumps({"locking": {"findings": []}}))
    result, folder = compression_run(tmp_path, "stvk")
    link = "../stress-20261217-120000/index.html#compression"
    html, markdown = (folder / "index.html").read_text(), (folder / "index.md").read_text()
    assert STVK_WEAKNESS in html and f"<a href='{link}'>" in html
    assert f"]({link})" in markdown and "s = 1/√3" in markdown
    # the link's target: the stress page's compression study carries that anchor
    page = render_html("stress", report_sections([StudyResult("compression", "t", {})], "c"))
    assert "id='compression'" in page
    # without a stress report beside it, the sentence names the command instead
    [sentence] = stvk_compression_note(result, None)
    assert sentence.startswith(STVK_WEAKNESS)
    assert sentence.endswith("`femcheck stress --studies compression`.")


def test_a_neo_hookean_compression_case_does_not_name_the_stvk_weakness(tmp_path):
    """Negative test: the sentence is about StVK only."""
    _, folder = compression_run(tmp_path, "neo_hookean")
    assert "Summary: case levels × adapters" in (folder / "index.md").read_text()
    assert STVK_WEAKNESS not in (folder / "index.md").read_text()
    assert STVK_WEAKNESS not in (folder / "index.html").read_text()
