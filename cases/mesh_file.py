"""Cases loaded from a mesh file (via meshio) and a small description file.

``load_case(path)`` reads a description (TOML if it ends in .toml, JSON otherwise) and the
mesh it names, and returns the Problem (validated, like every case). The same Problem is
``cases.build("mesh_file", 0, path=<absolute path of the description>)``.

Description format (TOML shown; JSON has the same keys)::

    mesh = "beam.msh"        # any format meshio reads (.msh, .vtu, .xdmf, ...); a relative
                             # path is relative to the description file
    E = 210e9                # Young's modulus
    nu = 0.3                 # Poisson's ratio
    plane = "stress"         # 2D only: "strain" or "stress" (required in 2D)
    thickness = 1.0          # 2D only (default 1)
    body_force = [0.0, -9.81]         # optional constant body force (force per volume)
    tag_field = "gmsh:physical"       # optional: integer cell data naming facet groups
    boundary_tags = {left = 1}        # optional: group name -> tag in tag_field

    [[dirichlet]]            # any number
    boundary = "left"        # a boundary group
    components = [0, 1]      # 0 = x, 1 = y, 2 = z
    value = [0.0, 0.0]       # optional constant prescribed value per listed component

    [[tractions]]            # any number
    boundary = "right"
    value = [0.0, -1e3]      # constant traction vector

    [probes.tip_uy]          # optional named probes: the node at (or nearest within
    point = [10.0, 0.5]      #   1e-9 × mesh size to) point, or node = <index> (0-based,
    component = 1            #   in the file's node list as meshio reads it); default 0

The domain is made of the file's tetrahedra (3D) or, if it has none, its triangles (2D;
a third coordinate must then be constant and is dropped). Boundary groups are the facet
cells (lines in 2D, triangles in 3D) named by, in this order: gmsh physical groups
(``field_data`` names and the ``gmsh:physical`` cell data), meshio ``cell_sets`` of facet
cells, and ``boundary_tags`` of the integer ``tag_field``. A group named "boundary" (all
boundary facets) is added when the description refers to it and the file has none.
Nodes used by no domain cell (gmsh geometry points) are dropped and the rest renumbered;
cells are reordered to positive orientation, since node-order conventions differ between
mesh generators (a folded mesh is then rejected by the validator's tangle check).

Every key is declared below (``TOP_KEYS``, ``DIRICHLET_KEYS``, ``TRACTION_KEYS``,
``PROBE_KEYS``: what it must be, required or not), and the checks that need the mesh
(lengths per dimension, components, group names, probe nodes) follow it. Any fault in the
description, its syntax or the mesh file raises ``CaseFileError`` naming the file, the
key with its path (``dirichlet[1].boundary``, ``probes.tip.component``), what was
expected and what was found.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import meshio
import numpy as np

from cases.meshes import node_at, orient
from cases.registry import CaseError, build, case, is_number
from contracts.geometry import boundary_facets
from contracts.problem import BodyForce, Dirichlet, Material, Mesh, Probe, Problem, Traction

DOMAIN = {3: "tetra", 2: "triangle"}
FACET = {3: "triangle", 2: "line"}


class CaseFileError(CaseError):
    """A case description (or its mesh file) that cannot be loaded. ``path`` is the file,
    ``key`` the key path at fault ("" for the file as a whole)."""

    def __init__(self, path: Path, key: str, message: str):
        super().__init__(f"{path}: {key + ': ' if key else ''}{message}")
        self.path, self.key = path, key


# --------------------------------------------------------------------------------------
# The declared schema


@dataclass(frozen=True)
class Key:
    """One key of a description table: what its value must be (words for the message and
    the test) and whether it must be given."""

    expected: str
    test: Callable[[Any], bool]
    required: bool = False


def _finite(value: Any) -> bool:
    return is_number(value) and math.isfinite(value)


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _list_of(test: Callable[[Any], bool]) -> Callable[[Any], bool]:
    return lambda value: isinstance(value, list) and all(test(item) for item in value)


def _name(value: Any) -> bool:
    return isinstance(value, str) and value != ""


TOP_KEYS = {
    "mesh": Key("a mesh file name (string)", _name, required=True),
    "E": Key("Young's modulus, a number > 0", lambda v: _finite(v) and v > 0, required=True),
    "nu": Key("Poisson's ratio, a number in (-1, 0.5)",
              lambda v: _finite(v) and -1 < v < 0.5, required=True),
    "plane": Key('"strain" or "stress"', lambda v: v in ("strain", "stress")),
    "thickness": Key("a number > 0", lambda v: _finite(v) and v > 0),
    "body_force": Key("a list of numbers", _list_of(_finite)),
    "tag_field": Key("the name of integer cell data (string)", _name),
    "boundary_tags": Key("a table of group name = integer tag",
                         lambda v: isinstance(v, dict) and all(map(_integer, v.values()))),
    "dirichlet": Key("an array of tables ([[dirichlet]] entries)", _list_of(lambda v: True)),
    "tractions": Key("an array of tables ([[tractions]] entries)", _list_of(lambda v: True)),
    "probes": Key("a table of named probes ([probes.<name>] tables)",
                  lambda v: isinstance(v, dict)),
}
DIRICHLET_KEYS = {
    "boundary": Key("the name of a boundary group (string)", _name, required=True),
    "components": Key("a list of component indices (integers, 0 = x, 1 = y, 2 = z)",
                      lambda v: _list_of(_integer)(v) and len(v) > 0),
    "value": Key("a list of numbers, one per component", _list_of(_finite)),
}
TRACTION_KEYS = {
    "boundary": Key("the name of a boundary group (string)", _name, required=True),
    "value": Key("the traction vector, a list of numbers", _list_of(_finite), required=True),
}
PROBE_KEYS = {
    "node": Key("a node index (integer ≥ 0)", lambda v: _integer(v) and v >= 0),
    "point": Key("coordinates, a list of numbers", _list_of(_finite)),
    "component": Key("a component index (integer, 0 = x, 1 = y, 2 = z)", _integer),
}
# Keys a user may reasonably try that the format does not have, with what to write instead.
NOT_SUPPORTED = {
    "pressure": "a normal pressure is not supported yet: give the traction vector as value",
    "values": "the key is value (singular)",
}


def _found(value: Any) -> str:
    """The value and its TOML/JSON kind, for messages."""
    kinds = {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
             list: "an array", dict: "a table", type(None): "null"}
    kind = kinds.get(type(value), type(value).__name__)
    text = repr(value)
    return f"{text if len(text) <= 60 else text[:57] + '...'} ({kind})"


def check_table(table: Any, keys: dict[str, Key], path: Path, where: str, what: str) -> dict:
    """``table`` checked against ``keys``: a dict with no unknown key, every required key
    and every value passing its test; else CaseFileError at ``where`` (a key path)."""
    if not isinstance(table, dict):
        raise CaseFileError(path, where, f"expected {what}; got {_found(table)}")
    for key in table:
        if key not in keys:
            hint = f" ({NOT_SUPPORTED[key]})" if key in NOT_SUPPORTED else ""
            raise CaseFileError(path, _join(where, key), f"unknown key{hint}; {what} has the "
                                f"keys {sorted(keys)}")
    for key, declared in keys.items():
        if key not in table:
            if declared.required:
                raise CaseFileError(path, _join(where, key),
                                    f"missing; expected {declared.expected}")
        elif not declared.test(table[key]):
            raise CaseFileError(path, _join(where, key),
                                f"expected {declared.expected}; got {_found(table[key])}")
    return table


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def read_description(path: Path) -> dict:
    """The description as a dict, checked against the declared schema (no mesh yet)."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise CaseFileError(path, "", f"cannot read the description: {error}") from None
    try:
        description = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CaseFileError(path, "", f"not valid TOML: {error}") from None
    except json.JSONDecodeError as error:
        raise CaseFileError(path, "", f"not valid JSON: {error.msg} at line {error.lineno}, "
                            f"column {error.colno}") from None
    check_table(description, TOP_KEYS, path, "", "a case description (a table)")
    for key, keys, what in (("dirichlet", DIRICHLET_KEYS, "a [[dirichlet]] entry"),
                            ("tractions", TRACTION_KEYS, "a [[tractions]] entry")):
        for k, item in enumerate(description.get(key, [])):
            check_table(item, keys, path, f"{key}[{k}]", what)
    for name, item in description.get("probes", {}).items():
        check_table(item, PROBE_KEYS, path, f"probes.{name}", "a [probes.<name>] table")
    return description


