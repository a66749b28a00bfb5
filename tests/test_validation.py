"""contracts.validation: every kind of bad input raises its own error class naming the culprit.

Each test breaks one thing in a valid Problem (the slides' square refined once: 15 nodes,
16 triangles; or a small 3D case) and asserts the error class and that the message names
the element / node / group / parameter at fault.
"""

from __future__ import annotations

from dataclasses import replace

import meshio
import numpy as np
import pytest

from femcheck import cases
from femcheck.cases import meshes
from femcheck.contracts import geometry, rigid_modes
from femcheck.contracts import validation as v
from femcheck.contracts.geometry import signed_measures
from femcheck.contracts.problem import (
    BodyForce,
    Dirichlet,
    Material,
    Mesh,
    PointLoad,
    Probe,
    Traction,
)


@pytest.fixture
def square():
    return cases.build("square", 1)


def with_mesh(problem, points=None, cells=None, boundaries=None):
    mesh = problem.mesh
    return replace(problem, mesh=Mesh(
        mesh.points if points is None else points, mesh.cells if cells is None else cells,
        mesh.boundaries if boundaries is None else boundaries, mesh.diagonal))


@pytest.mark.parametrize("name,level", [("square", 0), ("square", 2), ("cantilever", 1),
                                        ("tetrahedron", 0), ("cantilever3d", 0),
                                        ("patch2d", 0)])
def test_valid_problems_pass(name, level):
    v.validate(cases.build(name, level))


def test_error_classes_are_value_errors():
    # Callers may catch ValueError; every specific class is a ProblemError.
    for cls in (v.NonFiniteCoordinates, v.InvertedElement, v.RigidBodyMotion,
                v.InvalidPlaneMode, v.ConflictingDirichlet):
        assert issubclass(cls, v.ProblemError) and issubclass(cls, ValueError)


def test_non_finite_coordinates_name_the_node(square):
    points = square.mesh.points.copy()
    points[7, 1] = np.nan
    with pytest.raises(v.NonFiniteCoordinates, match=r"node 7 "):
        v.validate(with_mesh(square, points=points))


def test_cell_indexing_missing_node(square):
    cells = square.mesh.cells.copy()
    cells[3, 1] = 99
    with pytest.raises(v.MissingNode, match=r"element 3 references node 99") as info:
        v.validate(with_mesh(square, cells=cells))
    assert info.value.indices == (3,)


def test_unreferenced_node(square):
    points = np.vstack([square.mesh.points, [[5.0, 5.0]]])
    with pytest.raises(v.UnreferencedNodes, match=r"nodes \[15\]"):
        v.validate(with_mesh(square, points=points))


def test_duplicate_nodes_name_the_pair(square):
    # A copy of node 4 (15) used by element 2 instead of node 4: the mesh is cut apart.
    points = np.vstack([square.mesh.points, square.mesh.points[4:5] + 1e-14])
    cells = square.mesh.cells.copy()
    element = int(np.flatnonzero((cells == 4).any(axis=1))[0])
    cells[element][cells[element] == 4] = 15
    with pytest.raises(v.DuplicateNodes, match=r"nodes 4 and 15 "):
        v.validate(with_mesh(square, points=points, cells=cells))


def test_degenerate_triangle():
    # Element 1 has collinear vertices (0,0), (1,1), (2,2): zero area.
    points = np.array([[0.0, 0], [1, 0], [0, 1], [1, 1], [2, 2]])
    cells = np.array([[0, 1, 3], [0, 3, 4], [0, 3, 2]])
    problem = replace(cases.build("square", 0), mesh=Mesh(points, cells, {}), dirichlet=(),
                      tractions=(), probes={})
    with pytest.raises(v.DegenerateElement, match=r"element 1 .*zero area.*collinear"):
        v.validate(problem)


def test_degenerate_tetrahedron():
    tet = cases.build("tetrahedron", 0)
    points = np.vstack([tet.mesh.points, [[0.3, 0.3, 0.0]]])  # coplanar with nodes 0, 1, 2
    cells = np.vstack([tet.mesh.cells, [[0, 1, 2, 4]]])
    with pytest.raises(v.DegenerateElement, match=r"element 1 .*zero volume.*coplanar"):
        v.validate(with_mesh(tet, points=points, cells=cells))


