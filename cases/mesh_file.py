"""Cases loaded from a mesh file (via meshio) and a small description file.

``load_case(path, level)`` reads a description (TOML if it ends in .toml, JSON otherwise)
and the mesh it names for that level, and returns the Problem (validated, like every
case). The same Problem is ``cases.build("mesh_file", level, path=<absolute path>)``.

Every key of the description (a mesh or a family of meshes as levels, loads and
prescribed values by expression, pressures, an exact solution, probes and their published
values) is documented in docs/case-files.md; the values become nodal fields in
``cases.case_fields``.

The domain is made of the file's tetrahedra (3D) or, if it has none, its triangles (2D;
a third coordinate must then be constant and is dropped). Boundary groups are the facet
cells (lines in 2D, triangles in 3D) named by, in this order: gmsh physical groups
(``field_data`` names and the ``gmsh:physical`` cell data), meshio ``cell_sets`` of facet
cells, and ``boundary_tags`` of the integer ``tag_field``. A group named "boundary" (all
boundary facets) is added when the description refers to it and the file has none.
Nodes used by no domain cell (gmsh geometry points) are dropped and the rest renumbered;
cells are reordered to positive orientation, since node-order conventions differ between
mesh generators (a folded mesh is then rejected by the validator's tangle check).

A ``[dynamics]`` table (``DYNAMICS_KEYS``) makes it a dynamics case as well
(``cases.case_dynamics``): its loads and prescribed values may then use time ``t``, and the
builder evaluates them at a given ``time``; without one, ``t`` is an error naming the key.

Every key is declared below (``TOP_KEYS``, ``DIRICHLET_KEYS``, ``TRACTION_KEYS``,
``PROBE_KEYS``, ``EXACT_KEYS``, ``PUBLISHED_KEYS``, ``DYNAMICS_KEYS``: what it must be,
required or not), and
the checks that need the mesh (lengths per dimension, components, group names, probe
nodes) follow it. Any fault in the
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

from femcheck.cases.case_fields import (
    FieldError,
    exact_solution,
    expression,
    pressure_traction,
    vector_field,
)
from femcheck.cases.expressions import CONSTANTS, COORDINATES, FUNCTIONS, TIME
from femcheck.cases.meshes import node_at, orient
from femcheck.cases.registry import CaseError, build, case, is_number
from femcheck.contracts.geometry import boundary_facets
from femcheck.contracts.point_location import PointOutsideMesh, locate_point
from femcheck.contracts.problem import (
    TENSOR_COMPONENTS,
    BodyForce,
    Dirichlet,
    Material,
    Mesh,
    Probe,
    Problem,
    Traction,
)
from femcheck.contracts.reference_values import (
    AT_EXTRAPOLATED,
    AT_FINEST,
    DEFAULT_ORDER_BAND,
    ExpectedOrder,
    ReferenceValue,
)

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


def _number_or_expression(value: Any) -> bool:
    return _finite(value) or (isinstance(value, str) and value.strip() != "")


def _levels(value: Any) -> bool:
    return (_list_of(lambda v: _integer(v) and v >= 0)(value) and len(value) > 0
            and len(set(value)) == len(value))


def _at(value: Any) -> bool:
    return (_integer(value) and value >= 0) or value in (AT_FINEST, AT_EXTRAPOLATED)


def _non_negative(value: Any) -> bool:
    return _finite(value) and value >= 0


# the keys that state a published reference value (on a probe, or on the strain energy)
PUBLISHED_KEYS = {
    "expected": Key("the published value (a number, or an expression of constants)",
                    _number_or_expression),
    "rtol": Key("a relative tolerance (a number ≥ 0)", _non_negative),
    "atol": Key("an absolute tolerance (a number ≥ 0)", _non_negative),
    "source": Key("where the value is published (a string)", _name),
    "at": Key(f'a level (integer ≥ 0), "{AT_FINEST}" or "{AT_EXTRAPOLATED}"', _at),
}


TOP_KEYS = {
    "mesh": Key("a mesh file name (string), or a pattern with {level}", _name),
    "meshes": Key("a list of mesh file names, one per level (coarsest first)",
                  lambda v: _list_of(_name)(v) and len(v) > 0),
    "levels": Key("a list of distinct levels (integers ≥ 0) for the {level} pattern", _levels),
    "constants": Key("a table of name = number, for expressions",
                     lambda v: isinstance(v, dict) and all(map(_finite, v.values()))),
    "E": Key("Young's modulus, a number > 0", lambda v: _finite(v) and v > 0, required=True),
    "nu": Key("Poisson's ratio, a number in (-1, 0.5)",
              lambda v: _finite(v) and -1 < v < 0.5, required=True),
    "plane": Key('"strain" or "stress"', lambda v: v in ("strain", "stress")),
    "thickness": Key("a number > 0", lambda v: _finite(v) and v > 0),
    "body_force": Key("a list of numbers or expressions", _list_of(_number_or_expression)),
    "tag_field": Key("the name of integer cell data (string)", _name),
    "boundary_tags": Key("a table of group name = integer tag",
                         lambda v: isinstance(v, dict) and all(map(_integer, v.values()))),
    "dirichlet": Key("an array of tables ([[dirichlet]] entries)", _list_of(lambda v: True)),
    "tractions": Key("an array of tables ([[tractions]] entries)", _list_of(lambda v: True)),
    "probes": Key("a table of named probes ([probes.<name>] tables)",
                  lambda v: isinstance(v, dict)),
    "exact": Key("a table with the exact displacement ([exact])", lambda v: isinstance(v, dict)),
    "strain_energy": Key("a table with a published strain energy ([strain_energy])",
                         lambda v: isinstance(v, dict)),
    "orders": Key("a table of error = expected convergence order ([orders])",
                  lambda v: isinstance(v, dict)),
    "dynamics": Key("a table with the time stepping ([dynamics])", lambda v: isinstance(v, dict)),
}
# the fixed-step integrators of reference.dynamics, which femcheck dynamics runs on every
# framework's matrices alike ("ivp" is not one: its adaptive steps follow each code's
# round-off, so two codes' trajectories would differ at its rtol, not at round-off)
DYNAMICS_METHODS = ("implicit_euler", "explicit_euler")
DYNAMICS_KEYS = {
    "dt": Key("the time step (a number > 0)", lambda v: _finite(v) and v > 0, required=True),
    "t_end": Key("the end time (a number > 0, a whole number of steps dt)",
                 lambda v: _finite(v) and v > 0),
    "steps": Key("the number of time steps (an integer ≥ 1)", lambda v: _integer(v) and v >= 1),
    "method": Key(f"the time integrator, one of {list(DYNAMICS_METHODS)}",
                  lambda v: v in DYNAMICS_METHODS),
    "mass": Key('"consistent" or "lumped"', lambda v: v in ("consistent", "lumped")),
    "rho": Key("the density (a number > 0)", lambda v: _finite(v) and v > 0),
    "damping": Key("Kelvin–Voigt damping, a table { c = <number ≥ 0>, nu_vis = <number in "
                   "(-1, 0.5)> }",
                   lambda v: isinstance(v, dict) and set(v) == {"c", "nu_vis"}
                   and _non_negative(v["c"]) and _finite(v["nu_vis"])
                   and -1 < v["nu_vis"] < 0.5),
    "alpha": Key("Baumgarte's α of explicit_euler and ivp (a number ≥ 0, 1/time)",
                 _non_negative),
    "initial_displacement": Key("a list of numbers or expressions of x, y, z, one per "
                                "component", _list_of(_number_or_expression)),
    "initial_velocity": Key("a list of numbers or expressions of x, y, z, one per component",
                            _list_of(_number_or_expression)),
    "probe": Key("the name of a displacement probe at a node, compared over time", _name),
}
# the errors whose convergence order a case file may declare (besides probe:<name>:error)
ORDER_ERRORS = ("l2_error", "h1_error", "energy_error")
ORDER_KEYS = {
    "order": Key("the expected order (a number > 0)", lambda v: _finite(v) and v > 0,
                 required=True),
    "band": Key(f"the rate band, |observed − order| ≤ band (a number > 0; default "
                f"{DEFAULT_ORDER_BAND})", lambda v: _finite(v) and v > 0),
    "reason": Key("why that order (a string)", _name),
}
EXACT_KEYS = {
    "displacement": Key("a list of expressions, one per component",
                        _list_of(_number_or_expression), required=True),
    "gradient": Key("a list of rows of expressions, gradient[i][j] = ∂u_i/∂x_j",
                    _list_of(_list_of(_number_or_expression))),
}
DIRICHLET_KEYS = {
    "boundary": Key("the name of a boundary group (string)", _name, required=True),
    "components": Key("a list of component indices (integers, 0 = x, 1 = y, 2 = z)",
                      lambda v: _list_of(_integer)(v) and len(v) > 0),
    "value": Key("a list of numbers or expressions, one per component",
                 _list_of(_number_or_expression)),
}
TRACTION_KEYS = {
    "boundary": Key("the name of a boundary group (string)", _name, required=True),
    "value": Key("the traction vector, a list of numbers or expressions",
                 _list_of(_number_or_expression)),
    "pressure": Key("a pressure (a number or an expression; > 0 pushes on the surface)",
                    _number_or_expression),
}
PROBE_KEYS = {
    "node": Key("a node index (integer ≥ 0)", lambda v: _integer(v) and v >= 0),
    "point": Key("coordinates, a list of numbers", _list_of(_finite)),
    "component": Key('a component: an index (0 = x, 1 = y, 2 = z) for a displacement, '
                     '"xx", "yy", "xy", ... or "von_mises" for a strain or stress',
                     lambda v: _integer(v) or _name(v)),
    "quantity": Key('"displacement", "strain" or "stress"',
                    lambda v: v in ("displacement", "strain", "stress")),
    "average": Key('"nodal" (interpolated nodal averages) or "element" (the element holding '
                   'the point)', lambda v: v in ("nodal", "element")),
    **PUBLISHED_KEYS,
}
# Keys a user may reasonably try that the format does not have, with what to write instead.
NOT_SUPPORTED = {
    "pressures": "a pressure is a [[tractions]] entry with pressure = <value>",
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
    if isinstance(description, dict) and not {"mesh", "meshes"} & set(description):
        raise CaseFileError(path, "mesh", "missing; expected a mesh file name, a pattern with "
                            "{level} (and levels), or meshes (a list, one per level)")
    check_table(description, TOP_KEYS, path, "", "a case description (a table)")
    for key, keys, what in (("dirichlet", DIRICHLET_KEYS, "a [[dirichlet]] entry"),
                            ("tractions", TRACTION_KEYS, "a [[tractions]] entry")):
        for k, item in enumerate(description.get(key, [])):
            check_table(item, keys, path, f"{key}[{k}]", what)
    for name, item in description.get("probes", {}).items():
        check_table(item, PROBE_KEYS, path, f"probes.{name}", "a [probes.<name>] table")
    if "exact" in description:
        check_table(description["exact"], EXACT_KEYS, path, "exact", "an [exact] table")
    if "strain_energy" in description:
        check_table(description["strain_energy"], PUBLISHED_KEYS, path, "strain_energy",
                    "a [strain_energy] table")
    if "dynamics" in description:
        check_table(description["dynamics"], DYNAMICS_KEYS, path, "dynamics",
                    "a [dynamics] table")
        if ("t_end" in description["dynamics"]) == ("steps" in description["dynamics"]):
            raise CaseFileError(path, "dynamics", "expected exactly one of t_end and steps "
                                "(how long the motion is integrated)")
    _check_family(description, path)
    _check_constants(description, path)
    _check_orders(description, path)
    return description


def _check_orders(description: dict, path: Path) -> None:
    """[orders]: errors to the [exact] solution, over two levels at least, each an order
    or an {order, band, reason} table."""
    if "orders" not in description:
        return
    probes = description.get("probes", {})
    for quantity, value in description["orders"].items():
        where = f"orders.{quantity}"
        probe = quantity.removeprefix("probe:").removesuffix(":error")
        if quantity not in ORDER_ERRORS and not (
                quantity == f"probe:{probe}:error" and probe in probes):
            raise CaseFileError(path, where, f"not an error with an order; expected one of "
                                f"{', '.join(ORDER_ERRORS)} or \"probe:<name>:error\" of a "
                                f"probe of this file ({', '.join(probes) or 'none'})")
        if isinstance(value, dict):
            check_table(value, ORDER_KEYS, path, where, "an order table")
        elif not ORDER_KEYS["order"].test(value):
            raise CaseFileError(path, where, f"expected an order (a number > 0) or a table "
                                f"{{ order, band, reason }}; got {_found(value)}")
    if "exact" not in description:
        raise CaseFileError(path, "orders", "needs an [exact] solution: the orders are those "
                            "of the errors to it")
    levels = family_levels(description)
    if len(levels) < 2:
        raise CaseFileError(path, "orders", f"needs two levels at least to fit an order; this "
                            f"case file has {list(levels)}")


def _expected_orders(description: dict) -> tuple[ExpectedOrder, ...]:
    """The [orders] of a case file (checked by ``_check_orders``)."""
    found = []
    for quantity, value in description.get("orders", {}).items():
        table = value if isinstance(value, dict) else {"order": value}
        found.append(ExpectedOrder(quantity, float(table["order"]),
                                   float(table.get("band", DEFAULT_ORDER_BAND)),
                                   table.get("reason", "declared in the case file")))
    return tuple(found)


def _check_family(description: dict, path: Path) -> None:
    """Exactly one of mesh and meshes; levels exactly when mesh is a {level} pattern."""
    if "mesh" in description and "meshes" in description:
        raise CaseFileError(path, "meshes", "expected one of mesh (a file, or a pattern with "
                            "{level}) and meshes (a list, one per level), not both")
    pattern = "{level}" in description.get("mesh", "")
    if pattern and "levels" not in description:
        raise CaseFileError(path, "levels", f"missing; the mesh pattern "
                            f"{description['mesh']!r} needs the list of its levels")
    if "levels" in description and not pattern:
        raise CaseFileError(path, "levels", "only with a mesh pattern containing {level}; "
                            f"mesh is {description.get('mesh', description.get('meshes'))!r}")
    levels = family_levels(description)
    for where, table in _published_tables(description):
        at = table.get("at", AT_FINEST)
        if isinstance(at, int) and at not in levels:
            raise CaseFileError(path, f"{where}.at", f"level {at} is not a level of this case "
                                f"file (its levels: {list(levels)})")
        if at == AT_EXTRAPOLATED and len(levels) < 3:
            raise CaseFileError(path, f"{where}.at", "an extrapolated value needs three "
                                f"levels at least; this case file has {list(levels)}")
        given = sorted(set(table) & set(PUBLISHED_KEYS))
        if given and not {"expected", "source"} <= set(table):
            raise CaseFileError(path, where, "a published value needs expected and source "
                                f"(and rtol or atol); got {given}")
        if "expected" in table and not (table.get("rtol", 0) > 0 or table.get("atol", 0) > 0):
            raise CaseFileError(path, where, "a published value needs a tolerance: rtol or "
                                "atol > 0 (state why in source)")


def _published_tables(description: dict) -> list[tuple[str, dict]]:
    tables = [(f"probes.{name}", item) for name, item in description.get("probes", {}).items()]
    if "strain_energy" in description:
        tables.append(("strain_energy", description["strain_energy"]))
    return tables


def _check_constants(description: dict, path: Path) -> None:
    for name in description.get("constants", {}):
        if not name.isidentifier() or name in {*COORDINATES, *CONSTANTS, *FUNCTIONS, "E", "nu"}:
            raise CaseFileError(path, f"constants.{name}", "expected a name that is not a "
                                f"coordinate, function or built-in constant "
                                f"({', '.join((*COORDINATES, *CONSTANTS, 'E', 'nu'))})")
        if name == TIME and "dynamics" in description:
            raise CaseFileError(path, f"constants.{name}", "t is time in a case file with a "
                                "[dynamics] table; name the constant otherwise")


def family_levels(description: dict) -> tuple[int, ...]:
    """The levels of a case file: one per entry of ``meshes``, the ``levels`` of a
    ``{level}`` pattern, or level 0 alone."""
    if "meshes" in description:
        return tuple(range(len(description["meshes"])))
    return tuple(sorted(description.get("levels", (0,))))


def mesh_name(description: dict, level: int) -> str:
    """The mesh file of ``level`` (relative to the description's folder)."""
    if "meshes" in description:
        return description["meshes"][level]
    return description["mesh"].replace("{level}", str(level))


def case_file_levels(path: str | Path) -> tuple[int, ...]:
    """The levels of the case file at ``path`` (reads only the description)."""
    return family_levels(read_description(Path(path)))


def expression_constants(description: dict) -> dict[str, float]:
    """The names an expression may use: the file's constants, E and nu."""
    return {**description.get("constants", {}), "E": description["E"], "nu": description["nu"]}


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


def _vector(value: list, dim: int, path: Path, where: str) -> np.ndarray | None:
    """The numbers as an array (None when some are expressions), after the length check."""
    if len(value) != dim:
        raise CaseFileError(path, where, f"expected {dim} numbers or expressions (the mesh "
                            f"is {dim}D); got "
                            f"{_found(value)}")
    return np.asarray(value, dtype=float) if all(map(_finite, value)) else None


def _group(item: dict, mesh: Mesh, path: Path, where: str) -> str:
    name = item["boundary"]
    if name not in mesh.boundaries:
        raise CaseFileError(path, f"{where}.boundary", f"the mesh has no boundary group "
                            f"{name!r}; its groups are {sorted(mesh.boundaries)} (and "
                            "'boundary', all boundary facets)")
    return name


@dataclass(frozen=True)
class _Values:
    """What a value of the description is evaluated with: the constants, and the time
    (None: static, ``t`` refused; ``dynamic``: the file has a [dynamics] table)."""

    constants: dict
    time: float | None = None
    dynamic: bool = False
    order: int = 0  # the values' time derivative (a prescribed velocity, acceleration)


def _field_error(path: Path, error: FieldError, values: _Values) -> CaseFileError:
    """The FieldError as a CaseFileError; ``t`` in a dynamics case solved statically says
    where its time is."""
    if error.token == TIME and values.dynamic and values.time is None:
        return CaseFileError(path, error.key, "uses t (time): this is a dynamics case "
                             "([dynamics]), solved over time by femcheck dynamics "
                             "--case-file; a static solve (femcheck run) has no time")
    return CaseFileError(path, error.key, str(error))


def _dirichlet(item: dict, mesh: Mesh, path: Path, k: int, constants: _Values) -> Dirichlet:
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
    values[:, list(components)] = _field(vector_field, item["value"], mesh, constants, path,
                                         f"{where}.value")
    return Dirichlet(boundary, components, values)


def _field(make, value, mesh: Mesh, values: _Values, path: Path, where: str) -> np.ndarray:
    """``make(value, mesh.points, constants, where, time)``, its FieldError as a
    CaseFileError."""
    try:
        return make(value, mesh.points, values.constants, where, values.time, values.order)
    except FieldError as error:
        raise _field_error(path, error, values) from None


def _traction(item: dict, mesh: Mesh, path: Path, k: int, constants: _Values) -> Traction:
    where = f"tractions[{k}]"
    group = _group(item, mesh, path, where)
    if "value" not in item and "pressure" not in item:
        raise CaseFileError(path, f"{where}.value", "missing; expected the traction vector "
                            "(value) or a pressure")
    if "value" in item and "pressure" in item:
        raise CaseFileError(path, where, "expected one of value (a traction vector) and "
                            "pressure, not both")
    if "pressure" in item:
        try:
            return Traction(group, pressure_traction(item["pressure"], mesh, group,
                                                     constants.constants, f"{where}.pressure",
                                                     constants.time))
        except FieldError as error:
            raise _field_error(path, error, constants) from None
    constant = _vector(item["value"], mesh.dim, path, f"{where}.value")
    if constant is not None:  # a constant stays a constant vector
        return Traction(group, constant)
    return Traction(group, _field(vector_field, item["value"], mesh, constants, path,
                                  f"{where}.value"))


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
    quantity = item.get("quantity", "displacement")
    component = item.get("component", 0)
    point = None
    if "point" in item:
        point = _vector(item["point"], mesh.dim, path, f"{where}.point")
        try:  # at a node, a displacement probe reads that node's dof
            node = node_at(mesh.points, point)
            point = None if quantity == "displacement" else point
        except ValueError as error:
            node = None
            try:
                locate_point(mesh.points, mesh.cells, point)
            except PointOutsideMesh:
                raise CaseFileError(path, f"{where}.point", f"{error}, and no "
                                    f"{DOMAIN[mesh.dim]} holds it") from None
        if point is not None:
            node = None
    if quantity == "displacement":
        if not _integer(component) or not 0 <= component < mesh.dim:
            raise CaseFileError(path, f"{where}.component", f"expected a component index in "
                                f"0..{mesh.dim - 1} (the mesh is {mesh.dim}D); got "
                                f"{_found(component)}")
    elif component not in (*TENSOR_COMPONENTS[mesh.dim], "von_mises", "yx", "zx", "zy"):
        raise CaseFileError(path, f"{where}.component", f"expected one of "
                            f"{list(TENSOR_COMPONENTS[mesh.dim])} (or \"von_mises\" for a "
                            f"stress) for a {quantity} in {mesh.dim}D; got {_found(component)}")
    if quantity == "strain" and component == "von_mises":
        raise CaseFileError(path, f"{where}.component", "von_mises is a stress component")
    if "average" in item and quantity == "displacement":
        raise CaseFileError(path, f"{where}.average", "only for a strain or stress probe")
    return Probe(node=node, component=component, quantity=quantity,
                 point=None if point is None else tuple(point),
                 average=item.get("average", "nodal"))


def _constant(value: float | str, description: dict, path: Path, where: str) -> float:
    """A number, or an expression of the constants alone (no coordinates), as a float."""
    if not isinstance(value, str):
        return float(value)
    try:
        parsed = expression(value, expression_constants(description), where)
    except FieldError as error:
        raise CaseFileError(path, error.key, str(error)) from None
    if parsed.uses_coordinates:
        raise CaseFileError(path, where, f"{value!r} uses a coordinate; a published value is "
                            "one number (an expression of constants at most)")
    number = float(parsed.values(np.zeros((1, 1)))[0])
    if not math.isfinite(number):
        raise CaseFileError(path, where, f"{value!r} is not finite ({number})")
    return number


def _published(description: dict, path: Path) -> tuple[ReferenceValue, ...]:
    """The published values of the probes and of the strain energy."""
    found = []
    for where, table in _published_tables(description):
        if "expected" in table:
            quantity = ("strain_energy" if where == "strain_energy"
                        else f"probe:{where.removeprefix('probes.')}")
            found.append(ReferenceValue(quantity, _constant(table["expected"], description,
                                                            path, f"{where}.expected"),
                                        float(table.get("atol", 0.0)),
                                        float(table.get("rtol", 0.0)), table["source"],
                                        table.get("at", AT_FINEST)))
    return tuple(found)


def _material(description: dict, dim: int, path: Path) -> Material:
    """E, ν, the plane mode and thickness, and the [dynamics] density (1 without one)."""
    if dim == 2 and "plane" not in description:
        raise CaseFileError(path, "plane", 'missing; a 2D mesh needs plane = "strain" or '
                            '"stress"')
    for key in ("plane", "thickness"):
        if dim == 3 and key in description:
            raise CaseFileError(path, key, f"only for 2D meshes; this mesh is 3D (remove "
                                f"{key})")
    return Material(E=description["E"], nu=description["nu"], plane=description.get("plane"),
                    thickness=description.get("thickness", 1.0),
                    rho=description.get("dynamics", {}).get("rho", 1.0))


def _body_force(description: dict, mesh: Mesh, constants: _Values, path: Path) -> BodyForce:
    body = description["body_force"]
    constant = _vector(body, mesh.dim, path, "body_force")
    if constant is not None:
        return BodyForce(constant)
    return BodyForce(_field(vector_field, body, mesh, constants, path, "body_force"))


def _exact(description: dict, dim: int, constants: dict, path: Path):
    if "exact" not in description:
        return None
    try:
        return exact_solution(description["exact"], dim, constants)
    except FieldError as error:
        raise CaseFileError(path, error.key, str(error)) from None


@case("mesh_file", dims=0, levels=(), has_exact=False,
      description="a mesh file (via meshio) with a TOML/JSON description of the problem")
def mesh_file(level: int, *, path: str, time: float | None = None) -> Problem:
    """The case described by the description file at ``path``, at one of its levels; a
    dynamics case's loads and prescribed values at ``time`` (None: static, no ``t``)."""
    path = Path(path)
    description = read_description(path)
    levels = family_levels(description)
    if level not in levels:
        raise CaseError(f"{path}: level = {level} is not a level of this case file (its "
                        f"levels: {list(levels)})")
    name = mesh_name(description, level)
    mesh, renumber = mesh_from_file(path.parent / name, description, path)
    dim = mesh.dim
    constants = expression_constants(description)
    if time is not None and "dynamics" not in description:
        raise CaseError(f"{path}: time = {time!r}: this case file has no [dynamics] table")
    return Problem(
        name="mesh_file", level=level, mesh=mesh, material=_material(description, dim, path),
        **loads_at(description, mesh, path, time),
        exact=_exact(description, dim, constants, path),
        probes={name: _probe(name, item, mesh, renumber, path)
                for name, item in description.get("probes", {}).items()},
        published=_published(description, path),
        expected_orders=_expected_orders(description),
        description=f"{name}: {mesh.n_cells} {DOMAIN[dim]} cells, groups "
                    f"{sorted(mesh.boundaries)}",
    )


def loads_at(description: dict, mesh: Mesh, path: Path, time: float | None) -> dict:
    """The Problem's Dirichlet conditions, tractions and body forces (its keyword arguments)
    with their expressions evaluated at ``time`` (None: static)."""
    values = _Values(expression_constants(description), time, "dynamics" in description)
    return {
        "dirichlet": tuple(_dirichlet(item, mesh, path, k, values)
                           for k, item in enumerate(description.get("dirichlet", []))),
        "tractions": tuple(_traction(item, mesh, path, k, values)
                           for k, item in enumerate(description.get("tractions", []))),
        "body_forces": ((_body_force(description, mesh, values, path),)
                        if "body_force" in description else ()),
    }


def dirichlet_rates_at(description: dict, mesh: Mesh, path: Path, time: float,
                       order: int) -> tuple[Dirichlet, ...]:
    """The Dirichlet conditions with their values' ``order``-th time derivative at ``time``
    (exact: ``Expression.time_derivative``)."""
    values = _Values(expression_constants(description), time, True, order)
    return tuple(_dirichlet(item, mesh, path, k, values)
                 for k, item in enumerate(description.get("dirichlet", [])))


def load_case(path: str | Path, level: int = 0) -> Problem:
    """The validated Problem described by the TOML/JSON file at ``path``, at ``level``."""
    return build("mesh_file", level, path=str(Path(path).resolve()))
