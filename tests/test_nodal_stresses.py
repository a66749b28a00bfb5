"""Strains and stresses in the nodal output (NPZ and VTU) of a run, derived by the harness
from each adapter's displacement (femcheck.strain_stress)."""

from __future__ import annotations

import numpy as np
import pytest

from femcheck import cases
from femcheck.harness import run_suite
from femcheck.runner import Selection
from femcheck.strain_stress import PARAVIEW_TENSOR_ORDER

# Two codes whose displacements agree to 1e-10 of the largest one give element stresses
# that agree to about that × (|u|_max / h) / |σ|_max, the gradient's amplification: below
# 10 on these coarse meshes, so 1e-9 of the largest stress, and round-off stays far below.
STRESS_AGREEMENT = 1e-9


@pytest.fixture(scope="module")
def nodal(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("nodal")
    run_suite(Selection(cases=["square", "cantilever"], adapters=["reference", "skfem"],
                        levels=[1]),
              report_dir=tmp_path / "report", cache_dir=tmp_path / "cache",
              baseline_dir=tmp_path / "baselines", quiet=True)
    return tmp_path / "report" / "nodal"


def test_the_npz_holds_element_and_nodal_strains_stresses_and_von_mises(nodal):
    data = np.load(nodal / "square_L1_skfem.npz")
    n_nodes, n_cells = len(data["points"]), len(data["cells"])
    assert list(data["tensor_components"]) == ["xx", "yy", "zz", "xy"]
    for key, rows in (("element_strain", n_cells), ("element_stress", n_cells),
                      ("nodal_strain", n_nodes), ("nodal_stress", n_nodes)):
        assert data[key].shape == (rows, 4), key
    xx, yy, zz, xy = data["element_stress"].T
    expected = np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3 * xy**2)
    np.testing.assert_allclose(data["element_von_mises"], expected, rtol=1e-12)
    # square is plane strain: ε_zz = 0 and σ_zz = ν(σ_xx + σ_yy)
    assert np.all(data["element_strain"][:, 2] == 0.0)
    nu = cases.build("square", 1).material.nu
    np.testing.assert_allclose(zz, nu * (xx + yy), rtol=1e-12, atol=1e-12 * np.abs(xx).max())


def test_plane_stress_has_no_out_of_plane_stress_but_an_out_of_plane_strain(nodal):
    data = np.load(nodal / "cantilever_L1_reference.npz")
    assert np.all(data["element_stress"][:, 2] == 0.0)
    assert np.abs(data["element_strain"][:, 2]).max() > 0.0


@pytest.mark.parametrize("case", ["square", "cantilever"])
def test_two_codes_that_agree_give_the_same_stresses(nodal, case):
    mine = np.load(nodal / f"{case}_L1_skfem.npz")["element_stress"]
    oracle = np.load(nodal / f"{case}_L1_reference.npz")["element_stress"]
    scale = np.abs(oracle).max()
    assert np.abs(mine - oracle).max() <= STRESS_AGREEMENT * scale


def test_the_vtu_carries_paraview_tensors_point_and_cell_wise(nodal):
    import meshio

    mesh = meshio.read(nodal / "square_L1.vtu")
    data = np.load(nodal / "square_L1_skfem.npz")
    components = list(data["tensor_components"])
    stress = mesh.point_data["stress_skfem"]
    assert stress.shape == (len(data["points"]), 6)
    for k, name in enumerate(PARAVIEW_TENSOR_ORDER):
        expected = data["nodal_stress"][:, components.index(name)] if name in components else 0
        np.testing.assert_array_equal(stress[:, k], expected)
    np.testing.assert_array_equal(mesh.point_data["von_mises_skfem"], data["nodal_von_mises"])
    np.testing.assert_array_equal(mesh.cell_data["von_mises_reference"][0],
                                  np.load(nodal / "square_L1_reference.npz")["element_von_mises"])
    # the connectivity is written as Int32 (VTK's id type), the same node numbers
    assert 'type="Int32" Name="connectivity"' in (nodal / "square_L1.vtu").read_text()
    np.testing.assert_array_equal(mesh.cells_dict["triangle"], data["cells"])


