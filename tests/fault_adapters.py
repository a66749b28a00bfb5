"""Adapters with one deliberate, realistic mistake each, for the harness's negative tests.

Each runs the real scikit-fem adapter and then makes exactly one error a user could make
when wiring up a framework; the harness must fail the cross-check and say what it looks
like.
"""

import numpy as np

from femcheck.adapters.skfem_adapter import SkfemAdapter


class WrongPlaneModeAdapter(SkfemAdapter):
    """Solves every 2D problem in the other plane mode (stress ↔ strain)."""

    name = "wrong-plane"

    def solve(self, problem, options):
        other = {"stress": "strain", "strain": "stress"}[problem.material.plane]
        return super().solve(problem, {**options, "plane": other})


class CauchyStrainAdapter(SkfemAdapter):
    """Answers a hyperelastic Problem with the linear model (Cauchy strain, K u = f) and
    labels it with the Problem's law: a code whose "nonlinear" energy is not rotation
    invariant."""

    name = "cauchy-strain"

    def solve(self, problem, options):
        from dataclasses import replace

        from femcheck.contracts.solution import LoadStep

        linear = super().solve(replace(problem, material=replace(problem.material,
                                                                 law="linear"), load_steps=()),
                               options)
        if problem.nonlinear and linear.status == "ok":
            factors = problem.load_steps
            linear.steps = [LoadStep(load_factor=f, iterations=1,
                                     strain_energy=f * f * linear.strain_energy)
                            for f in factors]
            linear.step_displacements = np.stack([f * linear.displacement for f in factors])
        return linear


class ShiftedAdapter(SkfemAdapter):
    """Returns the field moved by a rigid translation (a Dirichlet value offset)."""

    name = "shifted"

    def solve(self, problem, options):
        solution = super().solve(problem, options)
        scale = np.abs(solution.displacement).max()
        solution.displacement = solution.displacement + 0.01 * scale * np.eye(problem.dim)[0]
        return solution


# ---------------------------------------------------------------- the adapter boundary
# Each breaks the Solution contract (contracts/solution.py) in one way; the harness must
# reject the result with a message naming the adapter and what was wrong, and go on.
# They wrap the oracle (fast, no framework needed) and run through the real isolated path.

from femcheck.adapters.reference_adapter import ReferenceAdapter  # noqa: E402


class _Broken(ReferenceAdapter):
    """The oracle's Solution, changed by ``spoil`` (a subclass's one mistake)."""

    def solve(self, problem, options):
        solution = super().solve(problem, options)
        return self.spoil(solution, problem)

    def spoil(self, solution, problem):
        return solution


class FlatDisplacementAdapter(_Broken):
    """Returns the displacement as a flat dof vector instead of (n_nodes, dim)."""

    def spoil(self, solution, problem):
        solution.displacement = solution.displacement.ravel()
        return solution


class NoDisplacementAdapter(_Broken):
    """Says "ok" but returns no displacement."""

    def spoil(self, solution, problem):
        solution.displacement = None
        return solution


class NanDisplacementAdapter(_Broken):
    """One NaN in the displacement (a diverged solve reported as converged)."""

    def spoil(self, solution, problem):
        solution.displacement[-1, 0] = np.nan
        return solution


class HugeDisplacementAdapter(_Broken):
    """Finite but huge values: norms of them overflow to inf."""

    def spoil(self, solution, problem):
        solution.displacement = np.full_like(solution.displacement, 1e308)
        solution.strain_energy = 1e308
        return solution


class StringDisplacementAdapter(_Broken):
    """A displacement that is not numbers at all."""

    def spoil(self, solution, problem):
        solution.displacement = np.array([["a"] * problem.dim] * problem.mesh.n_nodes)
        return solution


class ObjectDisplacementAdapter(_Broken):
    """A displacement of Python objects (it is pickled on the way out, and not read back)."""

    def spoil(self, solution, problem):
        solution.displacement = np.array([[0.0, None]] * problem.mesh.n_nodes, dtype=object)
        return solution


class WrongReactionsAdapter(_Broken):
    """Reactions with one node too few."""

    def spoil(self, solution, problem):
        solution.reactions = solution.reactions[:-1]
        return solution


class NanEnergyAdapter(_Broken):
    def spoil(self, solution, problem):
        solution.strain_energy = float("nan")
        return solution


class NegativeEnergyAdapter(_Broken):
    """½uᵀKu < 0 far beyond round-off: K is not positive semi-definite."""

    def spoil(self, solution, problem):
        solution.strain_energy = -abs(solution.strain_energy) - 1.0
        return solution


class UnknownStatusAdapter(_Broken):
    def spoil(self, solution, problem):
        solution.status = "done"
        return solution


class OtherCaseAdapter(_Broken):
    """Returns a Solution labelled with another case (a mixed-up result)."""

    def spoil(self, solution, problem):
        solution.case = "some-other-case"
        return solution


class NoneAdapter(_Broken):
    def spoil(self, solution, problem):
        return None


class DictAdapter(_Broken):
    """Returns a plain dict instead of a Solution."""

    def spoil(self, solution, problem):
        return {"displacement": solution.displacement}


class RaisingSolveAdapter(ReferenceAdapter):
    def solve(self, problem, options):
        raise RuntimeError("stiffness matrix is singular at dof 3")


# ---------------------------------------------------------------- faults during a run


def _record_pid() -> None:
    """Write this process's pid where the test asked (FEMCHECK_TEST_PID_FILE), to find it later."""
    import os

    path = os.environ.get("FEMCHECK_TEST_PID_FILE")
    if path:
        with open(path, "a") as file:
            file.write(f"{os.getpid()}\n")


class HangingSolveAdapter(ReferenceAdapter):
    """Solves for ever (and says where it runs): for interrupt tests."""

    def solve(self, problem, options):
        import time

        _record_pid()
        time.sleep(3600)


class HangingAvailableAdapter(ReferenceAdapter):
    """available() never returns."""

    def available(self):
        import time

        _record_pid()
        time.sleep(3600)


class HangingCanSolveAdapter(ReferenceAdapter):
    """can_solve() never returns."""

    def can_solve(self, problem):
        import time

        _record_pid()
        time.sleep(3600)


class NotAnAdapter:
    """A class that is not an Adapter at all."""


class HangingMpiAdapter(HangingSolveAdapter):
    """Hangs on every rank of an mpirun job (each rank records its pid)."""

    capabilities = HangingSolveAdapter.capabilities | {"mpi"}
