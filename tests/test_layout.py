"""The project's layering, read from the source: the ground floor ``contracts`` imports nothing
else of the project; ``reference``, ``cases`` and ``adapters`` stand on it alone; no import
cycle between files or between packages; and the upper floors' names and edges.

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
PACKAGES = ("contracts", "reference", "cases", "adapters", "femcheck")
#: the floors below the harness: what each may import (itself and the ground floor only)
MAY_IMPORT = {"contracts": {"contracts"},
              "reference": {"contracts", "reference"},
              "cases": {"contracts", "cases"},
              "adapters": {"contracts", "adapters"}}
#: the one exception: the reference adapter is the oracle behind the Adapter interface, so it
#: wraps reference.solve (and the oracle's matrices and frequencies) by design
WRAPS_THE_ORACLE = ("adapters.reference_adapter", "reference")
#: the modules whose imports this part of the layering owns (issue 10's upper floors)
UPPER = ("femcheck.work_precision", "femcheck.stress", "femcheck.dynamics_crosscheck",
         "femcheck.rendering", "femcheck.usage", "femcheck.measures", "contracts.dynamic_system",
         "adapters.matrices", "adapters.node_major", "adapters.fenicsx.dynamic_matrices")
#: the package-level units: the top-level packages, femcheck's subpackages apart from it,
#: and its entry points from Python (api, which runs the harness and the dynamics
#: cross-check, and the pytest plugin on top of it: nothing in femcheck imports either)
SUBPACKAGES = ("femcheck.work_precision", "femcheck.stress", "femcheck.dynamics_crosscheck",
               "femcheck.api", "femcheck.pytest_plugin")


def floor_name(target: str) -> str:
    """``femcheck.cases.registry`` is the floor module ``cases.registry`` (the floors are
    installed under femcheck's namespace but are folders of their own)."""
    head, _, rest = target.removeprefix("femcheck.").partition(".")
    if target.startswith("femcheck.") and head in MAY_IMPORT:
        return ".".join(filter(None, [head, rest]))
    return target


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(path): path for package in PACKAGES
            for path in sorted((ROOT / package).rglob("*.py"))}


def import_lines(name: str, path: Path, known: set[str]) -> dict[str, int]:
    """The project modules ``path`` imports (absolute or relative, at any depth), each with
    the line of its first import."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: dict[str, int] = {}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [floor_name(alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # "from a import b" imports module a.b if there is one, else the name b of a
            targets = [floor_name(f"{base}.{alias.name}") if floor_name(f"{base}.{alias.name}")
                       in known else floor_name(base) for alias in node.names]
        else:
            continue
        for target in targets:
            # "from a.b import c" names module a.b.c if it exists, else a.b
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found[target] = min(found.get(target, node.lineno), node.lineno)
    return found


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules ``path`` imports."""
    return set(import_lines(name, path, known))


@pytest.fixture(scope="module")
def lines() -> dict[str, dict[str, int]]:
    """module -> {imported project module: line of the import}."""
    modules = project_modules()
    return {name: import_lines(name, path, set(modules)) for name, path in modules.items()}


