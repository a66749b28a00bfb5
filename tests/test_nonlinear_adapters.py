"""scikit-fem, FEniCSx, FElupe and Nutils against the oracle on the hyperelastic cases, step
by step.

Same mesh, same law, same dead loads integrated exactly, same load factors: after each
step the equilibria agree within femcheck.nonlinear_steps.newton_tolerance (Newton's
stopping rule 1e-12 times the tangent's conditioning, at least 1e-10). The negative tests
solve another energy, or linearly, and must be caught and named.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

import cases
from adapters import get_adapter
from contracts.problem import Dirichlet
from contracts.solution import LoadStep, Solution
from femcheck.nonlinear_steps import diagnose_nonlinear, newton_tolerance, step_comparison

FRAMEWORKS = ["skfem", pytest.param("fenicsx", marks=pytest.mark.fenicsx), "felupe", "nutils"]
KEYS = {
    "bending2d-stvk": ("bending2d", {}),
    "bending2d-neo_hookean": ("bending2d", {"law": "neo_hookean", "steps": 2}),
    "compression2d": ("compression2d", {}),
    "bending3d-neo_hookean": ("bending3d", {}),
    "bending3d-stvk": ("bending3d", {"law": "stvk"}),
}


@functools.lru_cache(maxsize=None)
def problem_and_oracle(key: str):
    name, params = KEYS[key]
    problem = cases.build(name, 0, **params)
    return problem, get_adapter("reference").solve(problem, {})


def solved(adapter_name: str, problem, options=None) -> Solution:
    adapter = get_adapter(adapter_name)
    ok, reason = adapter.available()
    if not ok:
        pytest.skip(reason)
    solution = adapter.solve(problem, options or {})
    assert solution.status == "ok", solution.reason
    return solution


@pytest.mark.parametrize("adapter_name", FRAMEWORKS)
@pytest.mark.parametrize("key", sorted(KEYS))
def test_every_load_step_agrees_with_the_oracle(adapter_name, key):
    problem, oracle = problem_and_oracle(key)
    solution = solved(adapter_name, problem)
    differences = step_comparison(problem, solution, oracle)
    assert differences.reaction_relative is not None
    for quantity, obtained in differences.checked().items():
        assert obtained <= differences.tolerance, (quantity, differences)
    assert [s.load_factor for s in solution.steps] == list(problem.load_steps)
    assert all(step.iterations >= 1 for step in solution.steps)
    assert np.array_equal(solution.displacement, solution.step_displacements[-1])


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


@pytest.mark.parametrize("adapter_name", ["skfem", "felupe", "nutils"])  # option "law"
def test_another_energy_is_caught_and_named(adapter_name):
    """Negative test: a framework solving Neo-Hookean where the Problem says StVK differs
    from the oracle by far more than the tolerance, and the diagnosis names the law."""
    problem, oracle = problem_and_oracle("bending2d-stvk")
    confused = solved(adapter_name, problem, {"law": "neo_hookean"})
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
    block = cases.build("compression2d", 0, steps=1)
    through = np.zeros((block.mesh.n_nodes, 2))
    through[:, 1] = -1.2
    problem = replace(block, tractions=(),
                      dirichlet=(*block.dirichlet, Dirichlet("top", (1,), through)))
    adapter = get_adapter(adapter_name)
    ok, reason = adapter.available()
    if not ok:
        pytest.skip(reason)
    solution = adapter.solve(problem, {})
    assert solution.status == "failed"
    assert "load factor 1" in solution.reason
