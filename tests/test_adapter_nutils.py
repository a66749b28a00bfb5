"""The Nutils adapter against the oracle: hand-built Problems, every case, patch tests,
node order, iterative solver, isolated path (see tests/framework_contract.py)."""

from __future__ import annotations

import numpy as np
import pytest
from framework_contract import FrameworkContract
from hyperelastic_contract import HyperelasticContract
from test_adapters_crosscheck import problem_named, skip_unless_available

skip_unless_available("nutils")

from femcheck.adapters import get_adapter, nutils_adapter  # noqa: E402 (after the skip: nothing to test without Nutils)


class TestNutils(FrameworkContract):
    adapter, module = "nutils", "nutils"
    mesh_builder = "femcheck.adapters.nutils_adapter:nutils_topology"


class TestNutilsHyperelastic(HyperelasticContract):
    adapter = "nutils"


def test_boundary_groups_are_element_edge_pairs_without_the_opposite_vertex():
    """Each traction facet becomes (element, j) with j the element's one vertex not on it."""
    problem = problem_named("box")
    topology, _ = nutils_adapter.nutils_topology(problem, {"x1": "group0"})
    # the x = 1 face of the 3×3×3 box: 9 squares of 2 triangles
    assert len(topology.boundary["group0"]) == len(problem.mesh.boundaries["x1"]) == 18


def test_a_facet_that_is_not_a_mesh_facet_is_an_error_naming_the_group():
    from dataclasses import replace

    from femcheck.contracts.problem import Mesh

    problem = problem_named("plate-stress")
    boundaries = {**problem.mesh.boundaries, "right": np.array([[0, 6]])}
    broken = replace(problem, mesh=Mesh(problem.mesh.points, problem.mesh.cells, boundaries))
    with pytest.raises(ValueError, match=r"boundary group 'right': facet with nodes \[0, 6\] "
                                         r"is not a mesh facet"):
        nutils_adapter.nutils_topology(broken, {"right": "group0"})


def test_an_unconverged_cg_comes_back_without_numbers():
    """Nutils returns no iterate from a failed CG: the failed Solution holds no displacement."""
    solution = get_adapter("nutils").solve(problem_named("plate-strain"),
                                           {"solver": "iterative", "rtol": 1e-10, "maxiter": 3})
    assert solution.displacement is None and solution.solver.iterations == 3


def test_a_moved_vertex_is_an_error_naming_the_node():
    """Negative test of the coordinate half of the node check: Nutils' geometry with node 3
    moved by 1e-9 is not the Problem's."""
    from dataclasses import replace

    from femcheck.contracts.problem import Mesh

    problem = problem_named("plate-stress")
    points = problem.mesh.points.copy()
    points[3, 0] += 1e-9
    moved = replace(problem, mesh=Mesh(points, problem.mesh.cells, problem.mesh.boundaries))
    topology, geometry = nutils_adapter.nutils_topology(moved, {})
    with pytest.raises(ValueError, match=r"node order mismatch: Problem node 3 is at"):
        basis = topology.basis("std", degree=1)
        nutils_adapter.check_basis_order(problem, topology, geometry, basis)