# --------------------------------------------------------------------------------------
# The mesh


def _cells_of_type(mesh: meshio.Mesh, cell_type: str) -> tuple[np.ndarray, list[int]]:
    """All cells of one type (concatenated over blocks) and the indices of those blocks."""
    blocks = [i for i, block in enumerate(mesh.cells) if block.type == cell_type]
    if not blocks:
        return np.zeros((0, 0), dtype=np.int64), []
    return np.concatenate([mesh.cells[i].data for i in blocks]).astype(np.int64), blocks


def _tagged_groups(mesh: meshio.Mesh, dim: int, description: dict, blocks: list[int],
                   facets: np.ndarray, path: Path) -> dict[str, np.ndarray]:
    """Facet groups named by gmsh physical names and ``boundary_tags`` of ``tag_field``."""
    tag_field = description.get("tag_field", "gmsh:physical")
    if tag_field not in mesh.cell_data:
        if "tag_field" in description or "boundary_tags" in description:
            key = "tag_field" if "tag_field" in description else "boundary_tags"
            raise CaseFileError(path, key, f"the mesh has no cell data {tag_field!r} to take "
                                f"tags from; its cell data: {sorted(mesh.cell_data)}")
        return {}
    tags = np.concatenate([np.asarray(mesh.cell_data[tag_field][i]).ravel() for i in blocks])
    named = {name: int(value[0]) for name, value in mesh.field_data.items()
             if len(value) > 1 and int(value[1]) == dim - 1}
    for name, tag in description.get("boundary_tags", {}).items():
        if not np.any(tags == tag):
            raise CaseFileError(path, f"boundary_tags.{name}", f"no {FACET[dim]} of the mesh "
                                f"has tag {tag} in {tag_field!r}; its tags: "
                                f"{sorted(set(tags.tolist()))}")
        named[name] = tag
    return {name: facets[tags == tag] for name, tag in named.items()}


