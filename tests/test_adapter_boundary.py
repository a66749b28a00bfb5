"""The adapter boundary: every Solution is admitted against its contract before the
harness analyses, caches or reports it. A bad one is a failed row naming the adapter and
what was wrong; it is never cached; the other rows, the report and junit.xml survive.

The misbehaving adapters (tests/fault_adapters.py) run through the real isolated path."""

from __future__ import annotations

import copy
import dataclasses
from xml.etree import ElementTree

import numpy as np
import pytest

from femcheck import cases
from femcheck.admission import admit
from femcheck.cli import EXIT_FAIL, main
from femcheck.contracts.solution import Solution, load_solution, save_solution
from femcheck.harness import run_suite
from femcheck.runner import Selection

FAULTS = "tests.fault_adapters"

# adapter class -> a fragment its rejection message must contain (what was wrong)
BAD_ADAPTERS = {
    "FlatDisplacementAdapter": "displacement of shape (12,), expected (6, 2) (n_nodes, dim)",
    "NoDisplacementAdapter": "status 'ok' but no displacement",
    "NanDisplacementAdapter": "displacement is not finite at 1 node(s), first at node 5",
    "HugeDisplacementAdapter": "displacement reaches 1e+308",
    "StringDisplacementAdapter": "displacement of dtype <U1, expected real numbers",
    "ObjectDisplacementAdapter": "ObjectDisplacementAdapter returned a result that cannot be "
                                 "read back: ValueError: Object arrays cannot be loaded when "
                                 "allow_pickle=False",
    "WrongReactionsAdapter": "reactions of shape (5, 2), expected (6, 2)",
    "NanEnergyAdapter": "strain_energy = nan, expected a finite number",
    "NegativeEnergyAdapter": "½uᵀKu of an elastic body is ≥ 0",
    "UnknownStatusAdapter": "status 'done', expected one of ok, failed, skipped, timeout",
    "OtherCaseAdapter": "a Solution for case 'some-other-case' level 0, "
                        "expected case 'square' level 0",
    "NoneAdapter": "solve() returned a NoneType, expected a femcheck Solution",
    "DictAdapter": "solve() returned a dict, expected a femcheck Solution",
    "RaisingSolveAdapter": "RuntimeError: stiffness matrix is singular at dof 3",
}


@pytest.fixture(scope="module")
def bad_run(tmp_path_factory):
    """One run of the oracle and every bad adapter on square level 0 (6 nodes, 2D)."""
    folder = tmp_path_factory.mktemp("boundary")
    adapters = ["reference", *(f"{FAULTS}:{name}" for name in BAD_ADAPTERS)]
    result, index = run_suite(Selection(["square"], adapters, levels=[0], timeout=120),
                              report_dir=folder / "report", cache_dir=folder / "cache",
                              baseline_dir=folder / "baselines", quiet=True)
    return result, index, folder


@pytest.mark.parametrize("name", list(BAD_ADAPTERS))
def test_a_bad_solution_is_a_failed_row_naming_the_adapter_and_the_fault(bad_run, name):
    result, _, _ = bad_run
    adapter = f"{FAULTS}:{name}"
    [row] = [r for r in result.rows if r.adapter == adapter]
    assert row.status == "failed"
    assert BAD_ADAPTERS[name] in row.reason
    [failure] = [c for c in result.failures if c.adapter == adapter]
    assert failure.quantity == "run" and adapter in failure.message


def test_the_oracle_report_and_junit_survive_the_bad_adapters(bad_run):
    result, index, folder = bad_run
    [oracle] = [r for r in result.rows if r.adapter == "reference"]
    assert oracle.status == "ok" and oracle.max_displacement > 0
    report = index.parent
    for name in ("index.md", "index.html", "results.csv", "checks.json", "junit.xml"):
        assert (report / name).is_file(), name
    # a Solution the harness had to reject could not be judged: an <error>, not a <failure>
    errors = list(ElementTree.parse(report / "junit.xml").getroot().iter("error"))
    failed_adapters = {a for a in BAD_ADAPTERS if any(a in f.get("message") for f in errors)}
    assert failed_adapters == set(BAD_ADAPTERS)


def test_a_bad_solution_is_never_cached(bad_run):
    _, _, folder = bad_run
    # only the oracle's one result is stored: a rejected Solution must not be served again
    stored = [load_solution(path) for path in (folder / "cache").glob("*.npz")]
    assert [s.adapter for s in stored] == ["reference"]


def test_a_cached_entry_that_fails_admission_is_solved_again(tmp_path):
    selection = Selection(["square"], ["reference"], levels=[0])
    arguments = dict(quiet=True, report_dir=tmp_path / "report", cache_dir=tmp_path / "cache",
                     baseline_dir=tmp_path / "baselines")
    run_suite(selection, **arguments)
    [entry] = (tmp_path / "cache").glob("*.npz")
    tampered = load_solution(entry)
    tampered.displacement = tampered.displacement.ravel()  # what a broken adapter used to cache
    save_solution(entry, tampered)
    result, _ = run_suite(selection, **arguments)
    [row] = result.rows
    assert row.status == "ok" and not row.cached  # solved again, not served
    assert load_solution(entry).displacement.shape == (6, 2)  # and the entry repaired


