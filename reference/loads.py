"""The external force vector f_ext from a Problem's tractions, body forces and point loads.

Tractions and body forces are P1 nodal fields, integrated exactly with the scalar consistent
mass of each facet / element (∫ N_i N_j): an edge gives |e|h/6 [[2,1],[1,2]], a triangle
face |A|/12 [[2,1,1],[1,2,1],[1,1,2]], so a constant traction puts the slides' |edge|·h/2
on each node of an edge (FORMULATION §2). The cross-section factor (h in 2D, A in 1D, 1 in
3D) multiplies both; in 1D a boundary facet is a single node, so a traction there is a
point force t·A. Point loads are added at their node as given.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.problem import Problem, nodal_field
from femcheck.reference import simplex
from femcheck.reference.material import cross_section


def _integrate_p1(points: np.ndarray, simplices: np.ndarray, values: np.ndarray,
                  n_nodes: int) -> np.ndarray:
    """∫ N_i v over the given simplices (any dimension ≤ dim) for a P1 field v, (n_nodes, dim)."""
    vertices = points[simplices]
    local_mass = simplex.scalar_mass(simplex.simplex_measure(vertices), simplices.shape[1])
    local_force = np.einsum("nij,njd->nid", local_mass, values[simplices])
    nodal = np.zeros((n_nodes, values.shape[1]))
    np.add.at(nodal, simplices.ravel(), local_force.reshape(-1, values.shape[1]))
    return nodal


def nodal_loads(problem: Problem) -> np.ndarray:
    """External nodal forces, (n_nodes, dim)."""
    mesh = problem.mesh
    n, dim = mesh.n_nodes, mesh.dim
    factor = cross_section(problem.material, dim)
    force = np.zeros((n, dim))
    for traction in problem.tractions:  # loops over load records, not elements
        facets = np.asarray(mesh.boundaries[traction.boundary], dtype=np.int64)
        facets = facets.reshape(facets.shape[0], -1)
        values = nodal_field(traction.values, n, dim)
        force += factor * _integrate_p1(mesh.points, facets, values, n)
    for body in problem.body_forces:
        values = nodal_field(body.values, n, dim)
        force += factor * _integrate_p1(mesh.points, mesh.cells, values, n)
    for load in problem.point_loads:
        force[load.node] += np.asarray(load.force, dtype=float)
    return force


def external_force(problem: Problem) -> np.ndarray:
    """f_ext as a flat node-major vector (n_dofs,)."""
    return nodal_loads(problem).ravel()
