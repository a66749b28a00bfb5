"""A catalogue of malformed case files: each one raises CaseError naming the file and the key.

Every entry breaks one thing in a valid description of the 3 × 1 gmsh plate (6 × 3 cells,
groups "left" and "right"; tests/mesh_files.py) or in its mesh file, and asserts that
loading it raises ``CaseError`` (any other exception fails the test) whose message names
the description file, the culprit key with its path (``dirichlet[1].boundary``,
``probes.tip.component``) and what was wrong. Before the declared schema, many of these
gave raw Python errors naming nothing (``KeyError: 'value'``, ``string indices must be
integers``, ``could not convert string to float: 'abc'``) or passed silently. The valid
variations at the end must load (negative controls).
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import meshio
import numpy as np
import pytest
from mesh_files import write_gmsh_rectangle

from femcheck import cases
from femcheck.cases import meshes
from femcheck.cases.registry import CaseError

VALID = {
    "mesh": "plate.msh", "E": 200.0, "nu": 0.25, "plane": "stress", "thickness": 0.5,
    "dirichlet": [{"boundary": "left", "components": [0, 1]}],
    "tractions": [{"boundary": "right", "value": [1.0, -0.2]}],
    "probes": {"tip": {"point": [3.0, 1.0], "component": 1}},
}


def changed(*edits) -> dict:
    """VALID with edits applied: (key path, value) sets, (key path,) deletes."""
    description = copy.deepcopy(VALID)
    for edit in edits:
        *parents, last = edit[0]
        table = description
        for key in parents:
            table = table[key]
        if len(edit) == 1:
            del table[last]
        else:
            table[last] = edit[1]
    return description


def second_dirichlet(entry: dict) -> dict:
    return changed((["dirichlet"], VALID["dirichlet"] + [entry]))


# (id, description (dict: written as JSON; str: written as TOML text), the key path the
#  message must name, a phrase it must contain)
MALFORMED = [
    # required keys and the material
    ("mesh-missing", changed((["mesh"],)), "mesh", "missing"),
    ("E-missing", changed((["E"],)), "E", "missing"),
    ("nu-missing", changed((["nu"],)), "nu", "missing"),
    ("E-string", changed((["E"], "abc")), "E", "got 'abc' (a string)"),
    ("E-bool", changed((["E"], True)), "E", "got True (a boolean)"),
    ("E-zero", changed((["E"], 0)), "E", "a number > 0"),
    ("E-negative", changed((["E"], -200.0)), "E", "a number > 0"),
    ("E-list", changed((["E"], [200.0])), "E", "(an array)"),
    ("E-null", changed((["E"], None)), "E", "got None"),
    ("nu-string", changed((["nu"], "0.25")), "nu", "(a string)"),
    ("nu-bool", changed((["nu"], False)), "nu", "(a boolean)"),
    ("nu-half", changed((["nu"], 0.5)), "nu", "in (-1, 0.5)"),
    ("nu-below-minus-one", changed((["nu"], -1.5)), "nu", "in (-1, 0.5)"),
    ("plane-typo", changed((["plane"], "stres")), "plane", '"strain" or "stress"'),
    ("plane-missing-in-2d", changed((["plane"],)), "plane", "a 2D mesh needs plane"),
    ("thickness-string", changed((["thickness"], "0.5")), "thickness", "a number > 0"),
    ("thickness-negative", changed((["thickness"], -0.5)), "thickness", "a number > 0"),
    ("unknown-top-key", changed((["young"], 2.0)), "young", "unknown key"),
    ("body-force-wrong-length", changed((["body_force"], [0.0, 0.0, -1.0])), "body_force",
     "expected 2 numbers"),
    ("body-force-string", changed((["body_force"], "down")), "body_force", "a list of numbers"),
    ("body-force-table", changed((["body_force"], {"y": -1.0})), "body_force", "(a table)"),
    # the mesh file
    ("mesh-not-a-string", changed((["mesh"], 3)), "mesh", "a mesh file name"),
    ("mesh-file-absent", changed((["mesh"], "nothere.msh")), "mesh", "no mesh file"),
    ("mesh-file-garbage", changed((["mesh"], "garbage.msh")), "mesh", "meshio cannot read"),
    ("mesh-file-truncated", changed((["mesh"], "truncated.msh")), "mesh", "meshio cannot read"),
    ("mesh-file-unknown-format", changed((["mesh"], "plate.xyz")), "mesh", "meshio cannot read"),
    ("mesh-without-domain-cells", changed((["mesh"], "lines.vtu")), "mesh",
     "no tetrahedra or triangles"),
    # [[dirichlet]]
    ("dirichlet-string", changed((["dirichlet"], "left")), "dirichlet", "an array of tables"),
    ("dirichlet-single-table", changed((["dirichlet"], {"boundary": "left"})), "dirichlet",
     "an array of tables"),
    ("dirichlet-entry-string", changed((["dirichlet"], ["left"])), "dirichlet[0]",
     "a [[dirichlet]] entry"),
    ("dirichlet-boundary-missing", changed((["dirichlet", 0, "boundary"],)),
     "dirichlet[0].boundary", "missing"),
    ("dirichlet-boundary-unknown-group", changed((["dirichlet", 0, "boundary"], "top")),
     "dirichlet[0].boundary", "its groups are ['left', 'right']"),
    ("dirichlet-boundary-int", changed((["dirichlet", 0, "boundary"], 1)),
     "dirichlet[0].boundary", "the name of a boundary group"),
    ("dirichlet-components-out-of-range", changed((["dirichlet", 0, "components"], [0, 2])),
     "dirichlet[0].components", "in 0..1"),
    ("dirichlet-components-duplicated", changed((["dirichlet", 0, "components"], [1, 1])),
     "dirichlet[0].components", "distinct"),
    ("dirichlet-components-negative", changed((["dirichlet", 0, "components"], [-1])),
     "dirichlet[0].components", "in 0..1"),
    ("dirichlet-components-float", changed((["dirichlet", 0, "components"], [0.0, 1.0])),
     "dirichlet[0].components", "integers"),
    ("dirichlet-components-string", changed((["dirichlet", 0, "components"], "xy")),
     "dirichlet[0].components", "a list of component indices"),
    ("dirichlet-components-empty", changed((["dirichlet", 0, "components"], [])),
     "dirichlet[0].components", "a list of component indices"),
    ("dirichlet-value-length", changed((["dirichlet", 0, "value"], [0.0])),
     "dirichlet[0].value", "one number per component [0, 1]"),
    ("dirichlet-value-unknown-names", changed((["dirichlet", 0, "value"], ["a", "b"])),
     "dirichlet[0].value[0]", "unknown name 'a'"),
    ("dirichlet-value-booleans", changed((["dirichlet", 0, "value"], [True, 1.0])),
     "dirichlet[0].value", "a list of numbers or expressions"),
    ("dirichlet-unknown-key", changed((["dirichlet", 0, "fixed"], True)),
     "dirichlet[0].fixed", "unknown key"),
    ("dirichlet-second-entry-bad", second_dirichlet({"boundary": "rigth"}),
     "dirichlet[1].boundary", "no boundary group 'rigth'"),
    # [[tractions]]
    ("tractions-pressure-and-value", changed((["tractions", 0, "pressure"], 1.0)),
     "tractions[0]", "not both"),
    ("tractions-pressure-bad-token", changed((["tractions", 0], {"boundary": "right",
                                                                 "pressure": "p*y"})),
     "tractions[0].pressure", "unknown name 'p'"),
    ("tractions-pressure-at-a-corner", changed((["tractions", 0], {"boundary": "boundary",
                                                                   "pressure": 1.0})),
     "tractions[0].pressure", "has a corner at node"),
    ("tractions-value-expression-syntax", changed((["tractions", 0, "value"], ["1 +", 0.0])),
     "tractions[0].value[0]", "syntax error"),
    ("tractions-value-not-finite", changed((["tractions", 0, "value"], ["log(x - 5)", 0.0])),
     "tractions[0].value[0]", "is not finite at the point"),
    # expressions, families, exact solutions, published values
    ("dirichlet-value-bad-function", changed((["dirichlet", 0, "value"], ["0", "open(x)"])),
     "dirichlet[0].value[1]", "'open' is not an allowed function"),
    ("dirichlet-value-z-in-2d", changed((["dirichlet", 0, "value"], ["z", "0"])),
     "dirichlet[0].value[0]", "'z' is not a coordinate of a 2D mesh"),
    ("body-force-attribute", changed((["body_force"], ["x.real", 0.0])), "body_force[0]",
     "is not allowed"),
    # [orders]: expected convergence orders of the errors to [exact]
    ("orders-unknown-error", changed((["orders"], {"l3_error": 2.0})), "orders.l3_error",
     "not an error with an order"),
    ("orders-probe-not-in-the-file", changed((["orders"], {"probe:nope:error": 2.0})),
     "orders.probe:nope:error", "not an error with an order"),
    ("orders-negative", changed((["orders"], {"l2_error": -2.0})), "orders.l2_error",
     "expected an order (a number > 0)"),
    ("orders-table-unknown-key", changed((["orders"], {"l2_error": {"order": 2.0,
                                                                   "tol": 0.1}})),
     "orders.l2_error.tol", "unknown key"),
    ("orders-table-without-order", changed((["orders"], {"h1_error": {"band": 0.2}})),
     "orders.h1_error.order", "missing"),
    ("orders-without-exact", changed((["orders"], {"l2_error": 2.0})), "orders",
     "needs an [exact] solution"),
    ("orders-one-level", changed((["exact"], {"displacement": ["0.001*x", "0"]}),
                                 (["orders"], {"l2_error": 2.0})),
     "orders", "needs two levels at least"),
    # time: a case file is static (t is for the dynamics' load schedules only)
    ("tractions-value-uses-time", changed((["tractions", 0, "value"], ["sin(t)", 0.0])),
     "tractions[0].value[0]", "'t' (time) is for dynamics only"),
    ("dirichlet-value-uses-time", changed((["dirichlet", 0, "value"], ["0", "0.1*t*y"])),
     "dirichlet[0].value[1]", "a case file is a static problem"),
    ("body-force-uses-time", changed((["body_force"], ["t", 0.0])), "body_force[0]",
     "'t' (time) is for dynamics only"),
    ("constants-shadow-a-coordinate", changed((["constants"], {"x": 1.0})), "constants.x",
     "not a coordinate"),
    ("constants-not-numbers", changed((["constants"], {"p": "1"})), "constants",
     "name = number"),
    ("mesh-and-meshes", changed((["meshes"], ["plate.msh"])), "meshes", "not both"),
    ("pattern-without-levels", changed((["mesh"], "plate_{level}.msh")), "levels",
     "needs the list of its levels"),
    ("levels-without-pattern", changed((["levels"], [0, 1])), "levels", "only with a mesh "
     "pattern"),
    ("levels-repeated", changed((["mesh"], "plate{level}.msh"), (["levels"], [0, 0])),
     "levels", "distinct levels"),
    ("meshes-empty", changed((["mesh"],), (["meshes"], [])), "meshes", "a list of mesh"),
    ("exact-wrong-length", changed((["exact"], {"displacement": ["x"]})),
     "exact.displacement", "expected 2 expressions"),
    ("exact-unknown-name", changed((["exact"], {"displacement": ["x", "w"]})),
     "exact.displacement[1]", "unknown name 'w'"),
    ("exact-gradient-shape", changed((["exact"], {"displacement": ["x", "y"],
                                                  "gradient": [["1"]]})),
     "exact.gradient", "2 rows of 2"),
    ("exact-unknown-key", changed((["exact"], {"displacement": ["x", "y"], "grad": []})),
     "exact.grad", "unknown key"),
    ("published-without-source", changed((["probes", "tip", "expected"], 1.0),
                                         (["probes", "tip", "rtol"], 0.1)),
     "probes.tip", "needs expected and source"),
    ("published-without-tolerance", changed((["probes", "tip", "expected"], 1.0),
                                            (["probes", "tip", "source"], "a book")),
     "probes.tip", "needs a tolerance"),
    ("published-at-a-missing-level", changed((["strain_energy"], {
        "expected": 1.0, "rtol": 0.1, "source": "a book", "at": 3})),
     "strain_energy.at", "level 3 is not a level"),
    ("published-extrapolated-one-level", changed((["strain_energy"], {
        "expected": 1.0, "rtol": 0.1, "source": "a book", "at": "extrapolated"})),
     "strain_energy.at", "needs three levels"),
    ("published-expected-uses-x", changed((["strain_energy"], {
        "expected": "2*x", "rtol": 0.1, "source": "a book"})),
     "strain_energy.expected", "uses a coordinate"),
    ("published-negative-rtol", changed((["strain_energy"], {
        "expected": 1.0, "rtol": -0.1, "source": "a book"})),
     "strain_energy.rtol", "a number ≥ 0"),
    ("tractions-value-missing", changed((["tractions", 0, "value"],)), "tractions[0].value",
     "missing"),
    ("tractions-value-length", changed((["tractions", 0, "value"], [1.0])),
     "tractions[0].value", "expected 2 numbers"),
    ("tractions-value-scalar", changed((["tractions", 0, "value"], 1.0)),
     "tractions[0].value", "the traction vector"),
    ("tractions-values-plural", changed((["tractions", 0], {"boundary": "right",
                                                             "values": [1.0, 0.0]})),
     "tractions[0].values", "the key is value"),
    ("tractions-unknown-group", changed((["tractions", 0, "boundary"], "top")),
     "tractions[0].boundary", "no boundary group 'top'"),
    # [probes.<name>]
    ("probes-string", changed((["probes"], "tip")), "probes", "a table of named probes"),
    ("probes-array", changed((["probes"], [{"node": 0}])), "probes", "(an array)"),
    ("probe-not-a-table", changed((["probes", "tip"], 3)), "probes.tip", "a [probes.<name>]"),
    ("probe-component-out-of-range", changed((["probes", "tip", "component"], 2)),
     "probes.tip.component", "in 0..1"),
    ("probe-component-string", changed((["probes", "tip", "component"], "y")),
     "probes.tip.component", "a component index"),
    ("probe-point-outside", changed((["probes", "tip", "point"], [10.0, 10.0])),
     "probes.tip.point", "no node at [10.0, 10.0]"),
    ("probe-point-wrong-length", changed((["probes", "tip", "point"], [3.0])),
     "probes.tip.point", "expected 2 numbers"),
    ("probe-node-out-of-range", changed((["probes", "tip"], {"node": 9999})),
     "probes.tip.node", "nodes 0..27"),
    ("probe-node-negative", changed((["probes", "tip"], {"node": -1})), "probes.tip.node",
     "integer ≥ 0"),
    ("probe-node-and-point", changed((["probes", "tip", "node"], 0)), "probes.tip",
     "exactly one of node or point"),
    ("probe-neither-node-nor-point", changed((["probes", "tip"], {"component": 0})),
     "probes.tip", "exactly one of node or point"),
    ("probe-unknown-key", changed((["probes", "tip", "comp"], 1)), "probes.tip.comp",
     "unknown key"),
    ("probe-stress-component-index", changed((["probes", "tip", "quantity"], "stress")),
     "probes.tip.component", "expected one of ['xx', 'yy', 'zz', 'xy']"),
    ("probe-strain-von-mises", changed((["probes", "tip", "quantity"], "strain"),
                                       (["probes", "tip", "component"], "von_mises")),
     "probes.tip.component", "von_mises is a stress component"),
    ("probe-quantity-unknown", changed((["probes", "tip", "quantity"], "force")),
     "probes.tip.quantity", '"displacement", "strain" or "stress"'),
    ("probe-average-for-displacement", changed((["probes", "tip", "average"], "element")),
     "probes.tip.average", "only for a strain or stress"),
    ("probe-displacement-component-name", changed((["probes", "tip", "component"], "yy")),
     "probes.tip.component", "a component index in 0..1"),
    # tags
    ("boundary-tags-not-integers", changed((["boundary_tags"], {"left": "1"})),
     "boundary_tags", "group name = integer tag"),
    ("boundary-tags-absent-tag", changed((["boundary_tags"], {"bottom": 9})),
     "boundary_tags.bottom", "has tag 9"),
    ("tag-field-absent", changed((["tag_field"], "marker")), "tag_field",
     "no cell data 'marker'"),
    ("tag-field-not-a-string", changed((["tag_field"], 5)), "tag_field", "integer cell data"),
    # the file itself
    ("toml-syntax-error", 'mesh = "plate.msh"\nE = 200.0\nnu = = 0.25\n', "", "line 3"),
    ("toml-string-for-number", 'mesh = "plate.msh"\nE = "abc"\nnu = 0.25\n', "E",
     "got 'abc'"),
    ("toml-table-for-array", 'mesh = "plate.msh"\nE = 1.0\nnu = 0.3\nplane = "strain"\n'
                             '[dirichlet]\nboundary = "left"\n', "dirichlet",
     "an array of tables"),
    ("json-syntax-error", '{"mesh": "plate.msh", "E": 200.0,\n "nu": }', "", "line 2"),
    ("json-top-level-array", [VALID], "", "a case description (a table)"),
    ("empty-description", {}, "mesh", "missing"),
]


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """The gmsh plate and three broken mesh files beside it."""
    write_gmsh_rectangle(tmp_path / "plate.msh")
    (tmp_path / "plate.xyz").write_text("0 0 0\n")
    (tmp_path / "garbage.msh").write_text("this is not a mesh\n")
    text = (tmp_path / "plate.msh").read_text()
    (tmp_path / "truncated.msh").write_text(text[: len(text) // 2])
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    lines = [("line", np.array([[0, 1], [1, 2]]))]
    meshio.write(tmp_path / "lines.vtu", meshio.Mesh(points, lines))
    return tmp_path


def write(folder: Path, description) -> Path:
    """The description as TOML text (a str) or JSON (anything else)."""
    if isinstance(description, str):
        suffix = ".json" if description.lstrip().startswith("{") else ".toml"
        path = folder / f"case{suffix}"
        path.write_text(description)
    else:
        path = folder / "case.json"
        path.write_text(json.dumps(description))
    return path


def test_the_catalogue_is_large_and_its_ids_distinct():
    ids = [entry[0] for entry in MALFORMED]
    assert len(ids) >= 45 and len(set(ids)) == len(ids)


@pytest.mark.parametrize("description,key,phrase", [entry[1:] for entry in MALFORMED],
                         ids=[entry[0] for entry in MALFORMED])
def test_malformed_description_raises_case_error_naming_file_and_key(folder, description,
                                                                     key, phrase):
    path = write(folder, description)
    with pytest.raises(CaseError) as info:  # any other exception type fails the test
        cases.load_case(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    if key:
        assert re.search(rf"(^|: ){re.escape(key)}: ", message), message
        assert info.value.key == key
    assert phrase in message, message


def test_plane_and_thickness_are_rejected_for_a_3d_mesh(tmp_path):
    grid = meshes.box(1, 1, 1)
    meshio.write(tmp_path / "cube.vtu", meshio.Mesh(grid.points, [("tetra", grid.cells)]))
    for key, value in (("plane", "strain"), ("thickness", 1.0)):
        path = write(tmp_path, {"mesh": "cube.vtu", "E": 1.0, "nu": 0.3, key: value,
                                "dirichlet": [{"boundary": "boundary"}]})
        with pytest.raises(CaseError, match=rf"case.json: {key}: only for 2D meshes"):
            cases.load_case(path)


def test_an_unreadable_description_names_the_file(folder):
    path = folder / "case.toml"
    path.write_bytes(b'mesh = "\xff\xfe"\n')
    with pytest.raises(CaseError, match=r"case.toml: cannot read the description"):
        cases.load_case(path)
    with pytest.raises(CaseError, match=r"missing.toml: cannot read the description"):
        cases.load_case(folder / "missing.toml")


# ---- negative controls: valid variations load ------------------------------------------

VALID_VARIATIONS = [
    ("as-given", VALID),
    ("components-omitted", changed((["dirichlet", 0, "components"],))),
    ("prescribed-value", changed((["dirichlet", 0, "value"], [0.0, 0.01]))),
    ("integer-numbers", changed((["E"], 200), (["thickness"], 1),
                                (["tractions", 0, "value"], [1, 0]))),
    ("plane-strain-negative-nu", changed((["plane"], "strain"), (["nu"], -0.5))),
    ("body-force", changed((["body_force"], [0.0, -9.81]))),
    ("thickness-omitted-probes-omitted", changed((["thickness"],), (["probes"],))),
    ("traction-on-all-boundary-facets", changed((["tractions", 0, "boundary"], "boundary"))),
    ("probe-by-node", changed((["probes", "tip"], {"node": 5}))),
    ("tag-map", changed((["boundary_tags"], {"clamp": 1}),
                        (["dirichlet", 0, "boundary"], "clamp"))),
    ("pressure", changed((["tractions", 0], {"boundary": "right", "pressure": 2.0}))),
    ("expressions", changed((["constants"], {"p": 2.0}),
                            (["tractions", 0, "value"], ["p*y", "sin(pi*x)/E"]),
                            (["dirichlet", 0, "value"], ["0", "1e-3*y*nu"]),
                            (["body_force"], [0.0, "-p"]))),
    ("a-constant-named-t", changed((["constants"], {"t": 0.5}),  # a constant, not time
                                   (["tractions", 0, "value"], ["t*y", 0.0]))),
    ("stress-probe-between-nodes", changed((["probes", "tip"], {
        "point": [1.1, 0.4], "quantity": "stress", "component": "von_mises",
        "average": "element"}))),
    ("strain-probe-at-a-node", changed((["probes", "tip"], {
        "point": [3.0, 1.0], "quantity": "strain", "component": "yx"}))),
    ("exact-and-published", changed((["exact"], {"displacement": ["0.001*x", "0"]}),
                                    (["probes", "tip", "expected"], "1e-3*3"),
                                    (["probes", "tip", "atol"], 1e-6),
                                    (["probes", "tip", "source"], "a book"),
                                    (["probes", "tip", "at"], 0))),
]


@pytest.mark.parametrize("description", [entry[1] for entry in VALID_VARIATIONS],
                         ids=[entry[0] for entry in VALID_VARIATIONS])
def test_valid_variations_load(folder, description):
    problem = cases.load_case(write(folder, description))
    assert problem.dim == 2 and problem.mesh.n_nodes == 28
    assert set(problem.probes) == set(description.get("probes", {}))


def test_the_same_case_in_toml_loads_like_json(folder):
    toml = ('mesh = "plate.msh"\nE = 200.0\nnu = 0.25\nplane = "stress"\nthickness = 0.5\n'
            '[[dirichlet]]\nboundary = "left"\ncomponents = [0, 1]\n'
            '[[tractions]]\nboundary = "right"\nvalue = [1.0, -0.2]\n'
            '[probes.tip]\npoint = [3.0, 1.0]\ncomponent = 1\n')
    a = cases.load_case(write(folder, toml))
    b = cases.load_case(write(folder, VALID))
    np.testing.assert_array_equal(a.mesh.cells, b.mesh.cells)
    assert a.material == b.material and a.probes == b.probes


def test_probe_node_is_the_files_node_number(tmp_path):
    # A gmsh geometry point used by no triangle is dropped and the rest renumbered: the
    # probe's node = <index> still means the file's node, and the dropped one is refused.
    grid = meshes.rectangle(2, 1, 0.0, 2.0, 0.0, 1.0)
    points = np.vstack([[[9.0, 9.0, 0.0]],
                        np.column_stack([grid.points, np.zeros(grid.n_nodes)])])
    meshio.write(tmp_path / "m.vtu", meshio.Mesh(points, [("triangle", grid.cells + 1)]))
    description = {"mesh": "m.vtu", "E": 1.0, "nu": 0.3, "plane": "strain",
                   "dirichlet": [{"boundary": "boundary"}], "probes": {"p": {"node": 3}}}
    problem = cases.load_case(write(tmp_path, description))
    np.testing.assert_array_equal(problem.mesh.points[problem.probes["p"].node], points[3, :2])
    description["probes"]["p"]["node"] = 0
    with pytest.raises(CaseError, match=r"probes.p.node: expected the index of a node of a "
                                        "triangle"):
        cases.load_case(write(tmp_path, description))