def _facet_groups(mesh: meshio.Mesh, dim: int, description: dict,
                  path: Path) -> dict[str, np.ndarray]:
    """Named facet groups (in the file's node numbering) from tags, sets or a tag map."""
    facets, blocks = _cells_of_type(mesh, FACET[dim])
    if not blocks:
        if "boundary_tags" in description:
            raise CaseFileError(path, "boundary_tags", f"the mesh has no {FACET[dim]} cells "
                                "to tag")
        return {}
    groups = _tagged_groups(mesh, dim, description, blocks, facets, path)
    offsets = np.cumsum([0] + [len(mesh.cells[i].data) for i in blocks])
    for name, per_block in mesh.cell_sets.items():
        chosen = [np.asarray(per_block[i]) + offsets[n] for n, i in enumerate(blocks)
                  if i < len(per_block) and per_block[i] is not None and len(per_block[i])]
        if chosen:
            groups.setdefault(name, facets[np.concatenate(chosen)])
    return groups


def _referenced_groups(description: dict) -> set[str]:
    return {item["boundary"] for key in ("dirichlet", "tractions")
            for item in description.get(key, [])}


def read_mesh(path: Path, key_path: Path) -> meshio.Mesh:
    """meshio's reading of ``path``; any failure names the file and meshio's message."""
    if not path.is_file():
        raise CaseFileError(key_path, "mesh", f"no mesh file {str(path)!r}")
    said = io.StringIO()
    try:
        # meshio prints why it gave up and then calls sys.exit when no reader of the
        # suffix's candidates works: capture the words, turn the exit into our error.
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            return meshio.read(path)
    except (Exception, SystemExit) as error:  # any reader failure: an unreadable file
        reason = " ".join(said.getvalue().split()) or f"{type(error).__name__}: {error}"
        raise CaseFileError(key_path, "mesh", f"meshio cannot read {str(path)!r}: "
                            f"{reason}") from None


