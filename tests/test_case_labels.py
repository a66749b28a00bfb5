"""Case labels are unique within a run: rows, checks, baselines and nodal output are keyed
by them, so a case file or factory labelled as another run (or as a built-in case) would be
judged together with it. Found by running MacNeal-Harder's patch test saved as
patch2d.toml beside the built-in patch2d: the file's published energy 3.6 was checked
against the built-in patch2d's rows (0.00085), and built-in checks and baselines would
judge any file of a built-in's name."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from femcheck.cli import main
from femcheck.runner import Selection, check_case_labels

PATCH = Path(__file__).resolve().parents[1] / "examples" / "macneal_harder"


@pytest.fixture
def patch_as(tmp_path):
    """MacNeal-Harder's patch case file saved under another name."""
    def saved(name: str) -> str:
        shutil.copy(PATCH / "patch.msh", tmp_path / "patch.msh")
        shutil.copy(PATCH / "patch.toml", tmp_path / name)
        return str(tmp_path / name)
    return saved


@pytest.mark.parametrize("cases", [["patch2d"], []])
def test_a_case_file_named_as_a_built_in_case_is_refused(tmp_path, patch_as, capsys, cases):
    """Negative test: with the built-in selected or not, the label 'patch2d' is taken."""
    selection = ["--cases", ",".join(cases)] if cases else []
    status = main(["run", *selection, "--levels", "0", "--case-file", patch_as("patch2d.toml"),
                   "--adapters", "reference", "--report-dir", str(tmp_path / "report"),
                   "--no-cache", "--quiet"])
    assert status == 2
    error = capsys.readouterr().err
    assert "patch2d.toml would have the case label 'patch2d', as the built-in case patch2d" \
        in error
    assert not (tmp_path / "report").exists()


def test_a_case_file_and_a_factory_of_one_label_are_refused(patch_as):
    selection = Selection([], ["reference"], case_files=[patch_as("plate.toml")],
                          factories=["some_module:plate"])
    with pytest.raises(ValueError, match=r"factory some_module:plate would have the case "
                                         r"label 'plate', as case file .*plate\.toml"):
        check_case_labels(selection)


def test_distinct_labels_pass(patch_as):
    check_case_labels(Selection(["patch2d"], ["reference"], case_files=[patch_as("patch.toml")],
                                factories=["some_module:plate"]))