def test_a_large_mesh_is_written_stored_with_the_same_arrays(nodal, tmp_path, monkeypatch):
    """From LARGE_MESH_NODES nodes the NPZ and VTU are not deflated (zlib dominated the
    report at 1e6 dofs): the same arrays, bit for bit, in uncompressed files."""
    import zipfile

    import meshio

    from femcheck.contracts.solution import Solution
    from femcheck.run_report import nodal as nodal_output
    from femcheck.runner import CaseLevel, RunResult

    problem = cases.build("square", 1)
    npz = np.load(nodal / "square_L1_skfem.npz")
    solution = Solution(adapter="skfem", case="square", level=1,
                        displacement=npz["displacement"], strain_energy=1.0)
    result = RunResult(selection=None, runs=[CaseLevel("square", 1, problem,
                                                       {"skfem": solution})],
                       rows=[], convergence=[], checks=[], environment={}, duration=0.0)
    monkeypatch.setattr(nodal_output, "LARGE_MESH_NODES", problem.mesh.n_nodes)
    nodal_output.write_nodal_results(result, tmp_path)
    with zipfile.ZipFile(tmp_path / "square_L1_skfem.npz") as archive:
        assert {entry.compress_type for entry in archive.infolist()} == {zipfile.ZIP_STORED}
    with zipfile.ZipFile(nodal / "square_L1_skfem.npz") as archive:  # the small mesh's
        assert {entry.compress_type for entry in archive.infolist()} == {zipfile.ZIP_DEFLATED}
    stored = np.load(tmp_path / "square_L1_skfem.npz")
    assert sorted(stored.files) == sorted(npz.files)
    for key in npz.files:
        np.testing.assert_array_equal(stored[key], npz[key])
    assert 'compressor=' not in (tmp_path / "square_L1.vtu").read_text(errors="ignore")[:2000]
    assert 'compressor=' in (nodal / "square_L1.vtu").read_text(errors="ignore")[:2000]
    # the large mesh's VTU is appended raw (femcheck.run_report.vtu), read by meshio
    assert 'encoding="raw"' in (tmp_path / "square_L1.vtu").read_text(errors="ignore")[:4000]
    raw = meshio.read(tmp_path / "square_L1.vtu")
    np.testing.assert_array_equal(raw.point_data["u_skfem"],
                                  nodal_output._as_3d(npz["displacement"]))
    np.testing.assert_array_equal(raw.points, nodal_output._as_3d(npz["points"]))
    np.testing.assert_array_equal(raw.cells_dict["triangle"], npz["cells"])
    np.testing.assert_array_equal(raw.cell_data["von_mises_skfem"][0], npz["element_von_mises"])
    np.testing.assert_array_equal(raw.cell_data["stress_skfem"][0][:, 0],
                                  npz["element_stress"][:, 0])


def test_a_raw_vtu_reads_back_as_meshio_reads_its_own(tmp_path):
    """write_vtu against meshio's writer, both read by meshio: the same points, cells and
    arrays, bit for bit (tetrahedra, vectors, tensors, scalars; Int32 and Int64 cells)."""
    import meshio

    from femcheck.run_report.vtu import write_vtu

    mesh = cases.build("cantilever3d", 0).mesh
    rng = np.random.default_rng(1)
    point_data = {"u": rng.random((mesh.n_nodes, 3)), "s": rng.random(mesh.n_nodes)}
    cell_data = {"stress": rng.random((mesh.n_cells, 6)), "vm": rng.random(mesh.n_cells)}
    for cells in (mesh.cells.astype(np.int32), mesh.cells.astype(np.int64)):
        write_vtu(tmp_path / "raw.vtu", mesh.points, "tetra", cells, point_data, cell_data)
        meshio.Mesh(mesh.points, [("tetra", cells)], point_data=point_data,
                    cell_data={k: [v] for k, v in cell_data.items()}).write(tmp_path / "m.vtu")
        raw, own = meshio.read(tmp_path / "raw.vtu"), meshio.read(tmp_path / "m.vtu")
        np.testing.assert_array_equal(raw.points, own.points)
        np.testing.assert_array_equal(raw.cells_dict["tetra"], own.cells_dict["tetra"])
        for name in point_data:
            np.testing.assert_array_equal(raw.point_data[name], own.point_data[name])
        for name in cell_data:
            np.testing.assert_array_equal(raw.cell_data[name][0], own.cell_data[name][0])


