"""The hyperelastic tests every framework with the ``stvk``/``neo_hookean`` capabilities
beyond scikit-fem and FEniCSx is held to: each test_adapter_<framework>.py subclasses
``HyperelasticContract`` with its adapter's name.

- one element, every node prescribed at a homogeneous deformation F (stretch, shear and a
  rotation): the framework's strain energy is the oracle's V·ψ(F) to round-off (1e-12
  relative: one cell, a few dozen flops), so its law is ours, and the other law's is not;
- the hyperelastic cases of KEYS (coarse level; tests/test_nonlinear_adapters.py too):
  every load step agrees with the oracle within femcheck.nonlinear_steps.newton_tolerance
  (Newton's stopping rule times the tangent's conditioning, at least 1e-10);
- negative tests: the other law solved where the Problem names one is caught and named;
  a step that turns the block inside out is a failed Solution naming the load factor.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from femcheck import cases
from femcheck.adapters import get_adapter
from femcheck.adapters.skips import skip_reason
from femcheck.contracts.problem import Dirichlet, Material, Mesh, Problem
from femcheck.contracts.solution import Solution
from femcheck.nonlinear_steps import diagnose_nonlinear, newton_tolerance, step_comparison

#: the hyperelastic cases every framework solves: the default suite's three (coarse level)
#: and each body with the other law
KEYS = {
    "bending2d-stvk": ("bending2d", {}),
    "bending2d-neo_hookean": ("bending2d", {"law": "neo_hookean", "steps": 2}),
    "compression2d": ("compression2d", {}),
    "bending3d-neo_hookean": ("bending3d", {}),
    "bending3d-stvk": ("bending3d", {"law": "stvk"}),
}

#: one cell's energy through two codes: a few dozen flops on O(1) numbers
ONE_CELL_ROUND_OFF = 1e-12

#: a homogeneous deformation with stretch, shear and a rotation of about 40°
ROTATION_2D = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
STRETCH_2D = np.array([[1.3, 0.2], [0.1, 0.8]])


def deformation_3d() -> np.ndarray:
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rotation = np.eye(3) + np.sin(0.7) * K + (1 - np.cos(0.7)) * K @ K
    return rotation @ np.array([[1.2, 0.1, 0.0], [0.05, 0.9, 0.15], [0.0, 0.1, 1.1]])


@functools.lru_cache(maxsize=None)
def problem_and_oracle(key: str) -> tuple[Problem, Solution]:
    name, params = KEYS[key]
    problem = cases.build(name, 0, **params)
    return problem, get_adapter("reference").solve(problem, {})


def assert_every_step_agrees(problem: Problem, solution: Solution, oracle: Solution) -> None:
    """Displacement, energy and reactions within newton_tolerance at every load step."""
    differences = step_comparison(problem, solution, oracle)
    assert differences.reaction_relative is not None
    for quantity, obtained in differences.checked().items():
        assert obtained <= differences.tolerance, (quantity, differences)
    assert [s.load_factor for s in solution.steps] == list(problem.load_steps)
    assert all(step.iterations >= 1 for step in solution.steps)
    assert np.array_equal(solution.displacement, solution.step_displacements[-1])


def inverting_block() -> Problem:
    """The Neo-Hookean block whose top is moved below its bottom in one step."""
    block = cases.build("compression2d", 0, steps=1)
    through = np.zeros((block.mesh.n_nodes, 2))
    through[:, 1] = -1.2
    return replace(block, tractions=(),
                   dirichlet=(*block.dirichlet, Dirichlet("top", (1,), through)))


def assert_inverting_step_fails(adapter_name: str) -> None:
    """Negative test: the inverting block is a failed Solution naming the load factor,
    never NaNs reported as a result."""
    adapter, problem = get_adapter(adapter_name), inverting_block()
    reason = skip_reason(adapter, problem)
    if reason:
        pytest.skip(reason)
    solution = adapter.solve(problem, {})
    assert solution.status == "failed"
    assert "load factor 1" in solution.reason


def one_cell_at(F: np.ndarray, law: str) -> Problem:
    """One triangle (plane strain) or tetrahedron, every node moved to F X."""
    dim = F.shape[0]
    points = np.vstack([np.zeros(dim), np.eye(dim) * [1.0, 0.7, 1.3][:dim]])
    points[-1, 0] = 0.2  # not a right-angled cell
    cells = np.arange(dim + 1)[None, :]
    faces = np.array([[j for j in range(dim + 1) if j != i] for i in range(dim + 1)])
    mesh = Mesh(points, cells, {"all": faces})
    return Problem(
        name="one_cell", level=0, mesh=mesh,
        material=Material(E=10.0, nu=0.3, plane="strain" if dim == 2 else None, law=law),
        dirichlet=(Dirichlet("all", tuple(range(dim)), points @ (F - np.eye(dim)).T),),
        load_steps=(1.0,))


def solved(adapter_name: str, problem: Problem, options: dict | None = None) -> Solution:
    """The adapter's successful Solution (the test skips when the framework is missing or
    lacks the law here)."""
    adapter = get_adapter(adapter_name)
    reason = skip_reason(adapter, problem)
    if reason:
        pytest.skip(reason)
    solution = adapter.solve(problem, options or {})
    assert solution.status == "ok", solution.reason
    return solution


class HyperelasticContract:
    adapter: str  # the adapter's registry name

    def solved(self, problem: Problem, options: dict | None = None) -> Solution:
        return solved(self.adapter, problem, options)

    @pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
    @pytest.mark.parametrize("dim", [2, 3])
    def test_one_cell_energy_is_the_oracles(self, law, dim):
        F = ROTATION_2D @ STRETCH_2D if dim == 2 else deformation_3d()
        problem = one_cell_at(F, law)
        expected = get_adapter("reference").solve(problem, {}).strain_energy
        obtained = self.solved(problem).strain_energy
        assert abs(obtained - expected) <= ONE_CELL_ROUND_OFF * abs(expected), (obtained, expected)
        other = "neo_hookean" if law == "stvk" else "stvk"
        confused = self.solved(problem, {"law": other}).strain_energy
        assert abs(confused - expected) > 1e-3 * abs(expected), (confused, expected)

    @pytest.mark.parametrize("key", sorted(KEYS))
    def test_every_load_step_agrees_with_the_oracle(self, key):
        problem, oracle = problem_and_oracle(key)
        assert_every_step_agrees(problem, self.solved(problem), oracle)

    def test_another_energy_is_caught_and_named(self):
        """Negative test: Neo-Hookean solved where the Problem says StVK."""
        problem, oracle = problem_and_oracle("bending2d-stvk")
        confused = self.solved(problem, {"law": "neo_hookean"})
        tolerance, _ = newton_tolerance(problem, oracle)
        assert step_comparison(problem, confused, oracle).max_relative > 1e2 * tolerance
        assert "neo_hookean energy instead of stvk" in diagnose_nonlinear(problem, confused,
                                                                         oracle)

    def test_an_inverting_step_is_a_failed_solution_not_a_nan(self):
        assert_inverting_step_fails(self.adapter)