def test_inverted_elements_named_and_told_to_reorder(square):
    cells = square.mesh.cells.copy()
    cells[[5, 9]] = cells[[5, 9]][:, [0, 2, 1]]
    with pytest.raises(v.InvertedElement, match=r"element 5 .*reorder its nodes") as info:
        v.validate(with_mesh(square, cells=cells))
    assert info.value.indices == (5, 9)
    assert "[5, 9] (2 in all)" in str(info.value)


def test_inverted_tetrahedron():
    tet = cases.build("tetrahedron", 1)
    cells = tet.mesh.cells.copy()
    cells[4] = cells[4][[0, 1, 3, 2]]
    with pytest.raises(v.InvertedElement, match=r"element 4 .*left-handed"):
        v.validate(with_mesh(tet, cells=cells))


# ---- tangled (folded) meshes --------------------------------------------------------


def folded(mesh: Mesh, centre, moved_to) -> Mesh:
    """The mesh with its node at ``centre`` moved to ``moved_to`` (across its neighbours,
    folding the cells around it) and every cell then re-oriented, as a mesh-file loader
    does: the inversion is hidden, the overlap is not."""
    points = mesh.points.copy()
    node = int(np.argmin(np.linalg.norm(points - np.asarray(centre), axis=1)))
    points[node] = moved_to
    return Mesh(points, meshes.orient(points, mesh.cells), mesh.boundaries, mesh.diagonal)


def test_folded_2d_mesh_is_rejected_naming_the_elements(square):
    # The interior node (1, 0.5) of the 4×2 square moved past x = 1.5: the triangles on
    # its right fold over their neighbours.
    mesh = folded(square.mesh, (1.0, 0.5), (1.7, 0.45))
    assert (signed_measures(mesh.points, mesh.cells) > 0).all()  # orientation hides it
    with pytest.raises(v.TangledMesh, match=r"elements \d+ and \d+ overlap.*folded") as info:
        v.validate(replace(square, mesh=mesh))
    node = int(np.argmin(np.linalg.norm(mesh.points - [1.7, 0.45], axis=1)))
    # every named element touches the moved node or shares a facet with one that does
    assert len(info.value.indices) >= 2
    assert any(node in mesh.cells[e] for e in info.value.indices)
    assert f"({len(info.value.indices)} in all)" in str(info.value)


def test_folded_3d_mesh_is_rejected_naming_the_elements():
    problem = cases.build("cantilever3d", 0)  # 10×2×2 Kuhn box, interior nodes on y = z = 0
    mesh = folded(problem.mesh, (1.0, 0.0, 0.0), (1.9, 0.1, 0.05))
    assert (signed_measures(mesh.points, mesh.cells) > 0).all()
    with pytest.raises(v.TangledMesh, match=r"elements \d+ and \d+ overlap") as info:
        v.validate(replace(problem, mesh=mesh))
    node = int(np.argmin(np.linalg.norm(mesh.points - [1.9, 0.1, 0.05], axis=1)))
    assert any(node in mesh.cells[e] for e in info.value.indices)


def test_facet_shared_by_three_cells_is_rejected():
    # Three triangles on the edge (0, 1): one on one side, two stacked on the other.
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0], [0.5, -1.0], [0.5, -2.0]])
    cells = meshes.orient(points, np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]]))
    with pytest.raises(v.TangledMesh, match=r"shared by 3 or more elements") as info:
        v._check_tangled(points, cells)
    assert info.value.indices == (0, 1, 2)


@pytest.mark.parametrize("name", ["square", "cantilever3d"])
def test_reversed_and_arbitrarily_ordered_valid_meshes_load(name):
    # Node order per cell is a file-format convention: all reversed, or a random
    # permutation per cell, is re-oriented and passes every check, tangle check included.
    problem = cases.build(name, 1)
    cells = problem.mesh.cells
    rng = np.random.default_rng(1)
    permuted = np.take_along_axis(cells, rng.permuted(np.tile(np.arange(cells.shape[1]),
                                                               (len(cells), 1)), axis=1), 1)
    reversed_cells = cells[:, [*range(cells.shape[1] - 2), -1, -2]]  # last two swapped
    assert (signed_measures(problem.mesh.points, reversed_cells) < 0).all()
    assert (signed_measures(problem.mesh.points, permuted) < 0).any()
    for reordered in (reversed_cells, permuted):
        mesh = Mesh(problem.mesh.points, meshes.orient(problem.mesh.points, reordered),
                    problem.mesh.boundaries, problem.mesh.diagonal)
        v.validate(replace(problem, mesh=mesh))


