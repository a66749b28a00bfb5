"""The examples run as tests: each benchmark case file through `femcheck run`, passing, with
its published values checked and its convergence orders reported; the mesh generator
reproduces the committed meshes."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

from femcheck.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ADAPTERS = "reference,skfem"  # the oracle and one framework: the examples' own checks

# case file, the published checks it must pass, and each error norm's expected order with
# the rate band ±0.1 of the built-in cases (P1: L2 order 2, H1 and energy order 1), fitted
# on the finest 3 levels like the built-in cantilever (the coarsest, 2 cells deep, are
# pre-asymptotic: the beam's L2 order over all 5 levels is 1.85)
BENCHMARKS = [
    ("lame_cylinder/cylinder.toml", ["probe:inner_ur"],
     {"l2_error": 2.0, "h1_error": 1.0, "energy_error": 1.0}),
    # the H1 seminorm is superconvergent on these structured meshes (rates 1.7 → 1.4, going
    # to 1 only beyond level 4): no H1 order, as for the built-in cantilever
    ("timoshenko_cantilever/beam.toml", ["probe:tip_uy"],
     {"l2_error": 2.0, "energy_error": 1.0}),
    ("macneal_harder/patch.toml", ["probe:inner1_ux", "strain_energy"], {}),
    ("nafems_le1/le1.toml", ["probe:D_syy"], {}),
    ("plate.toml", [], {}),
]


def _run(case_file: str, report: Path) -> tuple[int, list[dict], list[dict]]:
    status = main(["run", "--case-file", str(EXAMPLES / case_file), "--adapters", ADAPTERS,
                   "--report-dir", str(report), "--no-cache", "--quiet", "--fit-levels", "3"])
    checks = json.loads((report / "checks.json").read_text())
    with open(report / "convergence.csv") as file:
        convergence = list(csv.DictReader(file))
    return status, checks, convergence


@pytest.mark.parametrize("case_file, published, orders", BENCHMARKS,
                         ids=[entry[0].split("/")[0] for entry in BENCHMARKS])
def test_each_example_passes_its_checks(tmp_path, case_file, published, orders):
    status, checks, convergence = _run(case_file, tmp_path / "report")
    # a missing baseline is reported, not a failure (femcheck.check_records)
    failures = [check["message"] for check in checks
                if not check["passed"] and check["status"] != "missing"]
    assert status == 0 and not failures, failures
    for adapter in ADAPTERS.split(","):
        passed = {c["quantity"] for c in checks if c["source"] == "published"
                  and c["adapter"] == adapter and c["passed"]}
        assert passed == set(published), (adapter, passed)
        # the case file declares the same orders ([orders]): checked by femcheck itself
        declared = {c["quantity"] for c in checks if c["quantity"].startswith("order:")
                    and c["adapter"] == adapter and c["passed"]}
        assert declared == {f"order:{norm}" for norm in orders}, (adapter, declared)
        for norm, order in orders.items():
            [study] = [c for c in convergence if c["adapter"] == adapter
                       and c["quantity"] == norm and c["study"] == "observed order"]
            assert abs(float(study["observed_order"]) - order) <= 0.1, (adapter, norm, study)


def test_the_mesh_generator_reproduces_the_committed_meshes(tmp_path):
    sys.path.insert(0, str(EXAMPLES))
    try:
        import make_meshes
    finally:
        sys.path.remove(str(EXAMPLES))
    make_meshes.main(tmp_path)
    written = sorted(path.relative_to(tmp_path) for path in tmp_path.rglob("*.msh"))
    assert len(written) == 5 + 5 + 6 + 1
    for name in written:
        assert (tmp_path / name).read_bytes() == (EXAMPLES / name).read_bytes(), name


def test_the_forced_cantilever_dynamics_example_passes(tmp_path):
    """examples/forced_cantilever: a tip load of t through femcheck dynamics --case-file,
    each framework's trajectory within the scene's tolerance of the oracle's."""
    report = tmp_path / "report"
    status = main(["dynamics", "--case-file", str(EXAMPLES / "forced_cantilever" / "beam.toml"),
                   "--adapters", ADAPTERS.split(",", 1)[1], "--report-dir", str(report)])
    with open(report / "trajectories.csv") as file:
        rows = list(csv.DictReader(file))
    assert status == 0 and rows and all(row["agrees"] == "True" for row in rows), rows
    assert {row["framework"] for row in rows} == set(ADAPTERS.split(","))


def test_the_cantilever_frequencies_example_passes(capsys):
    import runpy

    with pytest.raises(SystemExit) as status:
        runpy.run_path(str(EXAMPLES / "cantilever_frequencies.py"), run_name="__main__")
    assert status.value.code == 0
    printed = capsys.readouterr().out
    assert printed.count("True") == 6 and "False" not in printed  # 2 frameworks × 3 modes
