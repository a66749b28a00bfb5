"""scripts/setup's optional frameworks: each optional, idempotent, limited by FEMCHECK_FRAMEWORKS,
apt installs refused when they would touch dolfinx's dependencies.

The script is sourced in bash (which defines its functions without running it) with its
python, frameworks file, constraints and stamp folder pointed into a temporary folder;
the fake python logs every pip call and fails for packages named "broken*", a fake apt-get
replays a recorded simulation. Nothing is installed for real.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from femcheck.adapters import ADAPTERS

ROOT = Path(__file__).resolve().parents[1]
FAKE_PYTHON = """#!/bin/bash
echo "$*" >> "$(dirname "$0")/calls.log"
case "$*" in *broken*) echo "ERROR: No matching distribution found for broken" >&2; exit 1 ;; esac
"""
# recorded from `apt-get install -s --no-install-recommends python3-sfepy` on this machine
SFEPY_SIMULATION = """\
Inst libbrotli1 [1.0.9-2+b6] (1.0.9-2+deb12u1 Debian-Security:12/oldstable-security [amd64])
Inst libpcre2-8-0 [10.42-1] (10.42-1+deb12u2 Debian-Security:12/oldstable-security [amd64])
Inst libhyphen0 (2.8.8-7 Debian:12.15/oldstable [amd64])
Conf libhyphen0 (2.8.8-7 Debian:12.15/oldstable [amd64])
"""


def run_setup_functions(tmp_path: Path, lines: str, commands: str, environment: dict | None = None):
    """Source scripts/setup, point it at ``tmp_path``, run ``commands``.

    Returns (status, output, pip calls).
    """
    (tmp_path / "frameworks.txt").write_text(lines)
    (tmp_path / "constraints.txt").write_text("numpy==1.24.2\nscipy==1.10.1\n")
    python = tmp_path / "python"
    python.write_text(FAKE_PYTHON)
    python.chmod(0o755)
    script = f"""
