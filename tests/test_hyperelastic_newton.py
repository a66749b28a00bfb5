"""The shared Newton loop (adapters/hyperelastic_newton.py) on the oracle's own hyperelastic
body as the "framework": it reaches the oracle's equilibrium at every load step, and a
framework that returns NaN or a wrong tangent is a failed Solution naming the load factor,
never a result; ``timed_hyperelastic_solve`` gives the loop's own result with its phases
timed, and the stopping rule every code shares stops where it says."""

from __future__ import annotations

import numpy as np
import pytest
from hyperelastic_contract import problem_and_oracle

from femcheck import cases
from femcheck.adapters.assembled_system import linear_system
from femcheck.adapters.hyperelastic_newton import (
    MAX_ITERATIONS,
    HyperelasticForms,
    min_jacobian,
    newton_load_steps,
    newton_stopped,
    timed_hyperelastic_solve,
)
from femcheck.adapters.lame import lame_parameters
from femcheck.nonlinear_steps import step_comparison
from femcheck.reference.loads import external_force
from femcheck.reference.nonlinear import hyperelastic_body


def oracle_forms(problem, tangent_scale: float = 1.0, force_scale: float = 1.0):
    """The oracle's U, ∇U, ∇²U (node-major dofs), the tangent or force optionally spoilt."""
    body = hyperelastic_body(problem)
    return HyperelasticForms(internal_force=lambda u: force_scale * body.gradient(u),
                             tangent=lambda u: tangent_scale * body.hessian(u),
                             strain_energy=body.energy)


def node_major_system(problem, f):
    n = problem.mesh.n_nodes * problem.dim
    dofs = np.arange(n).reshape(problem.mesh.n_nodes, problem.dim)
    return linear_system(problem, np.zeros((n, n)), f, dofs)


def looped(key: str, **spoilt):
    problem, oracle = problem_and_oracle(key)
    solution = newton_load_steps(problem, oracle_forms(problem, **spoilt),
                                 node_major_system(problem, external_force(problem)),
                                 problem.material.law,
                                 "loop", "newton", {})
    return problem, oracle, solution


def test_the_loop_reaches_the_oracles_equilibrium_at_every_step():
    problem, oracle, solution = looped("compression2d")
    assert solution.status == "ok", solution.reason
    differences = step_comparison(problem, solution, oracle)
    for quantity, obtained in differences.checked().items():
        assert obtained <= differences.tolerance, (quantity, differences)


def test_a_nan_force_is_a_failed_solution_naming_the_load_factor():
    _, _, solution = looped("compression2d", force_scale=float("nan"))
    assert solution.status == "failed"
    assert "non-finite residual at load factor 0.25" in solution.reason


def test_a_wrong_tangent_does_not_converge_and_says_so():
    """A tangent 100× too stiff makes Newton a fixed-point iteration of rate 0.99."""
    _, _, solution = looped("compression2d", tangent_scale=100.0)
    assert solution.status == "failed"
    assert f"did not converge at load factor 0.25 in {MAX_ITERATIONS} iterations" \
        in solution.reason


def timed(key: str, options: dict | None = None, plane: str | None = None, **spoilt):
    """timed_hyperelastic_solve with the oracle's body as the framework's forms; also
    returns the LawParameters the forms were given."""
    problem, _ = problem_and_oracle(key)
    given = []

    def forms(model, parameters):
        given.append(parameters)
        return oracle_forms(problem, **spoilt)

    n = problem.mesh.n_nodes * problem.dim
    solution = timed_hyperelastic_solve(
        "timed", problem, options or {}, lambda: "model",
        lambda model: (external_force(problem), np.arange(n).reshape(-1, problem.dim)),
        forms, lambda: {"oracle": "1"}, solver_name="newton", plane=plane)
    return problem, solution, given[0]


