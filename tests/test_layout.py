"""The upper floors' layout: module names that do not collide, no module importing the
command line, and no import cycle through the studies, their renderer or the matrices.

The import graph is read from the source (every ``import`` statement, also those inside
functions: a lazy import still ties two files), so it needs nothing imported.
"""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("femcheck", "adapters", "cases", "reference")
#: the modules whose imports this part of the layering owns (issue 10's upper floors)
UPPER = ("femcheck.work_precision", "femcheck.stress", "femcheck.dynamics_crosscheck",
         "femcheck.rendering", "femcheck.usage", "femcheck.measures", "contracts.dynamic_system",
         "adapters.matrices", "adapters.node_major", "adapters.fenicsx.dynamic_matrices")


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(path): path for package in PACKAGES
            for path in sorted((ROOT / package).rglob("*.py"))}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules ``path`` imports (absolute or relative, at any depth)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            # "from a.b import c" names module a.b.c if it exists, else a.b
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    """module -> the project modules it imports."""
    modules = project_modules()
    return {name: imports_of(name, path, set(modules)) for name, path in modules.items()}


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (each holds a cycle)."""
    names = sorted(graph)
    index = {name: k for k, name in enumerate(names)}
    rows = [index[a] for a in names for b in graph[a]]
    columns = [index[b] for a in names for b in graph[a]]
    adjacency = sp.csr_matrix((np.ones(len(rows)), (rows, columns)), shape=(len(names),) * 2)
    _, labels = connected_components(adjacency, directed=True, connection="strong")
    groups = [[names[k] for k in np.flatnonzero(labels == label)] for label in np.unique(labels)]
    return [group for group in groups if len(group) > 1]


def _upper(name: str) -> bool:
    return any(name == prefix or name.startswith(prefix + ".") for prefix in UPPER)


def test_the_graph_reader_sees_known_edges(graph):
    """Guards the reader itself: edges that certainly exist must be found."""
    assert "femcheck.check_records" in graph["femcheck.runner"]
    assert "femcheck.stress.studies" in graph["femcheck.stress"]  # a relative import
    assert "femcheck.roundoff" in graph["femcheck.verdict"]  # a lazy import
    assert "femcheck.oracle" in graph["femcheck.verdict"]


def test_the_runner_and_the_verdict_are_in_no_cycle(graph):
    """verdict used to import ORACLE from runner, runner counts_as_failure from verdict."""
    assert "femcheck.verdict" not in graph["femcheck.runner"]
    in_cycles = {name for group in import_cycles(graph) for name in group}
    assert not in_cycles & {"femcheck.runner", "femcheck.verdict", "femcheck.run_report"}


def test_no_module_imports_the_command_line(graph):
    """Subcommands take UsageError and the exit codes from femcheck.usage: a module importing
    femcheck.cli (which loads the subcommands) makes a cycle. Only ``python -m femcheck`` may."""
    assert sorted(name for name, targets in graph.items() if "femcheck.cli" in targets) == [
        "femcheck.__main__"]


def test_no_import_cycle_passes_through_the_upper_floors(graph):
    assert [group for group in import_cycles(graph) if any(map(_upper, group))] == []


def test_module_names_in_femcheck_do_not_collide():
    """Two modules of one name (scaling, conditioning, dynamics twice) read as one idea."""
    names = Counter(path.stem for path in (ROOT / "femcheck").rglob("*.py")
                    if path.name != "__init__.py")
    assert [name for name, count in names.items() if count > 1] == []