def test_perturbed_meshes_are_not_called_tangled():
    # The strongest perturbation the cases allow keeps every element positive: no fold.
    for name in ("patch2d", "patch3d"):
        v.validate(cases.build(name, 1))
    v.validate(cases.build("cantilever", 1, perturb=0.45, seed=3))


@pytest.mark.parametrize("change,parameter,error", [
    (dict(E=0.0), "E", v.InvalidMaterial),
    (dict(E=-1.0), "E", v.InvalidMaterial),
    (dict(E=float("nan")), "E", v.InvalidMaterial),
    (dict(nu=0.5), "nu", v.InvalidMaterial),
    (dict(nu=-1.0), "nu", v.InvalidMaterial),
    (dict(nu=float("inf")), "nu", v.InvalidMaterial),
    (dict(thickness=0.0), "thickness", v.InvalidMaterial),
    (dict(plane=None), "plane", v.InvalidPlaneMode),
    (dict(plane="stres"), "plane", v.InvalidPlaneMode),
    # not numbers at all (``--param nu=abc`` reaches the builder as a string)
    (dict(nu="abc"), "nu", v.InvalidMaterial),
    (dict(E="200"), "E", v.InvalidMaterial),
    (dict(E=True), "E", v.InvalidMaterial),
    (dict(thickness="1.0"), "thickness", v.InvalidMaterial),
    (dict(rho=None), "rho", v.InvalidMaterial),
])
def test_material_errors_name_the_parameter(square, change, parameter, error):
    problem = replace(square, material=replace(square.material, **change))
    with pytest.raises(error, match=rf"material {parameter} = ") as info:
        v.validate(problem)
    assert info.value.parameter == parameter


def test_plane_mode_in_3d_is_rejected():
    tet = cases.build("tetrahedron", 0)
    with pytest.raises(v.InvalidPlaneMode, match="3D"):
        v.validate(replace(tet, material=Material(E=1.0, nu=0.3, plane="strain")))


def test_density_checked_when_mass_is_asked_for(square):
    problem = replace(square, material=replace(square.material, rho=0.0),
                      compute=("displacement", "mass"))
    with pytest.raises(v.InvalidMaterial, match="rho"):
        v.validate(problem)


def test_unknown_boundary_lists_the_known_ones(square):
    problem = replace(square, dirichlet=(Dirichlet("walll", (0, 1)),))
    with pytest.raises(v.UnknownBoundary, match=r"dirichlet\[0\].*'walll'.*\['loaded', 'wall'\]"):
        v.validate(problem)


def test_empty_boundary(square):
    boundaries = {**square.mesh.boundaries, "loaded": np.zeros((0, 2), dtype=np.int64)}
    with pytest.raises(v.EmptyBoundary, match=r"tractions\[0\].*'loaded'.*empty"):
        v.validate(with_mesh(square, boundaries=boundaries))


def test_facet_indexing_missing_node(square):
    wall = square.mesh.boundaries["wall"].copy()
    wall[1, 0] = 40
    with pytest.raises(v.InvalidFacets, match=r"'wall': facet 1 .*node outside"):
        v.validate(with_mesh(square, boundaries={**square.mesh.boundaries, "wall": wall}))


def test_interior_facet_in_a_group(square):
    # Edge of element 0 that is shared with another element: not on the boundary.
    cells = square.mesh.cells
    interior = geometry.cell_facets(cells)
    keys = geometry.facet_keys(interior, square.mesh.n_nodes)
    _, counts = np.unique(keys, return_counts=True)
    shared = interior[np.isin(keys, np.unique(keys)[counts == 2])][0]
    wall = np.vstack([square.mesh.boundaries["wall"], shared])
    with pytest.raises(v.NotBoundaryFacet, match=rf"'wall'.*facet {len(wall) - 1} "):
        v.validate(with_mesh(square, boundaries={**square.mesh.boundaries, "wall": wall}))


