"""The nonlinear half of the contracts: the material law and load steps in the Problem (and
its cache key), the per-step record in the Solution (and its file form), their checks."""

from dataclasses import replace

import numpy as np
import pytest

from femcheck import cases
from femcheck.adapters.reference_adapter import ReferenceAdapter
from femcheck.cache import content_digest
from femcheck.contracts.solution import load_solution, save_solution
from femcheck.contracts.validation import (
    InvalidLoadSteps,
    InvalidMaterial,
    InvalidPlaneMode,
    validate,
)


def hyperelastic(problem, law="stvk", steps=(0.5, 1.0)):
    return replace(problem, material=replace(problem.material, law=law), load_steps=steps)


@pytest.fixture(scope="module")
def bar3d():
    return cases.build("cantilever3d", 0)


def test_law_and_load_steps_are_in_the_cache_key(bar3d):
    """A stale hit between a linear and a nonlinear solve, or between two laws or two step
    sequences, would serve the wrong displacement: each must change the content digest."""
    digests = {content_digest(problem) for problem in (
        bar3d, hyperelastic(bar3d, "stvk"), hyperelastic(bar3d, "neo_hookean"),
        hyperelastic(bar3d, "stvk", (1.0,)), hyperelastic(bar3d, "stvk", (0.25, 1.0)))}
    assert len(digests) == 5


def test_fields_at_their_default_leave_the_digest_as_it_was(bar3d):
    """law="linear" and load_steps=() add nothing to the hash (the cache keys stored before
    they existed stay valid), while any other value does (the test above)."""
    explicit = replace(bar3d, material=replace(bar3d.material, law="linear"), load_steps=())
    assert content_digest(explicit) == content_digest(bar3d)


def test_a_hyperelastic_problem_needs_its_law(bar3d):
    assert "stvk" in hyperelastic(bar3d, "stvk").needs()
    assert "neo_hookean" not in hyperelastic(bar3d, "stvk").needs()
    assert not {"stvk", "neo_hookean"} & bar3d.needs()


def test_nonlinear_solution_round_trips_through_a_file(tmp_path, bar3d):
    problem = hyperelastic(replace(bar3d, tractions=tuple(
        replace(t, values=10 * np.asarray(t.values)) for t in bar3d.tractions)))
    solution = ReferenceAdapter().solve(problem, {})
    assert len(solution.steps) == 2 and solution.steps[0].iterations >= 2
    save_solution(tmp_path / "s.npz", solution)
    back = load_solution(tmp_path / "s.npz")
    assert back.steps == solution.steps  # LoadStep records, histories included
    assert np.array_equal(back.step_displacements, solution.step_displacements)
    assert np.array_equal(back.step_reactions, solution.step_reactions)
    assert "steps" not in back.summary() and "step_displacements" not in back.summary()


@pytest.mark.parametrize("change, error, match", [
    (dict(law="hookean"), InvalidMaterial, "must be one of"),
    (dict(law="stvk", steps=(0.5,)), InvalidLoadSteps, "last load step must be 1.0"),
    (dict(law="linear", steps=(0.5, 1.0)), InvalidLoadSteps, "given for the linear law"),
])
def test_bad_law_or_steps_stop_at_the_door(bar3d, change, error, match):
    problem = replace(bar3d, material=replace(bar3d.material, law=change["law"]),
                      load_steps=change.get("steps", ()))
    with pytest.raises(error, match=match):
        validate(problem)


def test_finite_strain_plane_stress_is_refused_by_name():
    problem = hyperelastic(cases.build("cantilever", 0, plane="stress"))
    with pytest.raises(InvalidPlaneMode, match="plane='stress' is not supported"):
        validate(problem)
    validate(hyperelastic(cases.build("cantilever", 0, plane="strain")))  # the fix it names
