"""The slab partition handed to dolfinx (adapters/fenicsx/partition.py) and its effect.

Pure parts, checked against brute force: slabs of equal counts across the longest axis,
and each cell's destinations (owner, then the other owners of its facet neighbours). Under
MPI: the FEniCSx solution with slabs is the one with dolfinx's PT-SCOTCH, on both mesh
paths; a partition that lost the ghost layer would give a mesh with doubled interface
nodes and a different solution.
"""

from __future__ import annotations

import numpy as np
import pytest

from femcheck.adapters.fenicsx.partition import SlabPartition
from femcheck.cases.meshes import box, perturb, rectangle

# Identical discretisations solved directly (MUMPS) on two partitions differ by round-off
# only: the orderings differ (tests/test_scale.py measured ≤ 5e-12 between mesh paths).
ROUND_OFF = 1e-10


def test_slabs_cut_the_longest_axis_into_equal_counts():
    mesh = box(12, 3, 2, (0.0, 0.0, 0.0), (6.0, 1.0, 1.0), pattern="kuhn")
    for n_parts in (2, 3, 4):
        slabs = SlabPartition.of(mesh.points, mesh.cells, n_parts)
        assert slabs.axis == 0
        owners = slabs.owners(mesh.points, mesh.cells)
        counts = np.bincount(owners, minlength=n_parts)
        # ties at a cut (the tets of one cube share their position) may shift a few
        # cells: at most one cube layer's 6 · 3 · 2 tets
        assert counts.max() - counts.min() <= 36, counts
        middle_x = mesh.points[mesh.cells, 0].min(axis=1) + mesh.points[mesh.cells, 0].max(axis=1)
        for k in range(n_parts - 1):  # slabs do not interleave
            assert middle_x[owners == k].max() <= middle_x[owners == k + 1].min()


def test_slabs_refuse_more_parts_than_distinct_positions():
    # a cell's position is the middle of its extent along the axis: the 6 tets of a cube
    # share it, so 2 cubes in a row give 2 positions
    mesh = box(2, 1, 1, (0.0, 0.0, 0.0), (2.0, 1.0, 1.0), pattern="kuhn")
    assert SlabPartition.of(mesh.points, mesh.cells, 2) is not None
    assert SlabPartition.of(mesh.points, mesh.cells, 3) is None


def facet_neighbours(cells: np.ndarray) -> list[set[int]]:
    """Brute force: the cells sharing all but one vertex with each cell."""
    vertex_sets = [set(c) for c in cells]
    return [{j for j, other in enumerate(vertex_sets)
             if j != i and len(mine & other) == len(mine) - 1}
            for i, mine in enumerate(vertex_sets)]


@pytest.mark.parametrize("dim, n_parts", [(3, 2), (3, 3), (2, 4)])
def test_destinations_are_the_owner_then_the_neighbours_other_owners(dim, n_parts):
    """Against brute force, on a perturbed mesh (cells of unequal extents), for a shuffled
    share of the cells with their rows in another vertex order, as a rank receives them."""
    grid = (box(6, 2, 2, (0.0, 0.0, 0.0), (3.0, 1.0, 1.0), pattern="kuhn") if dim == 3
            else rectangle(12, 3, 0.0, 3.0, 0.0, 1.0))
    mesh = perturb(grid, 0.3, 4)
    partition = SlabPartition.of(mesh.points, mesh.cells, n_parts)
    owners = partition.owners(mesh.points, mesh.cells)
    neighbours = facet_neighbours(mesh.cells)
    rng = np.random.default_rng(2)
    share = rng.permutation(len(mesh.cells))[: 2 * len(mesh.cells) // 3]
    rows = rng.permuted(mesh.cells[share], axis=1)
    data, offsets = partition.destinations(mesh.points, rows)
    n_ghosted = 0
    for position, i in enumerate(share):
        expected = [owners[i]] + sorted({owners[j] for j in neighbours[i]} - {owners[i]})
        assert data[offsets[position]:offsets[position + 1]].tolist() == expected, i
        n_ghosted += len(expected) > 1
    assert n_ghosted > 0  # the test saw cells on an interface


# -- under MPI: the solution does not depend on the partition -----------------------------------
def assert_same(a, b) -> None:
    from femcheck.compare import max_norm_relative_difference

    assert a.status == b.status == "ok", (a.reason, b.reason)
    differences = {
        "displacement": max_norm_relative_difference(a.displacement, b.displacement),
        "reactions": max_norm_relative_difference(a.reactions, b.reactions),
        "strain_energy": abs(a.strain_energy / b.strain_energy - 1.0),
    }
    assert max(differences.values()) <= ROUND_OFF, differences


@pytest.mark.fenicsx
@pytest.mark.parametrize("native_mesh", [True, False])
def test_slabs_give_the_scotch_solution_on_two_ranks(native_mesh):
    from femcheck.adapters.isolation import run_isolated

    spec = {"factory": "femcheck.cases:build", "args": ["cantilever3d", 1], "kwargs": {}}
    slabs, scotch = (run_isolated("fenicsx", spec, {"solver": "mumps", "partitioner": name,
                                                    "native_mesh": native_mesh},
                                  timeout=300, n_ranks=2) for name in ("slabs", "scotch"))
    assert_same(slabs, scotch)
    assert slabs.n_ranks == scotch.n_ranks == 2
    assert (slabs.extra["partitioner"], scotch.extra["partitioner"]) == ("slabs", "scotch")


@pytest.mark.fenicsx
def test_a_2d_case_on_two_ranks_is_the_serial_solution():
    from femcheck import cases
    from femcheck.adapters import get_adapter
    from femcheck.adapters.isolation import run_isolated

    spec = {"factory": "femcheck.cases:build", "args": ["cantilever", 2], "kwargs": {}}
    parallel = run_isolated("fenicsx", spec, {"solver": "mumps"}, timeout=300, n_ranks=2)
    serial = get_adapter("fenicsx").solve(cases.build("cantilever", 2), {"solver": "mumps"})
    assert_same(parallel, serial)
    assert parallel.extra["partitioner"] == "slabs" and serial.extra["partitioner"] == "scotch"


@pytest.mark.fenicsx
def test_an_unknown_partitioner_is_an_error_naming_it():
    from femcheck import cases
    from femcheck.adapters import get_adapter

    with pytest.raises(ValueError, match="partitioner = 'metis'"):
        get_adapter("fenicsx").solve(cases.build("cantilever", 0), {"partitioner": "metis"})