@pytest.mark.parametrize("bad_load,pattern", [
    (lambda p: dict(tractions=(Traction("loaded", np.ones(3)),)), r"tractions\[0\].*shape"),
    (lambda p: dict(body_forces=(BodyForce(np.ones((p.mesh.n_nodes + 1, 2))),)),
     r"body_forces\[0\].*shape"),
    (lambda p: dict(point_loads=(PointLoad(3, np.array([1.0, np.nan])),)),
     r"point_loads\[0\].*node 3"),
])
def test_wrong_shaped_loads(square, bad_load, pattern):
    with pytest.raises(v.InvalidLoad, match=pattern):
        v.validate(replace(square, **bad_load(square)))


def test_non_finite_body_force_names_the_node(square):
    field = np.zeros((square.mesh.n_nodes, 2))
    field[4, 0] = np.inf
    with pytest.raises(v.InvalidLoad, match=r"body_forces\[0\] is not finite at node 4 "):
        v.validate(replace(square, body_forces=(BodyForce(field),)))


def test_dirichlet_values_shape_and_finiteness(square):
    with pytest.raises(v.InvalidLoad, match=r"dirichlet\[0\] values.*shape"):
        v.validate(replace(square, dirichlet=(Dirichlet("wall", (0, 1), np.zeros(2)),)))
    values = np.zeros((square.mesh.n_nodes, 2))
    wall_node = int(square.mesh.boundary_nodes("wall")[1])
    values[wall_node, 1] = np.nan
    with pytest.raises(v.InvalidLoad, match=rf"not finite at node {wall_node} "):
        v.validate(replace(square, dirichlet=(Dirichlet("wall", (0, 1), values),)))
    # NaN off the group is never read (Dirichlet.values: only the group's nodes are read).
    values[:] = 0.0
    values[square.mesh.boundary_nodes("loaded"), :] = np.nan
    v.validate(replace(square, dirichlet=(Dirichlet("wall", (0, 1), values),)))


def test_invalid_components(square):
    with pytest.raises(v.InvalidCondition, match=r"dirichlet\[0\].*components \(2,\)"):
        v.validate(replace(square, dirichlet=(Dirichlet("wall", (2,)),)))


def test_conflicting_dirichlet_values(square):
    boundaries = {**square.mesh.boundaries, "boundary": geometry.boundary_facets(square.mesh.cells)}
    values = np.ones((square.mesh.n_nodes, 2))
    problem = replace(with_mesh(square, boundaries=boundaries),
                      dirichlet=(Dirichlet("wall", (0, 1)), Dirichlet("boundary", (0,), values)))
    with pytest.raises(v.ConflictingDirichlet, match=r"node 0, component 0 \(x\).*dirichlet\[0\].*"
                                                     r"dirichlet\[1\]"):
        v.validate(problem)


def test_probe_outside_the_mesh(square):
    with pytest.raises(v.InvalidProbe, match=r"probe 'far'.*node 999"):
        v.validate(replace(square, probes={"far": Probe(999, 0)}))


# ---- rigid-body motion ------------------------------------------------------------------


def test_wall_fixed_in_x_only_leaves_y_translation_free(square):
    problem = replace(square, dirichlet=(Dirichlet("wall", (0,)),))
    with pytest.raises(v.RigidBodyMotion, match=r"free: translation in y of the mesh") as info:
        v.validate(problem)
    assert "rotation" not in str(info.value)  # x fixed along a vertical wall stops rotation


def test_wall_fixed_in_y_only_leaves_x_translation_and_rotation_free(square):
    with pytest.raises(v.RigidBodyMotion, match=r"translation in x, rotation about z"):
        v.validate(replace(square, dirichlet=(Dirichlet("wall", (1,)),)))


def test_no_dirichlet_leaves_everything_free(square):
    with pytest.raises(v.RigidBodyMotion,
                       match=r"translation in x, translation in y, rotation about z"):
        v.validate(replace(square, dirichlet=()))


