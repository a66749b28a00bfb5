"""The machine and library versions a run used, for the report's environment section."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
import sys
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parent.parent


#: (the report's name, the distribution whose metadata gives its version)
LIBRARIES = (("numpy", "numpy"), ("scipy", "scipy"), ("scikit-fem", "scikit-fem"),
             ("pyamg", "pyamg"), ("meshio", "meshio"), ("pandas", "pandas"),
             ("matplotlib", "matplotlib"), ("dolfinx", "fenics-dolfinx"),
             ("petsc4py", "petsc4py"))


def library_versions() -> dict[str, str]:
    """Versions of the libraries femcheck and its frameworks rest on, from their installed
    metadata: nothing is imported (importing them took 1.4 s of CPU beside the solves).
    Each Solution records the versions its framework reports itself (PETSc's among them)."""
    versions = {}
    for name, distribution in LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(distribution)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def git_commit() -> str:
    """The repository's commit, with ``+changes`` when the work tree differs from it;
    "unknown" outside a git checkout (an installed copy)."""
    try:
        commit = subprocess.run(["git", "-C", str(REPOSITORY), "rev-parse", "--short=12", "HEAD"],
                                capture_output=True, text=True, timeout=10, check=True)
        changed = subprocess.run(["git", "-C", str(REPOSITORY), "status", "--porcelain",
                                  "--untracked-files=no"], capture_output=True, text=True,
                                 timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit.stdout.strip() + ("+changes" if changed.stdout.strip() else "")


def femcheck_version() -> str:
    """``femcheck <version> (commit <hash>)``: what ``--version`` says and a report records."""
    from femcheck import __version__

    return f"femcheck {__version__} (commit {git_commit()})"


def machine() -> dict[str, str]:
    """What machine ran the suite."""
    memory = ""
    try:
        with open("/proc/meminfo") as meminfo:
            kib = int(meminfo.readline().split()[1])
        memory = f"{kib / 2**20:.1f} GiB"
    except OSError:
        pass
    os_release = ""
    try:
        with open("/etc/os-release") as release:
            fields = dict(line.rstrip().split("=", 1) for line in release if "=" in line)
        os_release = fields.get("PRETTY_NAME", "").strip('"')
    except OSError:
        pass
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "os": os_release,
        "processor": platform.machine(),
        "cores": str(os.cpu_count()),
        "memory": memory,
    }
