"""Mesh files for the mesh-file case tests: a gmsh rectangle with tagged boundary lines."""

from __future__ import annotations

import meshio
import numpy as np

from femcheck.cases import meshes


def write_gmsh_rectangle(path, nx=6, ny=3):
    """A rectangle of triangles plus gmsh-tagged boundary lines "left" (1) and "right" (2)."""
    grid = meshes.rectangle(nx, ny, 0.0, 3.0, 0.0, 1.0, diagonal="alternating")
    left, right = grid.boundaries["xmin"], grid.boundaries["xmax"]
    lines = np.vstack([left, right])
    tags = np.concatenate([np.full(len(left), 1), np.full(len(right), 2)])
    points3 = np.column_stack([grid.points, np.zeros(grid.n_nodes)])
    mesh = meshio.Mesh(points3, [("triangle", grid.cells), ("line", lines)],
                       cell_data={"gmsh:physical": [np.full(grid.n_cells, 3), tags],
                                  "gmsh:geometrical": [np.full(grid.n_cells, 1), tags]},
                       field_data={"left": np.array([1, 1]), "right": np.array([2, 1]),
                                   "domain": np.array([3, 2])})
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    return grid