def test_a_huge_displacement_fails_the_cli_run_with_report_and_junit(tmp_path):
    argv = ["run", "--cases", "square", "--levels", "0", "--adapters",
            f"reference,{FAULTS}:HugeDisplacementAdapter", "--report-dir", str(tmp_path / "report"),
            "--cache-dir", str(tmp_path / "cache"), "--baseline-dir", str(tmp_path / "baselines"),
            "--quiet"]
    assert main(argv) == EXIT_FAIL
    junit = ElementTree.parse(tmp_path / "report" / "junit.xml").getroot()
    [error] = junit.iter("error")
    assert not list(junit.iter("failure"))
    message = error.get("message")
    assert "HugeDisplacementAdapter" in message and "1e+308" in message
    assert "FAIL" in (tmp_path / "report" / "index.md").read_text()


# ---------------------------------------------------------------- admit() itself


@pytest.fixture(scope="module")
def square():
    return cases.build("square", 0)


@pytest.fixture(scope="module")
def good(square):
    from femcheck.reference import solve

    return solve(square)


def test_a_good_solution_is_admitted_unchanged(square, good):
    admitted = admit(copy.deepcopy(good), square, "reference")
    assert admitted.ok
    assert np.array_equal(admitted.displacement, good.displacement)


def test_integer_displacements_are_admitted_as_floats(square, good):
    solution = copy.deepcopy(good)
    solution.displacement = np.zeros((6, 2), dtype=np.int32)
    solution.reactions = None  # reactions are optional
    admitted = admit(solution, square, "mine")
    assert admitted.ok and admitted.displacement.dtype == float


def test_a_negative_energy_at_round_off_is_admitted(square, good):
    # 1e-12 × |fᵀu| below zero: within ENERGY_ROUNDOFF (1e-10) of it, a zero-energy solve
    solution = copy.deepcopy(good)
    solution.strain_energy = -1e-12 * abs(good.external_work)
    assert admit(solution, square, "mine").ok


def test_failed_skipped_and_timeout_solutions_pass_as_they_are(square):
    for status in ("failed", "skipped", "timeout"):
        solution = Solution("mine", "square", 0, status=status, reason="why")
        assert admit(solution, square, "mine") is solution


@pytest.mark.parametrize("change, fragment", [
    (lambda s: setattr(s, "displacement", np.zeros((6, 3))), "shape (6, 3), expected (6, 2)"),
    (lambda s: setattr(s, "displacement", np.full((6, 2), np.inf)), "not finite at 6 node(s)"),
    (lambda s: setattr(s, "displacement", np.zeros((6, 2), dtype=complex)), "dtype complex128"),
    (lambda s: setattr(s, "displacement", np.array([[object()] * 2] * 6)), "dtype object"),
    (lambda s: setattr(s, "reactions", np.full((6, 2), np.nan)), "reactions is not finite"),
    (lambda s: setattr(s, "external_work", float("inf")), "external_work = inf"),
    (lambda s: setattr(s, "strain_energy", "0.5"), "strain_energy is a str"),
    (lambda s: setattr(s, "level", 3), "level 3, expected case 'square' level 0"),
    (lambda s: setattr(s, "solver", {"name": "lu"}), "solver is a dict"),
    (lambda s: setattr(s, "timings", {"solve": float("nan")}), "timings"),
    (lambda s: setattr(s, "reason", None), "reason is a NoneType"),
], ids=["dim", "inf", "complex", "object", "nan-reactions", "inf-work", "str-energy", "level",
        "solver", "nan-timing", "reason"])
def test_each_breach_of_the_contract_is_named(square, good, change, fragment):
    solution = copy.deepcopy(good)
    change(solution)
    rejected = admit(solution, square, "mine:MyFem")
    assert rejected.status == "failed" and rejected.displacement is None
    assert rejected.reason.startswith("mine:MyFem returned an invalid result: ")
    assert fragment in rejected.reason
    assert (rejected.adapter, rejected.case, rejected.level) == ("mine:MyFem", "square", 0)


def test_a_non_solution_is_rejected(square):
    rejected = admit({"displacement": None}, square, "mine")
    assert rejected.status == "failed" and "a dict, expected a femcheck Solution" in rejected.reason


@pytest.mark.parametrize("value", [float("inf"), -float("inf"), 1e308, float("nan")], ids=str)
def test_the_report_survives_non_finite_and_huge_numbers_anywhere(tmp_path, value):
    # Admission keeps such values out of Solutions, but derived numbers (an overflowing
    # error norm, a diverged order fit) can still be inf or NaN: the report must be written.
    import json

    from femcheck.run_report import write_report

    selection = Selection(["manufactured2d"], ["reference", "skfem"], levels=[0, 1, 2])
    result, _ = run_suite(selection, report_dir=tmp_path / "first", cache_dir=tmp_path / "cache",
                          baseline_dir=tmp_path / "baselines", quiet=True)
    result.rows = [_every_float(row, value) for row in result.rows]
    result.checks = [_every_float(check, value) for check in result.checks]
    result.convergence = [_every_float(record, value) for record in result.convergence]
    index = write_report(result, tmp_path / "report")
    assert index.is_file() and (tmp_path / "report" / "index.html").is_file()
    ElementTree.parse(tmp_path / "report" / "junit.xml")
    def not_json(constant):  # json.loads would accept NaN / Infinity, which JSON does not have
        raise AssertionError(f"results.json holds {constant}")

    rows = json.loads((tmp_path / "report" / "results.json").read_text(), parse_constant=not_json)
    assert len(rows) == 6


def _every_float(record, value: float):
    """``record`` (a typed row or check record, its sub-records, or a dict) with every float
    in it replaced by ``value``."""
    if isinstance(record, float):
        return value
    if isinstance(record, dict):
        return {key: _every_float(item, value) for key, item in record.items()}
    if dataclasses.is_dataclass(record):
        return dataclasses.replace(record, **{
            field.name: _every_float(getattr(record, field.name), value)
            for field in dataclasses.fields(record)})
    return record
