"""`femcheck init` writes a case file family that loads and refuses to overwrite."""

from __future__ import annotations

from femcheck import cases
from femcheck.cases.mesh_file import case_file_levels
from femcheck.cli import main


def test_init_writes_a_case_file_family_that_loads_at_every_level(tmp_path, capsys):
    assert main(["init", str(tmp_path / "mine")]) == 0
    case = tmp_path / "mine" / "case.toml"
    assert f"femcheck run --case-file {case}" in capsys.readouterr().out
    assert case_file_levels(case) == (0, 1, 2)
    problems = [cases.load_case(case, level) for level in (0, 1, 2)]
    assert [p.mesh.n_nodes for p in problems] == [9 * 3, 17 * 5, 33 * 9]
    assert {d.boundary for d in problems[0].dirichlet} == {"left"}
    assert set(problems[0].probes) == {"tip_uy"}


def test_init_never_overwrites(tmp_path, capsys):
    assert main(["init", str(tmp_path)]) == 0
    before = (tmp_path / "case.toml").read_text()
    (tmp_path / "case.toml").write_text(before + "# my edit\n")
    assert main(["init", str(tmp_path)]) == 2
    assert "not overwriting" in capsys.readouterr().err
    assert (tmp_path / "case.toml").read_text().endswith("# my edit\n")
