"""The reference oracle: a hand-written P1 linear-elasticity solver in the slides' notation.

It implements the slides' formulation (../shared/FORMULATION.md beside the checkout: Hirai's
triangles and tetrahedra, the ETH rod, Lagrange-multiplier and elimination Dirichlet
conditions), vectorised over elements.

Public API:
    solve(problem, dirichlet="lagrange", solver="auto", rtol=1e-10) -> Solution
    error_norms(problem, displacement, degree=6) -> {"l2", "h1", "energy", "*_exact"}
    stiffness_matrix, partial_connection_matrices, mass_matrix (scipy CSR, node-major dofs)
    external_force(problem) -> (n_dofs,)
    lame_parameters, plane_stress_lambda, effective_lame
"""

from femcheck.reference.assembly import mass_matrix, partial_connection_matrices, stiffness_matrix
from femcheck.reference.errors import error_norms
from femcheck.reference.loads import external_force, nodal_loads
from femcheck.reference.material import effective_lame, lame_parameters, plane_stress_lambda
from femcheck.reference.solve import solve

__all__ = [
    "effective_lame",
    "error_norms",
    "external_force",
    "lame_parameters",
    "mass_matrix",
    "nodal_loads",
    "partial_connection_matrices",
    "plane_stress_lambda",
    "solve",
    "stiffness_matrix",
]
