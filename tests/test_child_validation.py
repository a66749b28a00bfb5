"""A child does not validate again what its harness validated, and nothing else changes.

contracts.problem.build_problem of a spec marked "validated" runs the factory with
contracts.validation.validate returning at once; the runner marks only built-in cases
(a case file is read again by the child and validated anew).
"""

from dataclasses import replace

import numpy as np
import pytest

from femcheck import cases
from femcheck.contracts.problem import build_problem, validated_by_parent
from femcheck.contracts.validation import RigidBodyMotion, validate
from femcheck.runner import child_spec, file_spec, problem_spec


def unconstrained_cantilever(level: int) -> object:
    """A factory that validates what it builds, like cases.build: here an invalid Problem
    (no Dirichlet condition, so rigid-body motion is free)."""
    problem = replace(cases.build("cantilever", level), dirichlet=())
    validate(problem)
    return problem


SPEC = {"factory": "test_child_validation:unconstrained_cantilever", "args": [0]}


def test_a_spec_without_the_mark_is_validated():
    with pytest.raises(RigidBodyMotion):
        build_problem(SPEC)


@pytest.mark.parametrize("mark", [False, "true", 1])
def test_only_the_mark_true_skips_validation(mark):
    with pytest.raises(RigidBodyMotion):
        build_problem({**SPEC, "validated": mark})


def test_a_marked_spec_skips_validation_only_while_its_factory_runs():
    problem = build_problem({**SPEC, "validated": True})
    assert problem.dirichlet == ()
    assert not validated_by_parent()
    with pytest.raises(RigidBodyMotion):  # afterwards validate checks again
        validate(problem)


def test_the_marked_problem_is_the_same_problem():
    spec = problem_spec("cantilever3d", 0, {"n0": 2})
    plain, marked = build_problem(spec), build_problem(child_spec(spec))
    np.testing.assert_array_equal(plain.mesh.points, marked.mesh.points)
    np.testing.assert_array_equal(plain.mesh.cells, marked.mesh.cells)
    assert plain.material == marked.material and plain.dirichlet == marked.dirichlet


def test_the_runner_marks_built_in_cases_but_not_case_files(tmp_path):
    spec = problem_spec("cantilever", 1, {})
    assert child_spec(spec) == {**spec, "validated": True}
    assert "validated" not in spec  # the parent's own spec is left as it was
    files = file_spec(str(tmp_path / "case.toml"))
    assert child_spec(files) == files
