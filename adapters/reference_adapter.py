"""The reference oracle behind the Adapter interface (``reference`` is imported lazily)."""

from __future__ import annotations

from contracts.problem import Problem
from contracts.solution import Solution

from .base import Adapter, module_available


class ReferenceAdapter(Adapter):
    """reference.solve with SuperLU or CG + pyamg; option "dirichlet": lagrange|elimination."""

    name = "reference"
    direct_solvers = ("superlu",)
    iterative_solvers = ("cg+pyamg-sa",)
    distributions = ("numpy", "scipy", "pyamg")
    capabilities = frozenset({
        "dim1", "dim2", "dim3", "plane_strain", "plane_stress", "traction", "body_force",
        "point_load", "nonzero_dirichlet", "consistent_mass", *direct_solvers, *iterative_solvers,
    })

    def available(self) -> tuple[bool, str]:
        return module_available("reference", "reference")

    def solve(self, problem: Problem, options: dict) -> Solution:
        import reference

        solver = self.choose_solver(options, problem.n_dofs, problem.dim)
        # CG needs the SPD eliminated system; the saddle-point (Lagrange) one is indefinite.
        dirichlet = options.get("dirichlet", "lagrange" if solver == "superlu" else "elimination")
        return reference.solve(problem, dirichlet=dirichlet, solver=solver,
                               rtol=float(options.get("rtol", 1e-10)))
