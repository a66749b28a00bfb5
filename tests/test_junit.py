"""junit.xml of a failing run: valid against the common JUnit schema (Jenkins xunit's
junit-10.xsd, tests/schemas/), counts that match its entries, a crash as an <error>, a
skip as <skipped>, a disagreement as a <failure> that carries its diagnosis, one naming
scheme ``case/level/adapter/quantity``, and no missing baseline counted as a skip."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

import pytest

from femcheck.adapters.reference_adapter import ReferenceAdapter
from femcheck.harness import run_suite
from femcheck.junit_xml import JunitCase, write_junit_file
from femcheck.runner import Selection

xmlschema = pytest.importorskip("xmlschema")

SCHEMA = Path(__file__).parent / "schemas" / "junit-10.xsd"
SHIFTED = "tests.fault_adapters:ShiftedAdapter"
RAISING = "tests.fault_adapters:RaisingSolveAdapter"
PLANE_ONLY = "tests.test_junit:PlaneOnlyAdapter"


class PlaneOnlyAdapter(ReferenceAdapter):
    """The oracle without 3D: a 3D case is a skip with a reason."""

    capabilities = ReferenceAdapter.capabilities - {"dim3"}


@pytest.fixture(scope="module")
def junit(tmp_path_factory):
    """A run with a disagreement (shifted), a crash (raising) and a skip (plane only)."""
    folder = tmp_path_factory.mktemp("junit")
    selection = Selection(["square", "tetrahedron"], ["reference", SHIFTED, RAISING, PLANE_ONLY],
                          levels=[0])
    result, index = run_suite(selection, report_dir=folder / "report", cache_dir=folder / "cache",
                              baseline_dir=folder / "baselines", quiet=True)
    return result, index.parent / "junit.xml"


def test_the_file_of_a_failing_run_validates_against_the_junit_schema(junit):
    _, path = junit
    xmlschema.XMLSchema(SCHEMA).validate(path)


def test_the_schema_rejects_a_suite_without_its_errors_count(tmp_path):
    """The negative test of the validation: the schema is not a rubber stamp (the file
    femcheck wrote before had no ``errors`` attribute and was invalid)."""
    bad = tmp_path / "bad.xml"
    bad.write_text("<testsuites><testsuite name='a' tests='1' failures='0'>"
                   "<testcase name='x'/></testsuite></testsuites>")
    with pytest.raises(xmlschema.XMLSchemaValidationError, match="errors"):
        xmlschema.XMLSchema(SCHEMA).validate(bad)


def test_every_suite_counts_exactly_its_entries(junit):
    _, path = junit
    suites = ElementTree.parse(path).getroot()
    for suite in suites.iter("testsuite"):
        cases = suite.findall("testcase")
        assert int(suite.get("tests")) == len(cases)
        for kind, attribute in (("failure", "failures"), ("error", "errors"),
                                ("skipped", "skipped")):
            assert int(suite.get(attribute)) == sum(c.find(kind) is not None for c in cases)
    for attribute in ("tests", "failures", "errors"):
        assert int(suites.get(attribute)) == sum(int(s.get(attribute))
                                                 for s in suites.iter("testsuite"))


def test_crash_is_an_error_skip_is_skipped_disagreement_is_a_failure(junit):
    _, path = junit
    cases = {c.get("name"): c for c in ElementTree.parse(path).getroot().iter("testcase")}
    for case in ("square", "tetrahedron"):  # the raising adapter crashed on both
        error = cases[f"{case}/L0/{RAISING}/run"].find("error")
        assert error is not None and "stiffness matrix is singular" in error.text
    skipped = cases[f"tetrahedron/L0/{PLANE_ONLY}/run"].find("skipped")
    assert skipped is not None and "dim3" in skipped.get("message")
    assert cases[f"square/L0/{PLANE_ONLY}/run"].find("skipped") is None
    failure = cases[f"square/L0/{SHIFTED}/max_diff_vs_oracle"].find("failure")
    assert failure is not None and "obtained" in failure.text
    assert "diagnosis:" in failure.text and "rigid" in failure.text.lower()
    totals = ElementTree.parse(path).getroot()
    assert int(totals.get("errors")) == 2


def test_names_are_case_level_adapter_quantity_and_solves_carry_their_time(junit):
    result, path = junit
    cases = list(ElementTree.parse(path).getroot().iter("testcase"))
    for case in cases:
        parts = case.get("name").split("/")
        assert len(parts) == 4, case.get("name")
        assert parts[0] == case.get("classname")
        assert parts[1] == "all" or parts[1].startswith("L")
    solved = [c for c in cases if c.get("name") == "square/L0/reference/run"]
    [row] = [r for r in result.rows if (r.case, r.adapter) == ("square", "reference")]
    assert float(solved[0].get("time")) == pytest.approx(row.timings["wall"], abs=5e-4)
    assert float(solved[0].get("time")) > 0


def test_missing_baselines_are_listed_not_skipped(junit):
    result, path = junit
    missing = [c for c in result.checks if c.status == "missing"]
    assert missing  # a fresh baseline folder: every baseline is missing
    root = ElementTree.parse(path).getroot()
    skipped = [c for c in root.iter("testcase") if c.find("skipped") is not None]
    assert len(skipped) == 1  # the plane-only adapter's 3D case, nothing else
    listed = "".join(s.findtext("system-out") or "" for s in root.iter("testsuite"))
    assert f"{len([m for m in missing if m.case == 'square'])} values without a stored " \
           "baseline" in listed


def test_an_unknown_outcome_is_refused():
    with pytest.raises(ValueError, match="outcome 'broken'"):
        JunitCase("suite", "name", "broken")


def test_times_are_written_as_the_schema_wants(tmp_path):
    """1e-05 s or NaN would break SUREFIRE_TIME; they are written as 0.000."""
    path = write_junit_file([JunitCase("s", "a", seconds=1e-5), JunitCase("s", "b",
                                                                          seconds=float("nan"))],
                            tmp_path / "t.xml", "t")
    xmlschema.XMLSchema(SCHEMA).validate(path)
    times = [c.get("time") for c in ElementTree.parse(path).getroot().iter("testcase")]
    assert times == ["0.000", "0.000"]


def test_no_report_file_name_has_a_colon(junit):
    """A user's adapter is named "module:Class"; its nodal files must not carry the ':'."""
    _, path = junit
    names = [p.name for p in path.parent.rglob("*")]
    assert any(SHIFTED.split(":")[0] in name for name in names)  # its NPZ is there
    assert not [name for name in names if ":" in name]
