"""``adapters.assembled_system.timed_solve``: the four timed phases every assembled adapter's
``solve`` runs, on scikit-fem's assembly of a hand-built plate (scikit-fem is always
installed), with a plain scipy solve as the framework's solver."""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla
from test_adapters_crosscheck import problem_named

from femcheck.adapters.assembled_system import condensed, relative_residual, timed_solve
from femcheck.adapters.skfem_adapter import assemble, skfem_mesh
from femcheck.contracts.solution import SolverInfo

PHASES = ["mesh", "assembly", "solve", "postprocess"]


def run(problem, solve, calls: list):
    """timed_solve with skfem's mesh and assembly, recording the order of the calls."""

    def build():
        calls.append("mesh")
        return skfem_mesh(problem)

    def assemble_system(mesh):
        calls.append("assembly")
        return assemble(problem, mesh=mesh)

    def versions():
        calls.append("postprocess")
        return {"test": "1"}

    return timed_solve("test", problem, build, assemble_system, solve, versions)


def test_phases_run_in_order_timed_and_the_solution_solves_the_system():
    """The solve step gets the condensed system (K_ff, f_f − K_fc ū, free dofs); the
    Solution's u holds the prescribed values on the constrained dofs and solves K_ff u_f = b
    to round-off (1e-10: a direct solve of a well-conditioned 2D system)."""
    problem, calls, seen = problem_named("plate-strain"), [], {}

    def solve(mesh, system, A, b, free):
        calls.append("solve")
        seen.update(system=system, A=A, b=b, free=free)
        x = spla.spsolve(A.tocsc(), b)
        return x, SolverInfo(name="spsolve", residual=relative_residual(A, b, x))

    solution = run(problem, solve, calls)
    assert calls == PHASES
    assert list(solution.timings) == PHASES and min(solution.timings.values()) >= 0.0
    system = seen["system"]
    A, b, free = condensed(system)
    np.testing.assert_array_equal(seen["free"], free)
    np.testing.assert_array_equal(seen["b"], b)
    u = np.zeros(len(system.f))
    u[system.dof_of_node] = solution.displacement
    np.testing.assert_array_equal(u[system.constrained], system.prescribed[system.constrained])
    assert relative_residual(A, b, u[free]) < 1e-10
    assert solution.status == "ok" and solution.versions == {"test": "1"}
    assert np.isclose(solution.strain_energy, 0.5 * u @ (system.K @ u), rtol=1e-12, atol=0.0)


def test_a_solve_without_an_iterate_is_a_failed_solution_naming_the_solver():
    """Negative test: (None, info) from the solve step gives status failed, the reason naming
    the solver, its rtol and its iterations; no postprocess phase runs."""
    problem, calls = problem_named("plate-strain"), []

    def solve(mesh, system, A, b, free):
        calls.append("solve")
        return None, SolverInfo(name="some-cg", iterations=3, converged=False, rtol=1e-10)

    solution = run(problem, solve, calls)
    assert calls == PHASES[:3]
    assert solution.status == "failed" and solution.displacement is None
    assert solution.reason == "some-cg did not reach rtol 1e-10 in 3 iterations"
    assert list(solution.timings) == PHASES[:3]


def test_an_unconverged_iterate_is_kept_but_failed():
    """Negative test: an iterate whose SolverInfo says not converged is a failed Solution
    (with the iterate, for diagnosis), not an ok one."""
    problem, calls = problem_named("plate-strain"), []

    def solve(mesh, system, A, b, free):
        calls.append("solve")
        return np.zeros(len(b)), SolverInfo(name="some-cg", iterations=3, converged=False,
                                            rtol=1e-10)

    solution = run(problem, solve, calls)
    assert calls == PHASES
    assert solution.status == "failed" and "some-cg did not reach rtol 1e-10" in solution.reason