def test_the_timed_solve_is_the_loops_result_with_its_phases_timed():
    problem, solution, parameters = timed("compression2d")
    _, _, looped_solution = looped("compression2d")
    assert solution.status == "ok", solution.reason
    # the same loop on the same forms: bit for bit
    np.testing.assert_array_equal(solution.step_displacements,
                                  looped_solution.step_displacements)
    assert [step.iterations for step in solution.steps] == \
        [step.iterations for step in looped_solution.steps]
    assert set(solution.timings) == {"mesh", "assembly", "solve"}
    assert all(seconds >= 0.0 for seconds in solution.timings.values())
    assert solution.versions == {"oracle": "1"} and solution.extra["law"] == "neo_hookean"
    lam, mu = lame_parameters(problem.material, problem.dim)
    assert (parameters.law, parameters.lam, parameters.mu) == (problem.material.law, lam, mu)


def test_the_law_and_plane_overrides_reach_the_forms():
    problem, _, parameters = timed("compression2d", {"law": "stvk"}, plane="stress")
    assert parameters.law == "stvk"
    assert parameters.lam == lame_parameters(problem.material, problem.dim, "stress")[0]
    assert parameters.lam != lame_parameters(problem.material, problem.dim)[0]


def test_a_failed_timed_solve_names_the_load_factor_and_keeps_its_timings():
    _, solution, _ = timed("compression2d", tangent_scale=100.0)
    assert solution.status == "failed"
    assert "did not converge at load factor 0.25" in solution.reason
    assert set(solution.timings) == {"mesh", "assembly", "solve"}


@pytest.mark.parametrize("residuals, rtol, stopped", [
    ([1.0, 1e-3, 1e-9], 1e-8, True),  # below rtol · scale
    ([1.0, 1e-3, 1e-7], 1e-8, False),  # still above: Newton goes on
    ([1.0, 1e-9, 0.9e-9], 1e-10, True),  # stalled at round-off: below 1e-8 · scale, not halving
    ([1.0, 1e-9, 0.4e-9], 1e-10, False),  # still halving: not a stall
    ([1e-9, 0.9e-9], 1e-10, False),  # a stall needs three residuals
])
def test_the_shared_stopping_rule(residuals, rtol, stopped):
    """At scale 1: converged below rtol, or stalled below 1e-8 without halving."""
    assert newton_stopped(residuals, scale=1.0, rtol=rtol) is stopped


def forms_that_fail_when_inverted(problem, error: Exception, only_if_inverted: bool = True):
    """The oracle's forms, but the force raises ``error`` (as SfePy's TL terms raise
    "ccore error") on an iterate with an element inside out, or always."""
    base = oracle_forms(problem)

    def force(u):
        J, _ = min_jacobian(problem, u.reshape(-1, problem.dim))
        if J <= 0.0 or not only_if_inverted:
            raise error
        return base.internal_force(u)

    return HyperelasticForms(internal_force=force, tangent=base.tangent,
                             strain_energy=base.strain_energy)


def test_a_frameworks_error_on_an_inverted_iterate_is_named_as_the_inversion():
    # StVK past its limit load (compression2d, p = 3): the oracle fails at load factor 0.75
    problem = cases.build("compression2d", 0, law="stvk", p=3.0)
    forms = forms_that_fail_when_inverted(problem, ValueError("ccore error (see above)"))
    solution = newton_load_steps(problem, forms,
                                 node_major_system(problem, external_force(problem)),
                                 "stvk", "loop", "newton", {})
    assert solution.status == "failed"
    assert "inverted at load factor 0.75" in solution.reason
    assert "framework's force failed (ValueError: ccore error" in solution.reason


def test_a_frameworks_error_on_a_sound_iterate_is_not_blamed_on_an_inversion():
    problem, _ = problem_and_oracle("compression2d")
    forms = forms_that_fail_when_inverted(problem, ValueError("something else"),
                                          only_if_inverted=False)
    with pytest.raises(ValueError, match="something else"):
        newton_load_steps(problem, forms, node_major_system(problem, external_force(problem)),
                          "neo_hookean", "loop", "newton", {})