def mesh_from_file(path: Path, description: dict,
                   description_path: Path | None = None) -> tuple[Mesh, np.ndarray]:
    """The P1 simplex mesh and its named facet groups read from ``path``, and the map from
    the file's node numbers to the mesh's (-1 for dropped nodes)."""
    where = description_path or path
    raw = read_mesh(path, where)
    dim = next((d for d in (3, 2) if _cells_of_type(raw, DOMAIN[d])[1]), None)
    if dim is None:
        raise CaseFileError(where, "mesh", f"no tetrahedra or triangles in {str(path)!r} "
                            f"(cell types: {sorted({block.type for block in raw.cells})})")
    cells, _ = _cells_of_type(raw, DOMAIN[dim])
    points = np.asarray(raw.points, dtype=float)
    if points.shape[1] > dim:
        extra = points[:, dim:]
        if np.ptp(extra, axis=0).max() > 1e-12 * max(np.ptp(points[:, :dim]), 1.0):
            raise CaseFileError(where, "mesh", f"a triangle mesh must be planar in z; z "
                                f"ranges over [{extra.min()}, {extra.max()}]")
        points = points[:, :dim]
    groups = _facet_groups(raw, dim, description, where)
    # Keep only nodes used by the domain cells, renumbered in their original order.
    used = np.unique(cells)
    renumber = np.full(len(points), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    points, cells = points[used], renumber[cells]
    for name, facets in groups.items():
        if np.any(renumber[facets] < 0):
            raise CaseFileError(where, "mesh", f"boundary group {name!r} has facets on nodes "
                                f"that no {DOMAIN[dim]} uses")
        groups[name] = renumber[facets]
    cells = orient(points, cells)
    if "boundary" in _referenced_groups(description) and "boundary" not in groups:
        groups["boundary"] = boundary_facets(cells, len(points))
    return Mesh(points=points, cells=cells, boundaries=groups, diagonal=None), renumber


# --------------------------------------------------------------------------------------
# What needs the mesh: lengths per dimension, components, groups, probe nodes


def _vector(value: list, dim: int, path: Path, where: str) -> np.ndarray:
    if len(value) != dim:
        raise CaseFileError(path, where, f"expected {dim} numbers (the mesh is {dim}D); got "
                            f"{_found(value)}")
    return np.asarray(value, dtype=float)


def _group(item: dict, mesh: Mesh, path: Path, where: str) -> str:
    name = item["boundary"]
    if name not in mesh.boundaries:
        raise CaseFileError(path, f"{where}.boundary", f"the mesh has no boundary group "
                            f"{name!r}; its groups are {sorted(mesh.boundaries)} (and "
                            "'boundary', all boundary facets)")
    return name


def _dirichlet(item: dict, mesh: Mesh, path: Path, k: int) -> Dirichlet:
    where, dim = f"dirichlet[{k}]", mesh.dim
    boundary = _group(item, mesh, path, where)
    components = tuple(item.get("components", range(dim)))
    if any(not 0 <= c < dim for c in components) or len(set(components)) != len(components):
        raise CaseFileError(path, f"{where}.components", f"expected distinct component "
                            f"indices in 0..{dim - 1} (the mesh is {dim}D); got "
                            f"{_found(list(components))}")
    if "value" not in item:
        return Dirichlet(boundary, components)
    if len(item["value"]) != len(components):
        raise CaseFileError(path, f"{where}.value", f"expected one number per component "
                            f"{list(components)}; got {_found(item['value'])}")
    values = np.zeros((mesh.n_nodes, dim))
    values[:, list(components)] = np.asarray(item["value"], dtype=float)
    return Dirichlet(boundary, components, values)


def _traction(item: dict, mesh: Mesh, path: Path, k: int) -> Traction:
    where = f"tractions[{k}]"
    return Traction(_group(item, mesh, path, where),
                    _vector(item["value"], mesh.dim, path, f"{where}.value"))


def _probe(name: str, item: dict, mesh: Mesh, renumber: np.ndarray, path: Path) -> Probe:
    where = f"probes.{name}"
    if ("node" in item) == ("point" in item):
        raise CaseFileError(path, where, "expected exactly one of node or point; got "
                            f"{sorted(set(item) & {'node', 'point'}) or 'neither'}")
    if "node" in item:
        node = item["node"]
        if node >= len(renumber) or renumber[node] < 0:
            raise CaseFileError(path, f"{where}.node", f"expected the index of a node of a "
                                f"{DOMAIN[mesh.dim]} (the file has nodes 0..{len(renumber) - 1}); "
                                f"got {_found(node)}")
        node = int(renumber[node])
    else:
        point = _vector(item["point"], mesh.dim, path, f"{where}.point")
        try:
            node = node_at(mesh.points, point)
        except ValueError as error:
            raise CaseFileError(path, f"{where}.point", str(error)) from None
    component = item.get("component", 0)
    if not 0 <= component < mesh.dim:
        raise CaseFileError(path, f"{where}.component", f"expected a component index in "
                            f"0..{mesh.dim - 1} (the mesh is {mesh.dim}D); got {_found(component)}")
    return Probe(node, component)


def _material(description: dict, dim: int, path: Path) -> Material:
    if dim == 2 and "plane" not in description:
        raise CaseFileError(path, "plane", 'missing; a 2D mesh needs plane = "strain" or '
                            '"stress"')
    for key in ("plane", "thickness"):
        if dim == 3 and key in description:
            raise CaseFileError(path, key, f"only for 2D meshes; this mesh is 3D (remove "
                                f"{key})")
    return Material(E=description["E"], nu=description["nu"], plane=description.get("plane"),
                    thickness=description.get("thickness", 1.0))


@case("mesh_file", dims=0, levels=(), has_exact=False,
      description="a mesh file (via meshio) with a TOML/JSON description of the problem")
def mesh_file(level: int, *, path: str) -> Problem:
    """The case described by the description file at ``path`` (level 0 only)."""
    if level != 0:
        raise CaseError(f"case 'mesh_file': level = {level} but a mesh file has only level 0")
    path = Path(path)
    description = read_description(path)
    mesh, renumber = mesh_from_file(path.parent / description["mesh"], description, path)
    dim = mesh.dim
    body = description.get("body_force")
    return Problem(
        name="mesh_file", level=0, mesh=mesh, material=_material(description, dim, path),
        dirichlet=tuple(_dirichlet(item, mesh, path, k)
                        for k, item in enumerate(description.get("dirichlet", []))),
        tractions=tuple(_traction(item, mesh, path, k)
                        for k, item in enumerate(description.get("tractions", []))),
        body_forces=((BodyForce(_vector(body, dim, path, "body_force")),)
                     if body is not None else ()),
        probes={name: _probe(name, item, mesh, renumber, path)
                for name, item in description.get("probes", {}).items()},
        description=f"{description['mesh']}: {mesh.n_cells} {DOMAIN[dim]} cells, groups "
                    f"{sorted(mesh.boundaries)}",
    )


def load_case(path: str | Path) -> Problem:
    """The validated Problem described by the TOML/JSON file at ``path``."""
    return build("mesh_file", 0, path=str(Path(path).resolve()))
