"""The command line as a user meets it: --version, help without doubled defaults, the
case-file option's name, ``femcheck list``'s dimensions."""

from __future__ import annotations

import re

import pytest

from femcheck import __version__
from femcheck.cli import EXTRA_COMMANDS, build_parser, main


def test_version_names_the_release_and_the_commit(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["--version"])
    assert exited.value.code == 0
    printed = capsys.readouterr().out.strip()
    assert re.fullmatch(rf"femcheck {re.escape(__version__)} \(commit ([0-9a-f]{{12}}"
                        r"(\+changes)?|unknown)\)", printed), printed


@pytest.mark.parametrize("command", ["run", *EXTRA_COMMANDS])
def test_help_says_each_default_once_and_never_none(command):
    parser = build_parser()
    [commands] = [a for a in parser._actions if a.dest == "command"]
    text = commands.choices[command].format_help()
    flat = " ".join(text.split())
    assert "(default: None)" not in flat
    for option in re.split(r"\n  (?=-)", text):
        assert option.count("(default") <= 1, option


def test_a_command_imports_only_its_own_module():
    """``femcheck run`` does not import bench's, stress's or dynamics's modules (a second of
    start-up), while the whole help still lists every command."""
    import subprocess
    import sys

    probe = ("import sys; from femcheck.cli import EXTRA_COMMANDS, build_parser; "
             "parser = build_parser('run'); "
             "print(sorted(m for m, _ in EXTRA_COMMANDS.values() if m in sys.modules)); "
             "[c] = [a for a in build_parser()._actions if a.dest == 'command']; "
             "print(sorted(c.choices))")
    loaded, listed = subprocess.run([sys.executable, "-c", probe], capture_output=True,
                                    text=True, check=True).stdout.splitlines()
    assert loaded == "[]"
    assert all(name in listed for name in ["run", "list", *EXTRA_COMMANDS])


def test_case_file_takes_a_file(capsys):
    parser = build_parser()
    [commands] = [a for a in parser._actions if a.dest == "command"]
    text = " ".join(commands.choices["run"].format_help().split())
    assert "--case-file FILE" in text and "TOML" in text


def test_list_gives_the_mesh_file_case_no_zero_dimension(capsys):
    assert main(["list"]) == 0
    printed = capsys.readouterr().out
    assert "0D" not in printed
    [entry] = [line for line in printed.splitlines() if line.strip().startswith("[2D or 3D")]
    assert "as the file says" in entry


def test_a_quiet_run_prints_no_matplotlib_warning(tmp_path):
    """Under --quiet, stderr holds nothing but what femcheck itself says (a fresh process:
    matplotlib warns once, at its first import)."""
    import subprocess
    import sys

    completed = subprocess.run(
        [sys.executable, "-m", "femcheck", "run", "--cases", "square", "--levels", "0",
         "--adapters", "reference", "--report-dir", str(tmp_path / "report"), "--cache-dir",
         str(tmp_path / "cache"), "--baseline-dir", str(tmp_path / "baselines"), "--quiet"],
        capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    assert "Warning" not in completed.stderr and "warn" not in completed.stderr, completed.stderr
    assert (tmp_path / "report" / "timings.png").exists()  # matplotlib did draw