@pytest.fixture(scope="module")
def graph(lines) -> dict[str, set[str]]:
    """module -> the project modules it imports."""
    return {name: set(targets) for name, targets in lines.items()}


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (each holds a cycle)."""
    names = sorted(set(graph).union(*graph.values()))
    index = {name: k for k, name in enumerate(names)}
    rows = [index[a] for a in graph for b in graph[a]]
    columns = [index[b] for a in graph for b in graph[a]]
    adjacency = sp.csr_matrix((np.ones(len(rows)), (rows, columns)), shape=(len(names),) * 2)
    _, labels = connected_components(adjacency, directed=True, connection="strong")
    groups = [[names[k] for k in np.flatnonzero(labels == label)] for label in np.unique(labels)]
    return [group for group in groups if len(group) > 1]


def where(lines: dict[str, dict[str, int]], importer: str, imported: str) -> str:
    """"path:line imports module", the import as a reader finds it."""
    path = project_modules()[importer].relative_to(ROOT)
    return f"{path}:{lines[importer][imported]} imports {imported}"


def top_package(name: str) -> str:
    return name.partition(".")[0]


def package_unit(name: str) -> str:
    """The package a module belongs to for the package-level graph."""
    return next((unit for unit in SUBPACKAGES if name == unit or name.startswith(unit + ".")),
                top_package(name))


def package_graph(lines: dict[str, dict[str, int]]) -> dict[str, dict[str, list[str]]]:
    """unit -> {imported unit: the file imports that make the edge}."""
    units: dict[str, dict[str, list[str]]] = {}
    for importer, targets in lines.items():
        edges = units.setdefault(package_unit(importer), {})
        for imported in targets:
            if package_unit(imported) != package_unit(importer):
                edges.setdefault(package_unit(imported), []).append(
                    where(lines, importer, imported))
    return units


def layering_violations(lines: dict[str, dict[str, int]]) -> list[str]:
    """The imports by which a floor below the harness reaches beyond what it may import."""
    return [where(lines, importer, imported)
            for importer, targets in sorted(lines.items())
            if top_package(importer) in MAY_IMPORT
            for imported in sorted(targets)
            if top_package(imported) not in MAY_IMPORT[top_package(importer)]
            and (importer, top_package(imported)) != WRAPS_THE_ORACLE]


def _upper(name: str) -> bool:
    return any(name == prefix or name.startswith(prefix + ".") for prefix in UPPER)


def test_the_graph_reader_sees_known_edges(graph):
    """Guards the reader itself: edges that certainly exist must be found."""
    assert "femcheck.check_records" in graph["femcheck.runner"]
    assert "femcheck.stress.studies" in graph["femcheck.stress"]  # a relative import
    assert "femcheck.roundoff" in graph["femcheck.verdict"]  # a lazy import
    assert "femcheck.oracle" in graph["femcheck.verdict"]
    # "from reference import simplex" imports the submodule, not the package's __init__
    assert "reference.simplex" in graph["reference.assembly"]
    assert "reference" not in graph["reference.assembly"]


def test_the_graph_reader_gives_the_line_of_an_import(lines):
    """A failure message must point at the import: its line must hold it."""
    path = ROOT / "femcheck" / "verdict.py"
    line = path.read_text().splitlines()[lines["femcheck.verdict"]["femcheck.oracle"] - 1]
    assert "oracle" in line, line


def test_contracts_imports_nothing_else_of_the_project(lines):
    """The ground floor: everything else stands on it, so it may stand on nothing."""
    found = [where(lines, importer, imported) for importer, targets in sorted(lines.items())
             if top_package(importer) == "contracts"
             for imported in sorted(targets) if top_package(imported) != "contracts"]
    assert found == [], "contracts imports the floors above it:\n" + "\n".join(found)


def test_reference_cases_and_adapters_import_only_contracts(lines):
    """reference, cases and adapters import only contracts and themselves (adapters never
    cases or femcheck, reference never adapters, cases or femcheck); the one exception is
    WRAPS_THE_ORACLE."""
    found = layering_violations(lines)
    assert found == [], "a floor imports beyond contracts:\n" + "\n".join(found)


def test_the_layering_check_names_a_violation_and_allows_only_the_oracle_adapter():
    """Guards the check above with planted imports (the line numbers are made up)."""
    planted = {"reference.solve": {"femcheck.compare": 3, "contracts.problem": 4},
               "adapters.skfem_adapter": {"reference.solve": 5, "cases.registry": 6},
               "adapters.reference_adapter": {"reference.solve": 7, "femcheck.compare": 8},
               "femcheck.compare": {"reference.solve": 9}}
    assert layering_violations(planted) == [
        "adapters/reference_adapter.py:8 imports femcheck.compare",
        "adapters/skfem_adapter.py:6 imports cases.registry",
        "adapters/skfem_adapter.py:5 imports reference.solve",
        "reference/solve.py:3 imports femcheck.compare"]


def _cycle_edges(lines: dict[str, dict[str, int]], group: list[str]) -> list[str]:
    return [where(lines, importer, imported) for importer in group
            for imported in sorted(lines[importer]) if imported in group]


def test_no_import_cycle_between_files(lines, graph):
    """Each group below imports itself round in a circle: cut one of the listed imports."""
    cycles = [_cycle_edges(lines, group) for group in import_cycles(graph)]
    assert cycles == [], "import cycles between files:\n" + "\n\n".join(
        "\n".join(edges) for edges in cycles)


def test_no_import_cycle_between_packages(lines):
    """contracts, reference, cases, adapters, femcheck and femcheck's subpackages form floors:
    one package importing another that imports it back has no floor order."""
    units = package_graph(lines)
    cycles = import_cycles({unit: set(edges) for unit, edges in units.items()})
    found = ["\n".join(f"{a} -> {b}: {units[a][b][0]}" for a in group for b in sorted(units[a])
                       if b in group) for group in cycles]
    assert found == [], "import cycles between packages:\n" + "\n\n".join(found)


def test_the_cycle_finder_finds_a_planted_cycle():
    planted = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(planted) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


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
