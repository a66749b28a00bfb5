"""VTU files (VTK's XML unstructured grid) with every array appended raw, for large meshes.

meshio, which writes the report's other VTU files, encodes each array as base64 text
inline; for one adapter at 1e6 dofs that took 1.6-1.9 s for 284 MB, against 0.1 s for
199 MB appended raw (``benchmarks/nodal_formats.py``). The layout is VTK's own
(``<AppendedData encoding="raw">``, each block preceded by its UInt64 byte count):
ParaView and meshio read it.
"""

from __future__ import annotations

import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

#: meshio's cell type names → VTK's cell type numbers
VTK_CELL_TYPES = {"line": 3, "triangle": 5, "tetra": 10}
_VTK_TYPES = {"float64": "Float64", "float32": "Float32", "int64": "Int64", "int32": "Int32",
              "uint8": "UInt8"}


def write_vtu(path: Path, points: np.ndarray, cell_type: str, cells: np.ndarray,
              point_data: dict[str, np.ndarray], cell_data: dict[str, np.ndarray]) -> None:
    """One piece of ``cells`` (rows of node indices, one ``cell_type``) on ``points``
    (n, 3), with per-point and per-cell arrays (n,) or (n, components)."""
    n_cells, n_vertices = cells.shape
    blocks: list[np.ndarray] = []

    def data_array(name: str, values: np.ndarray) -> str:
        values = np.ascontiguousarray(values)
        if values.dtype.name not in _VTK_TYPES:
            raise TypeError(f"VTU array {name!r}: dtype {values.dtype} has no VTK type here")
        # a scalar array without NumberOfComponents, as meshio writes it (and reads it (n,))
        components = "" if values.ndim == 1 else f'NumberOfComponents="{values.shape[1]}" '
        offset = sum(8 + block.nbytes for block in blocks)
        blocks.append(values)
        return (f'<DataArray type="{_VTK_TYPES[values.dtype.name]}" Name={quoteattr(name)} '
                f'{components}format="appended" offset="{offset}"/>\n')

    offsets = np.arange(n_vertices, n_vertices * n_cells + 1, n_vertices, dtype=cells.dtype)
    types = np.full(n_cells, VTK_CELL_TYPES[cell_type], dtype=np.uint8)
    head = "".join([
        '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
        f'byte_order="{"LittleEndian" if sys.byteorder == "little" else "BigEndian"}" '
        'header_type="UInt64">\n<UnstructuredGrid>\n',
        f'<Piece NumberOfPoints="{len(points)}" NumberOfCells="{n_cells}">\n',
        "<Points>\n", data_array("Points", points), "</Points>\n",
        "<Cells>\n", data_array("connectivity", cells), data_array("offsets", offsets),
        data_array("types", types), "</Cells>\n",
        "<PointData>\n", *(data_array(k, v) for k, v in point_data.items()), "</PointData>\n",
        "<CellData>\n", *(data_array(k, v) for k, v in cell_data.items()), "</CellData>\n",
        '</Piece>\n</UnstructuredGrid>\n<AppendedData encoding="raw">\n_',
    ])
    with open(path, "wb") as stream:
        stream.write(head.encode())
        for block in blocks:  # native byte order, as byte_order says
            stream.write(np.uint64(block.nbytes).tobytes())
            stream.write(memoryview(block).cast("B"))
        stream.write(b"\n</AppendedData>\n</VTKFile>\n")


__all__ = ["VTK_CELL_TYPES", "write_vtu"]
