"""The shared Newton loop (adapters/hyperelastic_newton.py) on the oracle's own hyperelastic
body as the "framework": it reaches the oracle's equilibrium at every load step, and a
framework that returns NaN or a wrong tangent is a failed Solution naming the load factor,
never a result."""

from __future__ import annotations

import numpy as np
from hyperelastic_contract import problem_and_oracle

from adapters.assembled_system import linear_system
from adapters.hyperelastic_newton import MAX_ITERATIONS, HyperelasticForms, newton_load_steps
from femcheck.nonlinear_steps import step_comparison
from reference.loads import external_force
from reference.nonlinear import hyperelastic_body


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
