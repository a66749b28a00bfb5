"""The reference oracle behind the Adapter interface (``reference`` is imported lazily)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution

from .base import HYPERELASTIC_LAWS, LINEAR_ELASTICITY, Adapter, module_available

if TYPE_CHECKING:
    from femcheck.contracts.dynamic_system import DynamicSystem


class ReferenceAdapter(Adapter):
    """reference.solve with SuperLU or CG + pyamg; option "dirichlet": lagrange|elimination.
    A hyperelastic Problem goes to reference.nonlinear.solve_nonlinear."""

    name = "reference"
    direct_solvers = ("superlu",)
    iterative_solvers = ("cg+pyamg-sa",)
    distributions = ("numpy", "scipy", "pyamg")
    capabilities = LINEAR_ELASTICITY | HYPERELASTIC_LAWS | {
        "dim1", "consistent_mass", *direct_solvers, *iterative_solvers}

    def available(self) -> tuple[bool, str]:
        return module_available("femcheck.reference", "reference")

    def solve(self, problem: Problem, options: dict) -> Solution:
        from femcheck import reference

        if problem.nonlinear:  # Newton's method; option "newton_rtol" (default 1e-12)
            from femcheck.reference.nonlinear import NewtonSettings, solve_nonlinear

            return solve_nonlinear(problem, NewtonSettings(
                rtol=float(options.get("newton_rtol", NewtonSettings.rtol))))
        solver = self.choose_solver(options, problem.n_dofs, problem.dim)
        # CG needs the SPD eliminated system; the saddle-point (Lagrange) one is indefinite.
        dirichlet = options.get("dirichlet", "lagrange" if solver == "superlu" else "elimination")
        return reference.solve(problem, dirichlet=dirichlet, solver=solver,
                               rtol=float(options.get("rtol", 1e-10)))

    def assemble_matrices(self, problem: Problem, damping=None) -> DynamicSystem:
        """The oracle's own assembly (reference.assembly), its lumped mass the slides' d+1 split."""
        from femcheck import reference
        from femcheck.contracts.dynamic_system import DynamicSystem, damping_constants
        from femcheck.contracts.validation import constrained_dofs
        from femcheck.reference.dynamics import damping_matrix

        damping = damping_constants(damping)
        dofs, values = constrained_dofs(problem)
        return DynamicSystem(
            framework=self.name, dim=problem.dim, K=reference.stiffness_matrix(problem),
            M=reference.mass_matrix(problem), M_lumped=reference.mass_matrix(problem, lumped=True),
            C=None if damping is None else damping_matrix(problem, *damping),
            f=reference.external_force(problem), constrained=dofs, prescribed=values)

    def natural_frequencies(self, problem: Problem, n_modes: int = 3, mass: str = "consistent"):
        """The oracle's own eigen solution (reference.modes)."""
        from femcheck.reference.modes import natural_frequencies

        return natural_frequencies(problem, n_modes, mass).omega
