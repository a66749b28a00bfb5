"""The FEniCSx adapter's hyperelastic solve: UFL's ``derivative`` of the strain energy and
dolfinx's NewtonSolver, one load step after another, on the linear run's mesh, loads and
Dirichlet data (``FenicsxRun``).

Π(u) = ∫ h ψ(F) dx with F = I + ∇u (StVK: E = ½(H + Hᵀ + HᵀH), H = ∇u, so small strains
keep their digits; Neo-Hookean: μ/2 (I₁ − 3 − 2 ln J) + λ/2 (ln J)², I₁ = tr FᵀF + 1 in 2D
plane strain); the residual is derivative(Π, u, v) minus λ f (the run's assembled load
vector, point loads included), the Jacobian derivative(residual, u, du). Newton: dolfinx's
NewtonSolver (each linear solve by LU, MUMPS), stopped by the rule every adapter shares
(``hyperelastic_newton.newton_stopped``: ‖r_free‖ ≤ rtol · max(‖λf‖, ‖f_int‖, ‖r_free‖ at
the step's start), rtol = NEWTON_RTOL, option "newton_rtol"), its steps recorded by
``LoadStepRecord`` as the other adapters' are: the reported residual is ‖r_free‖ / that
scale, serial and under MPI (rank 0 gathers the fields into node order and reports).
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.solution import Solution, failed
from femcheck.contracts.solver_choice import NEWTON_RTOL
from femcheck.contracts.validation import constrained_dofs

from ..hyperelastic_newton import newton_stopped
from ..hyperelastic_result import LoadStepRecord
from ..lame import lame_parameters, thickness
from .gather import in_input_order

MAX_ITERATIONS = 50


class NonFiniteResidual(ArithmeticError):
    """A residual with a NaN or an infinity (an element turned inside out by an iterate);
    raised from the NewtonSolver's residual callback, on every rank (the norm is global)."""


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
        self.rtol = float(self.run.options.get("newton_rtol", NEWTON_RTOL))
        self.residuals: list[float] = []  # ‖r_free‖ of the step's iterates so far
        self.energies: list[float] = []
        self.scale = 0.0
        nonlinear = compat.nonlinear_problem(
            residual, self.u, [bc], ufl.derivative(residual, self.u, du), self.run.f,
            lambda: self.load_factor, self.record_iterate)
        # dolfinx's own tests switched off (rtol = atol = 0): record_iterate stops it
        self.newton = compat.newton_solver(self.run.comm, nonlinear, rtol=0.0, atol=0.0,
                                           max_it=MAX_ITERATIONS)

    def total_energy(self) -> float:
        from . import compat

        strain = self.run.comm.allreduce(compat.assemble_scalar(self.energy_form))
        return strain - self.load_factor * self.run.f.dot(compat.petsc_vector(self.u))

    def internal_force(self):
        """f_int(u) = ∂U/∂u over all dofs (reactions included), a PETSc Vec."""
        from petsc4py import PETSc

        from . import compat

        internal = compat.assemble_vector(self.internal_form)
        internal.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        return internal

    def record_iterate(self, residual_vector) -> None:
        """Called with each residual the NewtonSolver assembles: the step's history, and the
        shared stopping rule on it.

        The step's prescribed values are in u before Newton starts (as in the oracle), so
        the Dirichlet rows are zero and ‖r‖ is the oracle's ‖r_free‖ from the first iterate
        on; the scale is the oracle's, max(‖λf‖, ‖f_int‖ over all dofs, ‖r_free‖ at the
        step's start). Once ``newton_stopped`` holds (or the residual stalls at round-off)
        dolfinx is told by its atol, which is infinite then and zero before."""
        residual = float(residual_vector.norm())
        if not np.isfinite(residual):
            raise NonFiniteResidual(f"non-finite residual at load factor {self.load_factor:g}, "
                                    f"Newton iteration {len(self.residuals)}")
        self.residuals.append(residual)
        self.energies.append(float(self.total_energy()))
        self.scale = max(self.load_factor * self.run.f.norm(), self.internal_force().norm(),
                         self.residuals[0])
        stopped = newton_stopped(self.residuals, self.scale, self.rtol)
        self.newton.atol = float("inf") if stopped else 0.0

    def solve_steps(self) -> tuple[LoadStepRecord, str]:
        """Newton at each load step; the record of every equilibrium (on rank 0: the other
        ranks' stays empty) and the failure, if one."""
        from . import compat

        record = LoadStepRecord()
        constrained = constrained_dofs(self.run.problem)[0] if self.run.comm.rank == 0 else None
        for load_factor in self.run.problem.load_steps or (1.0,):
            self.load_factor = float(load_factor)
            self.step_values.x.array[:] = load_factor * self.run.prescribed.x.array
            prescribed = self.run.constrained
            self.u.x.array[prescribed] = self.step_values.x.array[prescribed]
            self.u.x.scatter_forward()
            self.residuals, self.energies = [], []
            try:
                iterations, converged = self.newton.solve(self.u)
            except NonFiniteResidual as error:
                return record, str(error)
            except RuntimeError as error:  # a failed LU
                return record, f"Newton failed at load factor {load_factor:g}: {error}"
            if not converged:
                return record, (f"Newton did not converge at load factor {load_factor:g} in "
                                f"{MAX_ITERATIONS} iterations (residual {self.residuals[-1]:.3e})")
            self.u.x.scatter_forward()
            strain_energy = float(self.run.comm.allreduce(compat.assemble_scalar(self.energy_form)))
            external_work = float(self.load_factor * self.run.f.dot(compat.petsc_vector(self.u)))
            state = self.gather_state()
            if state is not None:
                displacement, residual = state
                record.add(self.load_factor, displacement.ravel(), residual.ravel(), constrained,
                           np.arange(displacement.size).reshape(displacement.shape),
                           int(iterations), strain_energy, external_work, self.residuals,
                           self.energies, self.scale)
        return record, ""

    def gather_state(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(displacement, residual f_int − λf) in input node order on rank 0, None elsewhere."""
        residual = self.internal_force()
        residual.axpy(-self.load_factor, self.run.f)
        dim, n_owned = self.run.problem.dim, self.run.n_owned
        gathered = self.run.comm.gather(
            (self.run.node_of_dof[:n_owned], self.u.x.array[: n_owned * dim].reshape(-1, dim),
             residual.array[: n_owned * dim].reshape(-1, dim)), root=0)
        if self.run.comm.rank != 0:
            return None
        return in_input_order(gathered, self.run.problem.mesh.n_nodes, dim)

    def postprocess_steps(self, result: tuple[LoadStepRecord, str]) -> Solution:
        """Rank 0's Solution of every step; the other ranks' only says that it did not fail
        (the worker writes rank 0's)."""
        from . import compat

        record, failure = result
        name, problem = self.run.adapter.name, self.run.problem
        if failure:
            return failed(name, problem.name, problem.level, failure)
        if self.run.comm.rank != 0:
            return Solution(adapter=name, case=problem.name, level=problem.level,
                            n_ranks=self.run.comm.size)
        solution = record.solution(name, problem, "newton+lu", self.rtol, {}, compat.versions(),
                                   problem.material.law)
        solution.n_ranks = self.run.comm.size
        solution.extra["mesh"] = self.run.source.kind
        return solution
