"""scikit-fem and FEniCSx against the oracle on the hyperelastic cases, step by step.

Same mesh, same law, same dead loads integrated exactly, same load factors: after each
step the equilibria agree within femcheck.nonlinear_steps.newton_tolerance (Newton's
stopping rule 1e-12 times the tangent's conditioning, at least 1e-10). The negative tests
solve another energy, or linearly, and must be caught and named.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hyperelastic_contract import (
    KEYS,
    assert_every_step_agrees,
    assert_inverting_step_fails,
    problem_and_oracle,
    solved,
)

from femcheck.adapters import get_adapter
from femcheck.contracts.solution import LoadStep
from femcheck.nonlinear_steps import diagnose_nonlinear, newton_tolerance, step_comparison

FRAMEWORKS = ["skfem", pytest.param("fenicsx", marks=pytest.mark.fenicsx)]


@pytest.mark.parametrize("adapter_name", FRAMEWORKS)
@pytest.mark.parametrize("key", sorted(KEYS))
def test_every_load_step_agrees_with_the_oracle(adapter_name, key):
    problem, oracle = problem_and_oracle(key)
    assert_every_step_agrees(problem, solved(adapter_name, problem), oracle)


def test_the_cases_are_large_deformations():
    """The 2D cantilever bends by more than a third of its length, where the linear model
    is off by tens of percent; the same for the 3D one."""
    for key, length in (("bending2d-stvk", 10.0), ("bending3d-neo_hookean", 5.0)):
        problem, oracle = problem_and_oracle(key)
        linear = get_adapter("reference").solve(
            replace(problem, material=replace(problem.material, law="linear"), load_steps=()),
            {})
        tip = np.linalg.norm(oracle.displacement, axis=1).max()
        assert tip > length / 3, (key, tip)
        assert np.abs(linear.displacement - oracle.displacement).max() > 0.1 * tip


def test_another_energy_is_caught_and_named():
    """Negative test: scikit-fem solving Neo-Hookean where the Problem says StVK differs
    from the oracle by far more than the tolerance, and the diagnosis names the law."""
    problem, oracle = problem_and_oracle("bending2d-stvk")
    confused = solved("skfem", problem, {"law": "neo_hookean"})
    tolerance, _ = newton_tolerance(problem, oracle)
    # at these small strains and large rotations the laws differ by ~2e-3, still 300× the
    # tolerance (which this slender beam's κ ≈ 7e6 makes 7e-6)
    assert step_comparison(problem, confused, oracle).max_relative > 1e2 * tolerance
    assert "neo_hookean energy instead of stvk" in diagnose_nonlinear(problem, confused, oracle)


def test_a_linear_solve_labelled_nonlinear_is_named_with_its_load_squared_growth():
    """Negative test: a code that solves K u = λ f at each step (and calls it nonlinear)
    differs from the oracle by O(λ²) and is named as such."""
    problem, oracle = problem_and_oracle("compression2d")
    linear = get_adapter("reference").solve(
        replace(problem, material=replace(problem.material, law="linear"), load_steps=()), {})
    steps = [LoadStep(load_factor=f, iterations=1, strain_energy=f * f * linear.strain_energy)
             for f in problem.load_steps]
    labelled = replace(linear, steps=steps, step_displacements=np.stack(
        [f * linear.displacement for f in problem.load_steps]))
    tolerance, _ = newton_tolerance(problem, oracle)
    assert step_comparison(problem, labelled, oracle).max_relative > 1e3 * tolerance
    sentence = diagnose_nonlinear(problem, labelled, oracle)
    assert sentence.startswith("a linear solve labelled nonlinear")
    growth = float(sentence.rsplit("load^", 1)[1])
    assert 1.8 <= growth <= 2.3  # O(λ²) at small λ; the quarter-load step already bends it


def test_missing_steps_are_not_comparable():
    problem, oracle = problem_and_oracle("compression2d")
    without = replace(oracle, steps=[], step_displacements=None)
    with pytest.raises(ValueError, match="no per-step results"):
        step_comparison(problem, without, oracle)


@pytest.mark.parametrize("adapter_name", FRAMEWORKS)
def test_an_inverting_step_is_a_failed_solution_not_a_nan(adapter_name):
    """Neo-Hookean block whose top is moved below its bottom in one step: a failed Solution
    with a reason naming the load factor, never NaNs reported as a result."""
    assert_inverting_step_fails(adapter_name)