def test_a_raw_vtu_refuses_an_array_vtk_cannot_hold(tmp_path):
    from femcheck.run_report.vtu import write_vtu

    mesh = cases.build("cantilever3d", 0).mesh
    with pytest.raises(TypeError, match="'flags'.*complex128"):
        write_vtu(tmp_path / "raw.vtu", mesh.points, "tetra", mesh.cells,
                  {"flags": np.zeros(mesh.n_nodes, dtype=complex)}, {})


@pytest.mark.parametrize("name, params", [("square", {}), ("cantilever", {"plane": "stress"}),
                                          ("cantilever3d", {"perturb": 0.2})])
def test_fields_from_a_shared_geometry_equal_the_oracles_formulas(name, params):
    # The report's fields use one ElementGeometry per level (gradients summed vertex by
    # vertex, the averaging matrix built column-wise); they must equal the oracle's own
    # displacement gradients and a measure-weighted average written out node by node.
    # 1e-14 relative: the same sums of four or three terms, at most in another order.
    from femcheck.contracts.geometry import signed_measures
    from femcheck.reference.postprocess import displacement_gradients
    from femcheck.strain_stress import (
        ElementGeometry,
        strain_stress_fields,
        strain_tensors,
        stress_tensors,
    )

    problem = cases.build(name, 1, **params)
    points, cells = problem.mesh.points, problem.mesh.cells
    u = np.random.default_rng(7).normal(size=points.shape)
    geometry = ElementGeometry.of(points, cells)
    gradient = displacement_gradients(points, cells, u)
    np.testing.assert_allclose(geometry.displacement_gradients(u), gradient,
                               rtol=1e-14, atol=1e-14 * np.abs(gradient).max())
    strain = strain_tensors(gradient, problem.material)
    stress = stress_tensors(strain, problem.material)
    measure = np.abs(signed_measures(points, cells))
    expected = np.zeros((len(points), stress.shape[1]))
    weight = np.zeros(len(points))
    for cell, value, size in zip(cells, stress, measure):
        expected[cell] += size * value
        weight[cell] += size
    expected /= weight[:, None]
    for fields in (strain_stress_fields(points, cells, u, problem.material, geometry),
                   strain_stress_fields(points, cells, u, problem.material)):
        scale = np.abs(stress).max()
        np.testing.assert_allclose(fields.element_stress, stress, rtol=1e-14, atol=1e-14 * scale)
        np.testing.assert_allclose(fields.nodal_stress, expected, rtol=1e-13, atol=1e-13 * scale)


@pytest.mark.parametrize("name", ["cantilever3d", "square"])
def test_fields_computed_in_chunks_side_by_side_are_the_same_bits(name, monkeypatch):
    """From PARALLEL_MIN_CELLS cells the element geometry and fields are computed in
    chunks, in threads: each element's values alone, so bit for bit those of one pass."""
    from femcheck import strain_stress

    problem = cases.build(name, 1)
    mesh = problem.mesh
    displacement = np.random.default_rng(3).random((mesh.n_nodes, mesh.dim))
    fields = {}
    for limit in (10**9, 7):  # one pass; then chunks of ≥ 7 cells, one per core
        monkeypatch.setattr(strain_stress, "PARALLEL_MIN_CELLS", limit)
        geometry = strain_stress.ElementGeometry.of(mesh.points, mesh.cells)
        fields[limit] = (geometry, strain_stress.strain_stress_fields(
            mesh.points, mesh.cells, displacement, problem.material, geometry))
    (one_geometry, one), (chunked_geometry, chunked) = fields.values()
    np.testing.assert_array_equal(chunked_geometry.gradients, one_geometry.gradients)
    assert (chunked_geometry.spread != one_geometry.spread).nnz == 0
    for field in ("element_strain", "element_stress", "element_von_mises", "nodal_strain",
                  "nodal_stress", "nodal_von_mises"):
        np.testing.assert_array_equal(getattr(chunked, field), getattr(one, field))
