"""Writing P1 meshes with named boundary groups as gmsh 2.2 files (via meshio), the form
``cases.mesh_file`` reads back: the examples' meshes and ``femcheck init``'s come from here."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np


def write_gmsh(path: Path, points: np.ndarray, cells: np.ndarray,
               groups: dict[str, np.ndarray], binary: bool = False) -> None:
    """Cells (triangles or tetrahedra) and named facet groups as gmsh physical groups
    (``binary``: gmsh's binary form, about half the size of the text)."""
    dim = cells.shape[1] - 1
    facet_type, cell_type = {2: ("line", "triangle"), 3: ("triangle", "tetra")}[dim]
    blocks, physical, field_data = [(cell_type, cells)], [np.full(len(cells), 1)], {}
    field_data["domain"] = np.array([1, dim])
    for tag, (name, facets) in enumerate(groups.items(), start=2):
        blocks.append((facet_type, facets))
        physical.append(np.full(len(facets), tag))
        field_data[name] = np.array([tag, dim - 1])
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    mesh = meshio.Mesh(points, blocks, cell_data={"gmsh:physical": physical,
                                                  "gmsh:geometrical": physical},
                       field_data=field_data)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    meshio.write(path, mesh, file_format="gmsh22", binary=binary)
