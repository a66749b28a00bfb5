"""femcheck.api.dynamics: the dynamics cross-check from Python, as ``femcheck dynamics``.

The example case file (examples/forced_cantilever/beam.toml) at level 0 with the oracle and
scikit-fem: the same tables the command writes, a report folder replaced whole, a
framework with a wrong mass failing, and bad input named before anything is integrated.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from femcheck import api
from femcheck.adapters.skfem_adapter import SkfemAdapter
from femcheck.usage import UsageError

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "forced_cantilever" / "beam.toml"


def test_dynamics_of_a_case_file_returns_the_commands_tables(tmp_path):
    folder = tmp_path / "report"
    folder.mkdir()
    (folder / "stale.csv").write_text("from an earlier report\n")
    result = api.dynamics(EXAMPLE, levels=[0], adapters=["skfem"], report_dir=folder)
    assert result.passed
    assert list(result.trajectories["framework"]) == ["reference", "skfem"]
    assert result.trajectories["agrees"].all()
    assert len(result.frequencies) == 2 * 3  # the oracle and scikit-fem, 3 modes
    assert set(result.matrices["framework"]) == {"skfem"}
    assert result.limits.empty  # a case file has no beam theory to compare with
    assert result.report == folder / "index.md" and "PASS" in result.report.read_text()
    assert (folder / "trajectories.csv").is_file() and (folder / "junit.xml").is_file()
    assert not (folder / "stale.csv").exists()  # the folder is replaced whole


def test_a_framework_with_a_wrong_mass_fails(tmp_path, monkeypatch):
    assemble = SkfemAdapter.assemble_matrices

    def heavier(self, problem, damping=None):  # ρ 1 % too high
        system = assemble(self, problem, damping)
        return replace(system, M=1.01 * system.M, M_lumped=1.01 * system.M_lumped)

    monkeypatch.setattr(SkfemAdapter, "assemble_matrices", heavier)
    result = api.dynamics(EXAMPLE, levels=[0], adapters=["skfem"], report_dir=tmp_path / "r")
    assert not result.passed
    skfem = result.trajectories[result.trajectories["framework"] == "skfem"]
    assert not skfem["agrees"].any()
    assert "FAIL" in result.report.read_text()


@pytest.mark.parametrize("keywords, phrase", [
    ({"levels": [7]}, "[7] not levels of"),
    ({"adapters": ["nosuch"]}, "nosuch assemble no matrices here"),
    ({"modes": 0}, "--modes must be at least 1, got 0"),
])
def test_bad_input_is_named_and_leaves_no_report(tmp_path, keywords, phrase):
    folder = tmp_path / "report"
    with pytest.raises(UsageError) as raised:
        api.dynamics(EXAMPLE, report_dir=folder, **keywords)
    assert phrase in str(raised.value)
    assert not folder.exists() and list(tmp_path.iterdir()) == []  # no staging folder left


def test_a_bad_parameter_of_a_built_in_case_is_named(tmp_path):
    with pytest.raises(UsageError, match="nosuch"):
        api.dynamics(case="slender_cantilever", levels=[0], params={"nosuch": 1.0},
                     report_dir=tmp_path / "r")
