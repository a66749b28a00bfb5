"""cases.meshes.side_groups finds the side facets plane by plane: the very arrays the
straightforward way gives (all boundary facets, then grouped by their midpoints)."""

import numpy as np
import pytest

from femcheck.cases.meshes import box, group_facets, rectangle, side_groups
from femcheck.contracts.geometry import boundary_facets


def by_boundary_facets(points: np.ndarray, cells: np.ndarray) -> dict[str, np.ndarray]:
    """The test oracle: every boundary facet (facet matching), grouped by midpoint plane."""
    facets = boundary_facets(cells, len(points))
    low, high = points.min(axis=0), points.max(axis=0)
    tol = 1e-12 * float(np.max(high - low))
    predicates = {}
    for axis in range(points.shape[1]):
        for side, value in (("min", low[axis]), ("max", high[axis])):
            predicates[f"{'xyz'[axis]}{side}"] = (
                lambda x, axis=axis, value=value: np.abs(x[:, axis] - value) <= tol)
    return {**group_facets(points, facets, predicates), "boundary": facets}


MESHES = {
    "rectangle right": rectangle(5, 3, 0.0, 2.0, -1.0, 0.5),
    "rectangle left": rectangle(4, 4, diagonal="left"),
    "box kuhn": box(4, 3, 2, (0.0, -0.5, -0.5), (3.0, 0.5, 0.5)),
    "box five": box(3, 3, 2, pattern="five"),
}


@pytest.mark.parametrize("name", MESHES)
def test_the_same_facets_in_the_same_order(name):
    mesh = MESHES[name]
    fast = side_groups(mesh.points, mesh.cells)
    expected = by_boundary_facets(mesh.points, mesh.cells)
    assert fast.keys() == expected.keys()
    for group in expected:
        np.testing.assert_array_equal(fast[group], expected[group], err_msg=group)
