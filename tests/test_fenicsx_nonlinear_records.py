"""FEniCSx's hyperelastic solve reports its load steps as every other adapter does
(``LoadStepRecord``): its reported residual is the shared rule's ‖r_free‖ / max(‖λf‖,
‖f_int‖, ‖r_free‖ at the step's start), recomputed here by the oracle's own assembly at
FEniCSx's last displacement; serial and on two ranks.
"""

from __future__ import annotations

import numpy as np
import pytest
from hyperelastic_contract import assert_every_step_agrees, problem_and_oracle, solved

from femcheck.adapters.isolation import run_isolated
from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution
from femcheck.contracts.solver_choice import NEWTON_RTOL
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference.loads import external_force
from femcheck.reference.nonlinear.energy_assembly import hyperelastic_body

pytestmark = pytest.mark.fenicsx

#: the residual near equilibrium is a sum of element forces that cancel to ~1e-13 of the
#: scale; two codes sum them in another order, so they differ by a few ε·√(terms) of the
#: scale: measured ≤ 1.8e-15 on the five hyperelastic cases (level 0)
RESIDUAL_ROUND_OFF = 1e-14

#: the bending cases: several load steps, after the first of which the internal forces
#: (the clamp's reactions) dwarf the step's starting residual, where r / r₀ and the shared
#: rule's r / scale differ by orders of magnitude
KEYS = ["bending2d-stvk", "bending3d-neo_hookean"]


def oracle_relative_residual(problem: Problem, solution: Solution) -> float:
    """‖r_free‖ / max(‖λf‖, ‖∇U(u)‖, ‖r_free‖ at the step's start) of the last step, by
    the oracle's assembly at the solution's displacements (reference.nonlinear.newton)."""
    body, force = hyperelastic_body(problem), external_force(problem)
    dofs, values = constrained_dofs(problem)
    free = np.setdiff1d(np.arange(problem.n_dofs), dofs)
    load_factor = solution.steps[-1].load_factor
    u = solution.step_displacements[-1].ravel()
    gradient = body.gradient(u)
    norm = np.linalg.norm((gradient - load_factor * force)[free])
    start = (solution.step_displacements[-2].ravel().copy() if len(solution.steps) > 1
             else np.zeros(problem.n_dofs))
    start[dofs] = load_factor * values  # Newton starts from the prescribed values, as in the oracle
    first = np.linalg.norm((body.gradient(start) - load_factor * force)[free])
    scale = max(np.linalg.norm(load_factor * force), np.linalg.norm(gradient), first)
    return float(norm / scale)


def assert_reports_the_shared_residual(problem: Problem, solution: Solution) -> None:
    expected = oracle_relative_residual(problem, solution)
    obtained = solution.solver.residual
    assert abs(obtained - expected) <= RESIDUAL_ROUND_OFF, (obtained, expected,
                                                           obtained - expected)
    assert obtained <= NEWTON_RTOL  # converged by the shared rule
    last = solution.steps[-1]
    # negative: dolfinx's own relative residual r / r₀ (what was reported before) is
    # told apart from it by far more than the tolerance
    assert abs(last.residuals[-1] / last.residuals[0] - expected) > 10 * RESIDUAL_ROUND_OFF


@pytest.mark.parametrize("key", KEYS)
def test_last_steps_residual_is_the_shared_rules(key):
    problem, oracle = problem_and_oracle(key)
    solution = solved("fenicsx", problem)
    assert_reports_the_shared_residual(problem, solution)
    # the oracle reports the same quantity (its own Newton path, so not the same digits)
    assert abs(oracle.solver.residual - oracle_relative_residual(problem, oracle)) \
        <= RESIDUAL_ROUND_OFF


@pytest.mark.mpi
def test_two_ranks_report_the_serial_records():
    """On two ranks: the records of the serial solve (every step, its displacement within
    the Newton tolerance of the oracle's) and the same meaning of the residual."""
    problem, oracle = problem_and_oracle("bending2d-stvk")
    serial = solved("fenicsx", problem)
    spec = {"factory": "femcheck.cases:build", "args": ["bending2d", 0], "kwargs": {}}
    parallel = run_isolated("fenicsx", spec, {}, timeout=180, n_ranks=2)
    assert parallel.status == "ok", parallel.reason
    assert parallel.n_ranks == 2
    assert_reports_the_shared_residual(problem, parallel)
    assert [s.load_factor for s in parallel.steps] == [s.load_factor for s in serial.steps]
    assert_every_step_agrees(problem, parallel, oracle)