def test_single_node_fully_fixed_leaves_rotation_free(square):
    # The Problem contract has no single-node groups in 2D (facets are edges), so the
    # rank test is exercised directly on the constrained dofs (node 4: x and y).
    points, cells = square.mesh.points, square.mesh.cells
    _, free = rigid_modes.free_rigid_body_motions(points, cells, np.array([4, 4]), np.array([0, 1]))
    assert free == {0: ["rotation about z"]}
    _, free = rigid_modes.free_rigid_body_motions(points, cells, np.array([4, 4, 0]),
                                                  np.array([0, 1, 1]))
    assert free == {}  # a second node fixed in y stops the rotation


def test_one_edge_fully_fixed_is_enough(square):
    edge = square.mesh.boundaries["wall"][:1]
    problem = replace(with_mesh(square, boundaries={**square.mesh.boundaries, "pin": edge}),
                      dirichlet=(Dirichlet("pin", (0, 1)),))
    v.validate(problem)


def test_3d_face_fixed_normal_only():
    beam = cases.build("cantilever3d", 0)
    with pytest.raises(v.RigidBodyMotion, match=r"translation in y, translation in z, "
                                                r"rotation about x"):
        v.validate(replace(beam, dirichlet=(Dirichlet("clamped", (0,)),)))


def test_3d_two_nodes_fixed_leave_rotation_about_their_line():
    beam = cases.build("cantilever3d", 0)
    points, cells = beam.mesh.points, beam.mesh.cells
    a, b = 0, len(points) - 1  # opposite corners of the box
    _, free = rigid_modes.free_rigid_body_motions(points, cells, np.repeat([a, b], 3),
                                        np.tile([0, 1, 2], 2))
    (words,) = free.values()
    axis = (points[b] - points[a]) / np.abs(points[b] - points[a]).max()
    assert words == [f"rotation about the axis ({', '.join(f'{x:.2g}' for x in axis)})"]


def test_unconstrained_second_component_is_named(square):
    # Two copies of the square side by side, not connected; only the first is on the wall.
    n = square.mesh.n_nodes
    points = np.vstack([square.mesh.points, square.mesh.points + [10.0, 0.0]])
    cells = np.vstack([square.mesh.cells, square.mesh.cells + n])
    problem = with_mesh(square, points=points, cells=cells)
    with pytest.raises(v.RigidBodyMotion, match=rf"of mesh component 1 \({n} nodes, "
                                                rf"containing node {n}\)") as info:
        v.validate(problem)
    assert info.value.indices == (1,)


def test_1d_needs_one_fixed_node():
    points = np.linspace(0.0, 1.0, 5)[:, None]
    cells = np.stack([np.arange(4), np.arange(1, 5)], axis=1)
    _, free = rigid_modes.free_rigid_body_motions(points, cells, np.array([], dtype=int),
                                        np.array([], dtype=int))
    assert free == {0: ["translation in x"]}
    _, free = rigid_modes.free_rigid_body_motions(points, cells, np.array([0]), np.array([0]))
    assert free == {}


def _write_triangle_file(path, points, cells) -> None:
    """A triangle mesh as a .vtu file, and a description clamping all its boundary."""
    meshio.write(path.with_suffix(".vtu"), meshio.Mesh(points, [("triangle", cells)]))
    path.write_text(f'mesh = "{path.with_suffix(".vtu").name}"\nE = 1.0\nnu = 0.3\n'
                    'plane = "strain"\n[[dirichlet]]\nboundary = "boundary"\n'
                    '[[tractions]]\nboundary = "boundary"\nvalue = [0.0, 1.0]\n')


def test_a_folded_mesh_file_is_rejected_by_the_loader(square, tmp_path):
    # Before: the loader re-oriented the folded triangles and every framework "passed".
    mesh = folded(square.mesh, (1.0, 0.5), (1.7, 0.45))
    _write_triangle_file(tmp_path / "folded.toml", mesh.points, square.mesh.cells)
    with pytest.raises(v.TangledMesh, match=r"elements \d+ and \d+ overlap"):
        cases.load_case(tmp_path / "folded.toml")


