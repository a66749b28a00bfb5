"""The nonlinear studies of ``femcheck stress`` (large rotation, the slides' artifact) and the
plane-mode diagnosis, with their negative tests (a code whose energy is not rotation
invariant, or that solves in plane stress, must fail and be named)."""

from __future__ import annotations

import numpy as np
import pytest
from hyperelastic_contract import problem_and_oracle, solved

import cases
from adapters import get_adapter
from femcheck.nonlinear_steps import (
    diagnose_nonlinear,
    newton_tolerance,
    plane_stress_equivalent,
    step_comparison,
)
from femcheck.stress.rigid_rotation import (
    ANGLES,
    linear_rotation_energy,
    rotated_bar,
    rotation_study,
    round_off_bound,
)
from femcheck.stress.studies import rotation_findings

# --- large rotation ----------------------------------------------------------------------


@pytest.mark.parametrize("dim", [2, 3])
def test_the_linear_energy_of_a_rigid_rotation_is_the_closed_form(dim):
    """U_linear(θ) = 2(λ+μ)(1 − cos θ)²V: exact for P1 (F is constant per element), so the
    oracle's energy agrees to round-off (1e-10, the direct solves' floor)."""
    energies = []
    for angle in ANGLES:
        problem = rotated_bar(angle, "linear", dim)
        solution = get_adapter("reference").solve(problem, {})
        assert solution.strain_energy == pytest.approx(linear_rotation_energy(problem, angle),
                                                       rel=1e-10, abs=0.0)
        energies.append(solution.strain_energy)
    # (1 − cos θ)²: 180° stores four times 90°'s, and 10° only θ⁴/4-ish of it
    assert energies[3] / energies[2] == pytest.approx(4.0, rel=1e-10)
    small = np.radians(10.0)
    assert energies[0] / energies[2] == pytest.approx(small**4 / 4, rel=0.02)  # next term θ⁶/24


@pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
@pytest.mark.parametrize("dim", [2, 3])
def test_hyperelastic_energies_of_a_rigid_rotation_stay_at_round_off(dim, law):
    for angle in ANGLES:
        problem = rotated_bar(angle, law, dim)
        solution = get_adapter("reference").solve(problem, {})
        assert abs(solution.strain_energy) <= round_off_bound(problem)
        # and far below the linear model's at the same angle (10°: 1.8e-3)
        assert abs(solution.strain_energy) <= 1e-10 * linear_rotation_energy(problem, angle)


def test_the_round_off_bound_is_far_below_the_smallest_linear_energy():
    """The bound separates the two answers by ten decades even at 10°."""
    problem = rotated_bar(10.0, "stvk", 2)
    assert round_off_bound(problem) < 1e-10 * linear_rotation_energy(problem, 10.0)


def test_rotation_study_through_the_frameworks_finds_only_ok():
    table = rotation_study(dims=(2,), adapters=("reference", "skfem"))
    assert set(table["adapter"]) == {"reference", "skfem"}
    assert len(table) == 2 * 3 * len(ANGLES)
    findings = rotation_findings(table)
    assert [status for status, _ in findings] == ["ok"] * 6, findings


def test_a_code_with_the_cauchy_strain_fails_the_rotation_study():
    """Negative test: an adapter that answers a StVK Problem with the linear model (Cauchy
    strain) stores 2(λ+μ)(1 − cos θ)²V and must be a failure."""
    table = rotation_study(dims=(2,), laws=("stvk",),
                           adapters=("tests.fault_adapters:CauchyStrainAdapter",))
    assert (table["status"] == "ok").all(), table["reason"].tolist()
    (status, text), = rotation_findings(table)
    assert status == "fail" and "of the round-off bound" in text


def test_a_failed_solve_is_a_failed_rotation_finding():
    table = rotation_study(dims=(2,), angles=(10.0,), laws=("linear",),
                           adapters=("tests.fault_adapters:RaisingSolveAdapter",))
    (status, text), = rotation_findings(table)
    assert status == "fail" and "the solve failed at 10°" in text


def test_getfem_solves_a_problem_with_every_dof_prescribed():
    """GetFEM's MUMPS refuses an empty system (error -16, N out of range); the adapter must
    return the prescribed field, not fail (found by the rotation study)."""
    adapter = get_adapter("getfem")
    ok, reason = adapter.available()
    if not ok:
        pytest.skip(reason)
    problem = rotated_bar(90.0, "linear", 3)
    solution = adapter.solve(problem, {})
    assert solution.status == "ok", solution.reason
    assert solution.strain_energy == pytest.approx(linear_rotation_energy(problem, 90.0),
                                                   rel=1e-10, abs=0.0)


# --- the plane-mode diagnosis -----------------------------------------------------------


def test_the_plane_stress_equivalent_has_the_plane_stress_lame_parameters():
    from adapters.lame import lame_parameters

    problem = cases.build("bending2d", 0)
    equivalent = plane_stress_equivalent(problem)
    assert lame_parameters(equivalent.material, 2) == pytest.approx(
        lame_parameters(problem.material, 2, "stress"), rel=1e-14)


@pytest.mark.parametrize("key", ["bending2d-stvk", "compression2d"])
def test_a_nonlinear_solve_in_plane_stress_is_named(key):
    """Negative test: scikit-fem with the plane-stress λ* where the Problem is plane strain
    (tests/fault_adapters.py's WrongPlaneModeAdapter) fails the step comparison and the
    diagnosis names the plane mode, not the law."""
    problem, oracle = problem_and_oracle(key)
    wrong = solved("tests.fault_adapters:WrongPlaneModeAdapter", problem)
    tolerance, _ = newton_tolerance(problem, oracle)
    assert step_comparison(problem, wrong, oracle).max_relative > 1e2 * tolerance
    sentence = diagnose_nonlinear(problem, wrong, oracle)
    assert sentence is not None and sentence.startswith("computed in plane stress"), sentence


@pytest.mark.parametrize("key", ["bending2d-stvk", "compression2d"])
def test_a_correct_nonlinear_solve_has_no_diagnosis(key):
    problem, oracle = problem_and_oracle(key)
    assert diagnose_nonlinear(problem, solved("skfem", problem), oracle) is None
