"""The FEniCSx adapter's hyperelastic solve: UFL's ``derivative`` of the strain energy and
dolfinx's NewtonSolver, one load step after another, on the linear run's mesh, loads and
Dirichlet data (``FenicsxRun``).

Π(u) = ∫ h ψ(F) dx with F = I + ∇u (StVK: E = ½(H + Hᵀ + HᵀH), H = ∇u, so small strains
keep their digits; Neo-Hookean: μ/2 (I₁ − 3 − 2 ln J) + λ/2 (ln J)², I₁ = tr FᵀF + 1 in 2D
plane strain); the residual is derivative(Π, u, v) minus λ f (the run's assembled load
vector, point loads included), the Jacobian derivative(residual, u, du). Newton: dolfinx's
"residual" criterion, ‖r‖ ≤ rtol‖r₀‖ or ‖r‖ ≤ atol, rtol = 1e-12 (option "newton_rtol"),
atol = rtol·max(λ‖f‖, ‖f_int‖ at the step's start), each linear solve by LU (MUMPS).
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.solution import LoadStep, Solution, SolverInfo, failed, newton_order
from femcheck.contracts.solver_choice import NEWTON_RTOL

from ..lame import lame_parameters, thickness
from .gather import in_input_order

MAX_ITERATIONS = 50


def strain_energy_density(law: str, u, lam, mu, dim: int):
    """ψ(F) of ``law`` for the displacement Function u, as a UFL expression."""
    import ufl

    H = ufl.grad(u)
    if law == "stvk":
        E = 0.5 * (H + H.T + H.T * H)
        return 0.5 * lam * ufl.tr(E) ** 2 + mu * ufl.inner(E, E)
    if law == "neo_hookean":
        F = ufl.Identity(dim) + H
        log_J = ufl.ln(ufl.det(F))
        I1 = ufl.tr(F.T * F) + (3 - dim)  # plane strain: C₃₃ = 1
        return 0.5 * mu * (I1 - 3 - 2 * log_J) + 0.5 * lam * log_J ** 2
    raise ValueError(f"fenicsx: no hyperelastic law {law!r}")


class FenicsxHyperelasticRun:
    """Newton's method at each load step on a FenicsxRun's mesh, loads and Dirichlet data
    (its mesh and assembly phases run as in the linear solve)."""

    def __init__(self, run):
        self.run = run

    def solution(self) -> Solution:
        self.run.timed("mesh", self.run.build_mesh)
        self.run.timed("assembly", self.run.assemble)
        self.run.timed("assembly_nonlinear", self.assemble_nonlinear)
        result = self.run.timed("solve", self.solve_steps)
        solution = self.run.timed("postprocess", lambda: self.postprocess_steps(result))
        solution.timings = self.run.timings
        return solution

    def assemble_nonlinear(self) -> None:
        import dolfinx.fem
        import ufl
        from petsc4py import PETSc

        from . import compat

        problem, dim = self.run.problem, self.run.problem.dim
        lam, mu = lame_parameters(problem.material, dim)
        h = thickness(problem.material, dim)
        lam_c, mu_c, h_c = (dolfinx.fem.Constant(self.run.mesh, PETSc.ScalarType(x))
                            for x in (lam, mu, h))
        self.u = dolfinx.fem.Function(self.run.V)
        v, du = ufl.TestFunction(self.run.V), ufl.TrialFunction(self.run.V)
        psi = strain_energy_density(problem.material.law, self.u, lam_c, mu_c, dim)
        energy = h_c * psi * ufl.dx
        residual = ufl.derivative(energy, self.u, v)
        self.energy_form = compat.form(energy)
        self.internal_form = compat.form(residual)
        self.step_values = dolfinx.fem.Function(self.run.V)
        bc = compat.dirichletbc(self.step_values, self.run.constrained, self.run.V)
        self.load_factor = 0.0
        self.history: list[tuple[float, float]] = []
        rtol = float(self.run.options.get("newton_rtol", NEWTON_RTOL))
        self.rtol = rtol
        nonlinear = compat.nonlinear_problem(
            residual, self.u, [bc], ufl.derivative(residual, self.u, du), self.run.f,
            lambda: self.load_factor, self.record_iterate)
        self.newton = compat.newton_solver(self.run.comm, nonlinear, rtol=rtol,
                                           atol=rtol * self.run.f.norm(), max_it=MAX_ITERATIONS)

    def total_energy(self) -> float:
        from . import compat

        strain = self.run.comm.allreduce(compat.assemble_scalar(self.energy_form))
        return strain - self.load_factor * self.run.f.dot(compat.petsc_vector(self.u))

    def record_iterate(self, residual_vector) -> None:
        """Called with each residual the NewtonSolver assembles: the history of a step.

        It also keeps the stopping rule the oracle's: ‖r‖ ≤ rtol·max(‖λf‖, ‖∇U(u)‖ over all
        dofs, ‖r₀‖) at the current iterate. With only ‖λf‖ in the first step (no previous
        equilibrium) the bar lay below round-off wherever the internal forces dwarf the load
        (a slender beam's clamp couple): Newton stalled at ~2e-11‖f‖ and failed at small loads.
        And the oracle's round-off rule: a residual below 1e-8·scale that no longer halves has
        reached its floor (UFL's Neo-Hookean residual floors at ~4e-12 of its scale in 3D,
        above the rtol), so the iterate is accepted (reference.nonlinear.newton)."""
        from petsc4py import PETSc

        from . import compat

        residual = float(residual_vector.norm())
        self.history.append((residual, float(self.total_energy())))
        internal = compat.assemble_vector(self.internal_form)
        internal.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        scale = max(self.load_factor * self.run.f.norm(), internal.norm(), self.history[0][0])
        self.newton.atol = self.rtol * scale
        if len(self.history) >= 3:
            previous = self.history[-2][0]
            if previous <= 1e-8 * scale and residual > 0.5 * previous:
                self.newton.atol = 2.0 * residual

    def solve_steps(self):
        from petsc4py import PETSc

        from . import compat

        steps, states, failure = [], [], ""
        for load_factor in self.run.problem.load_steps or (1.0,):
            self.load_factor = float(load_factor)
            self.step_values.x.array[:] = load_factor * self.run.prescribed.x.array
            self.history = []
            # the oracle's force scale: the load, or the internal forces (reactions included)
            # of the last equilibrium, which after the first step are far larger than r₀
            internal = compat.assemble_vector(self.internal_form)
            internal.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            self.newton.atol = self.rtol * max(load_factor * self.run.f.norm(), internal.norm())
            try:
                iterations, converged = self.newton.solve(self.u)
            except RuntimeError as error:  # a NaN residual (inverted element) or a failed LU
                iterations, converged, failure = 0, False, str(error)
            if not converged or not np.all(np.isfinite(self.u.x.array)):
                failure = (f"Newton did not converge at load factor {load_factor:g}"
                           + (f": {failure}" if failure else f" in {MAX_ITERATIONS} iterations"))
                break
            self.u.x.scatter_forward()
            residuals = [r for r, _ in self.history]
            steps.append(LoadStep(
                load_factor=self.load_factor, iterations=int(iterations),
                strain_energy=float(self.run.comm.allreduce(
                    compat.assemble_scalar(self.energy_form))),
                external_work=float(self.load_factor * self.run.f.dot(compat.petsc_vector(self.u))),
                residuals=residuals, energies=[e for _, e in self.history],
                order=newton_order(residuals, max(residuals[0], self.run.f.norm()))))
            states.append(self.gather_state())
        return steps, states, failure

    def gather_state(self):
        """(displacement, reactions) in input node order on rank 0 (None elsewhere)."""
        from petsc4py import PETSc

        from . import compat

        internal = compat.assemble_vector(self.internal_form)
        internal.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        internal.axpy(-self.load_factor, self.run.f)
        dim, n_owned = self.run.problem.dim, self.run.n_owned
        reactions = np.zeros(n_owned * dim)
        owned = self.run.constrained[self.run.constrained < n_owned * dim]
        reactions[owned] = internal.array[owned]
        gathered = self.run.comm.gather(
            (self.run.node_of_dof[:n_owned], self.u.x.array[: n_owned * dim].reshape(-1, dim),
             reactions.reshape(-1, dim)), root=0)
        if self.run.comm.rank != 0:
            return None
        return in_input_order(gathered, self.run.problem.mesh.n_nodes, dim)

    def postprocess_steps(self, result) -> Solution:
        from . import compat

        steps, states, failure = result
        name, problem = self.run.adapter.name, self.run.problem
        if failure:
            return failed(name, problem.name, problem.level, failure)
        solution = Solution(
            adapter=name, case=problem.name, level=problem.level,
            strain_energy=steps[-1].strain_energy, external_work=steps[-1].external_work,
            solver=SolverInfo(name="newton+lu", iterations=sum(s.iterations for s in steps),
                              residual=steps[-1].residuals[-1] / max(steps[-1].residuals[0],
                                                                     1e-300),
                              converged=True, rtol=self.rtol),
            n_dofs=problem.n_dofs, n_ranks=self.run.comm.size, versions=compat.versions(),
            extra={"mesh": self.run.source.kind, "law": problem.material.law}, steps=steps)
        if self.run.comm.rank == 0:
            solution.step_displacements = np.stack([u for u, _ in states])
            solution.step_reactions = np.stack([r for _, r in states])
            solution.displacement = solution.step_displacements[-1]
            solution.reactions = solution.step_reactions[-1]
        return solution