source {ROOT}/scripts/setup
frameworks_file={tmp_path}/frameworks.txt venv_python={python}
constraints={tmp_path}/constraints.txt stamp_dir={tmp_path}
{commands}
"""
    env = {"PATH": "/usr/bin:/bin", **(environment or {})}
    child = subprocess.run(["bash", "-c", script], capture_output=True, text=True, env=env,
                           timeout=60)
    log = tmp_path / "calls.log"
    logged = log.read_text().splitlines() if log.exists() else []
    calls = [line for line in logged if " pip install " in f" {line}"]
    return child.returncode, child.stdout + child.stderr, calls


THREE = "good  pip  goodpkg\nbad  pip  brokenpkg\nlater  pip  laterpkg --no-deps\n"


def test_a_failed_install_is_reported_and_the_others_still_install(tmp_path):
    status, output, calls = run_setup_functions(tmp_path, THREE, "install_frameworks")
    assert status == 0, output
    assert "bad: pip install brokenpkg failed" in output and "not installed: bad" in output
    assert [call.split()[-1] for call in calls] == ["goodpkg", "brokenpkg", "--no-deps"]
    assert all(f"-c {tmp_path}/constraints.txt" in call for call in calls)  # the pins, every time
    assert sorted(p.name for p in tmp_path.glob(".femcheck-framework-*")) == [
        ".femcheck-framework-good", ".femcheck-framework-later"]


def test_a_second_run_installs_only_what_is_missing(tmp_path):
    _, _, first = run_setup_functions(tmp_path, THREE, "install_frameworks")
    (tmp_path / "calls.log").unlink()
    _, output, second = run_setup_functions(tmp_path, THREE, "install_frameworks")
    assert len(first) == 3 and [c.split()[-1] for c in second] == ["brokenpkg"], output


def test_changed_pins_reinstall(tmp_path):
    run_setup_functions(tmp_path, "good  pip  goodpkg\n", "install_frameworks")
    (tmp_path / "calls.log").unlink()
    _, _, calls = run_setup_functions(tmp_path, "good  pip  goodpkg\n",
                                      'echo "numpy==1.26.4" > "$constraints"; install_frameworks')
    assert len(calls) == 1


@pytest.mark.parametrize("selection,installed", [("later bogus", ["--no-deps"]), ("", [])])
def test_femcheck_frameworks_limits_the_installs(tmp_path, selection, installed):
    status, output, calls = run_setup_functions(tmp_path, THREE, "install_frameworks",
                                                {"FEMCHECK_FRAMEWORKS": selection})
    assert status == 0 and [c.split()[-1] for c in calls] == installed
    if "bogus" in selection:
        assert "FEMCHECK_FRAMEWORKS names 'bogus', which" in output
        assert "(known: good bad later)" in output


def test_an_unknown_install_method_is_named(tmp_path):
    status, output, _ = run_setup_functions(tmp_path, "odd  conda  oddpkg\n", "install_frameworks")
    assert status == 0 and "odd: unknown install method 'conda'" in output


FAKE_APT = """
apt-get() {{
    if [ "$2" != -s ]; then echo "apt-get $*" >> {log}
    elif [[ "$*" == *=* ]]; then printf '%s' "$HELD_SIMULATION"
    else printf '%s' "$SIMULATION"; fi
}}
dolfinx_dependencies() {{ printf 'libc6\\nlibpcre2-8-0\\nlibbrotli1\\n'; }}
installed_version() {{
    case $1 in libbrotli1) echo 1.0.9-2+b6 ;; libpcre2-8-0) echo 10.42-1 ;; esac
}}
installed_source() {{ case $1 in libbrotli1) echo brotli ;; libpcre2-8-0) echo pcre2 ;; esac; }}
candidate_sources() {{
    for p in "$@"; do case $p in python3-brotli) echo "$p brotli" ;; *) echo "$p $p" ;; esac; done
}}
has_version() {{ [ "$1=$2" = python3-brotli=1.0.9-2+b6 ]; }}
install_frameworks
"""


def test_an_apt_install_upgrading_a_dolfinx_dependency_is_refused(tmp_path):
    line = "sfepy  apt  --no-install-recommends python3-sfepy\n"
    status, output, _ = run_setup_functions(tmp_path, line,
                                            FAKE_APT.format(log=tmp_path / "apt.log"),
                                            {"SIMULATION": SFEPY_SIMULATION})
    assert status == 0
    assert "refusing apt-get install --no-install-recommends python3-sfepy: " \
           "it would upgrade or remove " \
           "libbrotli1 libpcre2-8-0 which python3-dolfinx depends on" in output
    assert not (tmp_path / "apt.log").exists()
    assert not (tmp_path / ".femcheck-framework-sfepy").exists()


# python3-sfepy's case: a new package from an upgraded library's source (python3-brotli,
# source brotli) wants the newer libbrotli1; pinned to the installed version it does not
SFEPY_WITH_SIBLING = SFEPY_SIMULATION + \
    "Inst python3-brotli (1.0.9-2+deb12u1 Debian-Security:12/oldstable-security [amd64])\n"


def test_an_apt_install_holds_a_sibling_of_the_upgraded_library(tmp_path):
    line = "sfepy  apt  --no-install-recommends python3-sfepy\n"
    harmless = "Inst libhyphen0 (2.8.8-7 Debian:12.15/oldstable [amd64])\n"
    status, output, _ = run_setup_functions(
        tmp_path, line, FAKE_APT.format(log=tmp_path / "apt.log"),
        {"SIMULATION": SFEPY_WITH_SIBLING, "HELD_SIMULATION": harmless})
    assert status == 0, output
    assert "holding dolfinx's libraries: installing python3-brotli=1.0.9-2+b6" in output
    assert (tmp_path / "apt.log").read_text().split() == [
        "apt-get", "install", "-y", "-q", "--no-install-recommends", "python3-sfepy",
        "python3-brotli=1.0.9-2+b6"]
    assert (tmp_path / ".femcheck-framework-sfepy").exists()


def test_an_apt_install_still_upgrading_after_the_holds_is_refused(tmp_path):
    """Negative: the pinned simulation still upgrades libpcre2-8-0 (no sibling to hold)."""
    line = "sfepy  apt  --no-install-recommends python3-sfepy\n"
    status, output, _ = run_setup_functions(
        tmp_path, line, FAKE_APT.format(log=tmp_path / "apt.log"),
        {"SIMULATION": SFEPY_WITH_SIBLING, "HELD_SIMULATION": SFEPY_SIMULATION})
    assert status == 0
    assert "refusing apt-get install --no-install-recommends python3-sfepy " \
           "python3-brotli=1.0.9-2+b6: it would upgrade or remove libbrotli1 libpcre2-8-0" in output
    assert not (tmp_path / "apt.log").exists()


def test_an_apt_install_touching_nothing_of_dolfinx_goes_ahead(tmp_path):
    harmless = "".join(line + "\n" for line in SFEPY_SIMULATION.splitlines() if "hyphen" in line)
    status, output, _ = run_setup_functions(tmp_path, "getfem  apt  python3-getfem\n",
                                            FAKE_APT.format(log=tmp_path / "apt.log"),
                                            {"SIMULATION": harmless})
    assert status == 0, output
    assert (tmp_path / "apt.log").read_text().split() == ["apt-get", "install", "-y", "-q",
                                                          "python3-getfem"]


def test_the_simulation_parser_finds_upgrades_and_removals():
    recorded = SFEPY_SIMULATION + "Remv python3-old [1.0]\n"
    script = f"source {ROOT}/scripts/setup; apt_upgrades_and_removals"
    child = subprocess.run(["bash", "-c", script],
                           input=recorded, capture_output=True, text=True, timeout=60)
    assert child.stdout.split() == ["libbrotli1", "libpcre2-8-0", "python3-old"]


def test_every_listed_framework_is_a_registered_adapter():
    lines = [line.split() for line in (ROOT / "scripts/frameworks.txt").read_text().splitlines()
             if line.split() and not line.startswith("#")]
    assert {"ngsolve", "felupe", "nutils"} <= {name for name, *_ in lines}
    for name, how, *packages in lines:
        assert name in ADAPTERS, f"scripts/frameworks.txt: {name!r} is not a registered adapter"
        assert how in ("pip", "apt") and packages, f"scripts/frameworks.txt: line of {name!r}"
