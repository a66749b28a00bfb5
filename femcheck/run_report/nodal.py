"""The nodal output of a run: each adapter's displacement as NPZ, and one VTU per case and
level (meshio; for a large mesh femcheck.run_report.vtu) with every adapter's field and
its difference to the oracle, for ParaView; with each the strains and stresses the
harness derives from it (femcheck.strain_stress).
Meshes from LARGE_MESH_NODES nodes are written uncompressed: zlib was most of the report's
time at a million dofs (docs/decisions.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femcheck.oracle import ORACLE
from femcheck.run_report.vtu import write_vtu
from femcheck.runner import CaseLevel, RunResult, file_name_safe
from femcheck.strain_stress import (
    ElementGeometry,
    field_arrays,
    paraview_tensor,
    strain_stress_fields,
)

#: from this many nodes the NPZ and VTU files are stored, not deflated: zlib took 17 of the
#: report's 23 s at 1e6 dofs (338k nodes) and shrinks these float fields ~4x
LARGE_MESH_NODES = 100_000


def write_nodal_results(result: RunResult, folder: Path) -> None:
    """NPZ per (case, level, adapter) and one VTU per (case, level) with all adapters."""
    folder.mkdir(parents=True, exist_ok=True)
    for run in result.runs:
        write_nodal_level(run, folder)


def write_nodal_level(run: CaseLevel, folder: Path) -> None:
    """The NPZ files and the VTU of one case level into the existing ``folder`` (the
    harness writes each as soon as its level is solved)."""
    import meshio

    if run.problem is not None:
        mesh = run.problem.mesh
        compressed = mesh.n_nodes < LARGE_MESH_NODES
        stem = f"{run.case}_L{run.level}"
        point_data, cell_data = {}, {}  # nodal averages of ε, σ; element values of σ
        oracle = run.solutions.get(ORACLE)
        geometry = None  # the mesh's gradients and averaging weights, made once per level
        for name, solution in run.solutions.items():
            if not solution.ok or solution.displacement is None:
                continue
            geometry = geometry or ElementGeometry.of(mesh.points, mesh.cells)
            fields = strain_stress_fields(mesh.points, mesh.cells, solution.displacement,
                                          run.problem.material, geometry)
            # a user's adapter is "module:Class": no ':' in a file name (Windows, zip, scp)
            write_npz(folder / file_name_safe(f"{stem}_{name}.npz"), compressed,
                      points=mesh.points, cells=mesh.cells, displacement=solution.displacement,
                      **field_arrays(fields))
            point_data[f"u_{name}"] = _as_3d(solution.displacement)
            point_data[f"stress_{name}"] = paraview_tensor(fields.nodal_stress, fields.components)
            point_data[f"strain_{name}"] = paraview_tensor(fields.nodal_strain, fields.components)
            point_data[f"von_mises_{name}"] = fields.nodal_von_mises
            cell_data[f"stress_{name}"] = [paraview_tensor(fields.element_stress,
                                                           fields.components)]
            cell_data[f"von_mises_{name}"] = [fields.element_von_mises]
            if oracle is not None and oracle.ok and name != ORACLE:
                difference = solution.displacement - oracle.displacement
                point_data[f"u_{name}_minus_{ORACLE}"] = _as_3d(difference)
        # the VTU needs only its arrays: the last field's element tensors and the mesh's
        # gradients go before meshio copies and encodes (~0.4 GB less peak at 1e6 dofs)
        geometry = fields = None
        if not point_data or mesh.dim == 1:
            return
        cell_type = {2: "triangle", 3: "tetra"}[mesh.dim]
        # Int32 connectivity and offsets (VTK's own id type below 2^31 nodes): 15% of the
        # VTU's bytes and ~20% of its writing time at 1e6 dofs, the same node numbers
        cells = mesh.cells.astype(np.int32) if mesh.n_nodes < 2**31 else mesh.cells
        if compressed:
            meshio.Mesh(_as_3d(mesh.points), [(cell_type, cells)], point_data=point_data,
                        cell_data=cell_data).write(folder / f"{stem}.vtu", compression="zlib")
        else:  # large: the arrays appended raw, 15x faster than meshio's base64 (vtu.py)
            write_vtu(folder / f"{stem}.vtu", _as_3d(mesh.points), cell_type, cells,
                      point_data, {name: values[0] for name, values in cell_data.items()})


def write_npz(path: Path, compressed: bool, **arrays: np.ndarray) -> None:
    """``np.savez_compressed`` or ``np.savez`` (the same file np.load reads)."""
    (np.savez_compressed if compressed else np.savez)(path, **arrays)


def _as_3d(array: np.ndarray) -> np.ndarray:
    """ParaView wants 3-component points and vectors."""
    if array.shape[1] == 3:
        return array
    return np.hstack([array, np.zeros((array.shape[0], 3 - array.shape[1]))])


__all__ = ["LARGE_MESH_NODES", "write_nodal_level", "write_nodal_results", "write_npz"]
