"""External loads: exact integration of P1 traction and body-force fields."""

import numpy as np
import pytest

from femcheck.contracts.problem import BodyForce, Material, Mesh, PointLoad, Problem, Traction
from femcheck.reference import nodal_loads
from femcheck.reference.samples import box_mesh, rectangle_mesh

H = 0.4


def test_linear_traction_on_one_edge_is_the_consistent_edge_matrix():
    """Node a of edge ab gets |e|h(2t_a + t_b)/6, node b |e|h(t_a + 2t_b)/6."""
    points = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    mesh = Mesh(points, np.array([[0, 1, 2]]), {"hyp": np.array([[1, 2]])})
    t = np.array([[0.0, 0.0], [1.0, -2.0], [3.0, 0.5]])
    problem = Problem("edge", 0, mesh, Material(E=1.0, nu=0.3, plane="stress", thickness=H),
                      tractions=(Traction("hyp", t),))
    f = nodal_loads(problem)
    length = 5.0
    np.testing.assert_allclose(f[1], length * H * (2 * t[1] + t[2]) / 6, rtol=1e-14)
    np.testing.assert_allclose(f[2], length * H * (t[1] + 2 * t[2]) / 6, rtol=1e-14)
    assert np.all(f[0] == 0.0)


def test_constant_loads_sum_to_load_times_measure():
    mesh = box_mesh(2, 3, 2, lengths=(1.0, 1.5, 0.5), jitter=0.25, seed=13)
    t, g, p = np.array([0.2, -1.0, 0.3]), np.array([0.0, 0.0, -9.8]), np.array([1.0, 2.0, 3.0])
    problem = Problem("box", 0, mesh, Material(E=1.0, nu=0.3),
                      tractions=(Traction("back", t),), body_forces=(BodyForce(g),),
                      point_loads=(PointLoad(3, p),))
    # face z = 0.5 has area 1.5; volume 0.75; sums of O(1) terms: 1e-13 relative
    np.testing.assert_allclose(nodal_loads(problem).sum(axis=0), 1.5 * t + 0.75 * g + p, rtol=1e-13)


def test_2d_loads_carry_the_thickness_but_point_loads_do_not():
    mesh = rectangle_mesh(3, 2, lengths=(2.0, 1.0), jitter=0.2, seed=14)
    t, g, p = np.array([0.0, -1.0]), np.array([0.5, 0.0]), np.array([0.1, 0.1])
    problem = Problem("rect", 0, mesh, Material(E=1.0, nu=0.3, plane="strain", thickness=H),
                      tractions=(Traction("top", t),), body_forces=(BodyForce(g),),
                      point_loads=(PointLoad(0, p),))
    np.testing.assert_allclose(nodal_loads(problem).sum(axis=0), 2.0 * H * t + 2.0 * H * g + p,
                               rtol=1e-13)


def test_linear_body_force_integrates_exactly():
    """∫ x dV over the unit cube = 1/2 for f = (x, 0, 0); a P1 field is integrated exactly."""
    mesh = box_mesh(2, 2, 2, jitter=0.25, seed=15)
    field = np.column_stack([mesh.points[:, 0], np.zeros((mesh.n_nodes, 2))])
    problem = Problem("box", 0, mesh, Material(E=1.0, nu=0.3), body_forces=(BodyForce(field),))
    assert nodal_loads(problem).sum(axis=0) == pytest.approx([0.5, 0.0, 0.0], abs=1e-14)
