"""A case file's [orders]: expected convergence orders of its errors to [exact], checked
over its levels like the built-in cases' orders (an "analytic" check at level "all")."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from femcheck import cases
from femcheck.cli import main

BEAM = Path(__file__).resolve().parents[1] / "examples" / "timoshenko_cantilever"

#: P1's orders, with the built-in cantilever's band (its measured oracle L2 rates settle at
#: 1.94, 1.98 on the same five meshes; the tip deflection, a nodal value, at the L2 order)
ORDERS = '''
[orders]
l2_error = 2.0
"probe:tip_uy:error" = { order = 2.0, band = 0.1, reason = "a nodal value: the L2 order" }
energy_error = {order}
'''


def beam_with_orders(folder: Path, energy_order: float) -> Path:
    """Timoshenko's cantilever (the example) with [orders] added, its energy-norm order
    ``energy_order``."""
    folder.mkdir()
    for mesh in BEAM.glob("beam_*.msh"):
        shutil.copy(mesh, folder / mesh.name)
    example = (BEAM / "beam.toml").read_text().split("\n[orders]")[0]  # its own: replaced
    text = example + ORDERS.replace("{order}", repr(energy_order))
    (folder / "beam.toml").write_text(text)
    return folder / "beam.toml"


def run(path: Path, report: Path) -> tuple[int, dict]:
    status = main(["run", "--case-file", str(path), "--adapters", "reference",
                   "--report-dir", str(report), "--baseline-dir", str(report.parent / "b"),
                   "--no-cache", "--quiet"])
    checks = json.loads((report / "checks.json").read_text())
    return status, {c["quantity"]: c for c in checks if c["quantity"].startswith("order:")}


def test_the_orders_load_into_the_problem(tmp_path):
    problem = cases.load_case(beam_with_orders(tmp_path / "beam", 1.0), 0)
    assert [(o.quantity, o.order, o.band) for o in problem.expected_orders] == [
        ("l2_error", 2.0, 0.1), ("probe:tip_uy:error", 2.0, 0.1), ("energy_error", 1.0, 0.1)]
    assert problem.expected_orders[1].reason == "a nodal value: the L2 order"


@pytest.fixture(scope="module")
def passing(tmp_path_factory):
    folder = tmp_path_factory.mktemp("orders")
    return run(beam_with_orders(folder / "beam", 1.0), folder / "report")


def test_declared_orders_are_checked_over_the_levels(passing):
    status, orders = passing
    assert status == 0
    assert sorted(orders) == ["order:energy_error", "order:l2_error",
                              "order:probe:tip_uy:error"]
    for check in orders.values():
        assert check["passed"] and check["source"] == "analytic" and check["level"] == "all"
        assert abs(check["obtained"] - check["expected"]) <= 0.1
    assert "fitted over" in orders["order:l2_error"]["reason"]  # which levels, stated


def test_a_wrong_expected_order_fails_the_run(tmp_path):
    """Negative test: the energy norm declared O(h²) (P1 gives O(h)) fails, naming it."""
    status, orders = run(beam_with_orders(tmp_path / "beam", 2.0), tmp_path / "report")
    assert status == 1
    assert not orders["order:energy_error"]["passed"]
    assert orders["order:l2_error"]["passed"]