def test_mesh_files_with_any_vertex_order_load(square, tmp_path):
    cells = square.mesh.cells
    rng = np.random.default_rng(7)
    orders = {"reversed": cells[:, [0, 2, 1]],
              "shuffled": np.array([rng.permutation(cell) for cell in cells])}
    for name, reordered in orders.items():
        _write_triangle_file(tmp_path / f"{name}.toml", square.mesh.points, reordered)
        problem = cases.load_case(tmp_path / f"{name}.toml")
        assert (signed_measures(problem.mesh.points, problem.mesh.cells) > 0).all(), name


@pytest.mark.parametrize("dim", [2, 3])
def test_facet_sides_agree_with_geometry(dim):
    # The tangle check reads sides from vertex order; on random positively oriented
    # simplices that must equal the sign of the measure of (sorted facet, opposite vertex).
    rng = np.random.default_rng(dim)
    points = rng.normal(size=(100, dim))
    cells = meshes.orient(points, np.array([rng.choice(100, dim + 1, replace=False)
                                            for _ in range(500)]))
    facets = geometry.cell_facets(cells)
    positive = signed_measures(points, np.column_stack([facets, cells.ravel()])) > 0
    np.testing.assert_array_equal(geometry.facet_sides(cells).ravel() == 0, positive)


@pytest.mark.parametrize("dim, n_nodes", [(1, 50), (2, 50), (3, 50), (3, 2**21)])
def test_cell_facet_keys_equal_the_keys_of_the_sorted_facets(dim, n_nodes):
    # The tangle check packs each facet's key from the cell's columns (min, median, max)
    # instead of sorting the rows of cell_facets; the keys, and so the boundary facets the
    # boundary check matches groups against, must be the same (2**21 nodes in 3D: too many
    # to pack into an int64, the raw-bytes keys of facet_keys).
    rng = np.random.default_rng(dim)
    cells = np.array([rng.choice(n_nodes, dim + 1, replace=False) for _ in range(300)])
    expected = geometry.facet_keys(geometry.cell_facets(cells), n_nodes)
    obtained = geometry.cell_facet_keys(cells, n_nodes)
    assert obtained.dtype == expected.dtype
    np.testing.assert_array_equal(obtained, expected)
    rows = rng.choice(len(expected), 20, replace=False)
    for row in rows:
        np.testing.assert_array_equal(geometry.cell_facet(cells, row),
                                      geometry.cell_facets(cells)[row])


def test_folded_mesh_message_names_the_facet_the_two_elements_share(square):
    mesh = folded(square.mesh, (1.0, 0.5), (1.7, 0.45))
    with pytest.raises(v.TangledMesh) as info:
        v.validate(replace(square, mesh=mesh))
    message = str(info.value)
    a, b = (int(e) for e in message.split("elements ")[1].split(" overlap")[0].split(" and "))
    facet = [int(n) for n in message.split("facet (nodes [")[1].split("]")[0].split(", ")]
    assert set(facet) <= set(mesh.cells[a]) and set(facet) <= set(mesh.cells[b])


def test_node_components_label_as_the_node_graph_does():
    # Three separate pieces, numbered out of order, and a node-to-node graph as reference:
    # the same labels (by lowest node), which the rigid-body check names components by.
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(3)
    pieces = [rng.choice(np.arange(k, 60, 3), size=(40, 4)) for k in range(3)]
    cells = np.concatenate(pieces)[rng.permutation(120)]
    graph = sp.coo_matrix((np.ones(3 * len(cells)), (np.repeat(cells[:, 0], 3),
                                                     cells[:, 1:].ravel())), shape=(60, 60))
    expected = connected_components(graph, directed=False)[1]
    np.testing.assert_array_equal(rigid_modes.node_components(cells, 60), expected)
    assert len(set(expected)) >= 3


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_longest_edges_are_the_largest_edge_norms(dim):
    # gathered per coordinate and summed column by column; against np.linalg.norm of every
    # edge: 1e-15 relative, the same three squares summed in another order at most
    rng = np.random.default_rng(dim)
    points = rng.normal(size=(40, dim))
    cells = np.array([rng.choice(40, dim + 1, replace=False) for _ in range(200)])
    expected = np.max([np.linalg.norm(points[cells[:, j]] - points[cells[:, i]], axis=1)
                       for i in range(dim + 1) for j in range(i + 1, dim + 1)], axis=0)
    np.testing.assert_allclose(geometry.longest_edges(points, cells), expected, rtol=1e-15)
