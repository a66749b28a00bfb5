"""The nonlinear studies of ``femcheck stress`` (large rotation, the slides' artifact) and the
plane-mode diagnosis, with their negative tests (a code whose energy is not rotation
invariant, or that solves in plane stress, must fail and be named)."""

from __future__ import annotations

import numpy as np
import pytest
from hyperelastic_contract import problem_and_oracle, solved

from femcheck import cases
from femcheck.adapters import get_adapter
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
from femcheck.stress.small_load import fitted_exponent, small_load_study
from femcheck.stress.strong_compression import (
    compression_study,
    peak_stretch,
    squeezed_block,
    stretches,
    stvk_peak,
    uniaxial_force,
)
from femcheck.stress.studies import (
    compression_findings,
    rotation_findings,
    small_load_findings,
)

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
    from femcheck.adapters.lame import lame_parameters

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


# --- StVK under strong compression ------------------------------------------------------


def test_stvk_peak_is_found_at_one_over_root_three_through_the_frameworks():
    table = compression_study(steps=20, adapters=("reference", "skfem"))
    findings = compression_findings(table)
    statuses = [status for status, _ in findings]
    # per adapter: forces ok + the StVK peak (a warning: the law's weakness), NH ok + ok
    assert statuses == ["ok", "warn", "ok", "warn", "ok", "ok", "ok", "ok"], findings
    assert all("1/√3 = 0.577350" in text for status, text in findings if status == "warn")


def test_the_peak_of_a_cubic_is_found_exactly_and_a_monotone_force_has_none():
    problem = squeezed_block("stvk")
    s = stretches(problem)
    found = peak_stretch(s, uniaxial_force("stvk", s, problem))
    assert found == pytest.approx(stvk_peak(problem), rel=1e-12)
    assert np.isnan(peak_stretch(s, uniaxial_force("neo_hookean", s, problem))[0])


def test_a_wrong_peak_is_a_failure():
    """Negative test: forces of a code whose StVK modulus is 10 % off peak at the same
    stretch but with another force, which must fail (not pass as the known weakness)."""
    table = compression_study(laws=("stvk",), steps=20, adapters=("reference",))
    table["force"] *= 1.1
    statuses = [status for status, _ in compression_findings(table)]
    assert statuses == ["fail", "fail"]


def test_squeezing_through_zero_is_refused():
    with pytest.raises(ValueError, match="final_stretch"):
        squeezed_block("stvk", final_stretch=-0.1)


def _inverted_compression():
    """compression2d under StVK at p = 3 > its limit load: no right-side-out equilibrium."""
    return cases.build("compression2d", 0, law="stvk", p=3.0, steps=8)


def test_an_inverted_equilibrium_is_not_admitted():
    """Negative test: a Solution whose last step turns an element inside out (the block's
    top pushed below its bottom) is refused at admission, naming the element and step."""
    from dataclasses import replace

    from femcheck.admission import admit

    problem, oracle = problem_and_oracle("compression2d")
    flipped = oracle.step_displacements.copy()
    flipped[-1, :, 1] = -2.0 * problem.mesh.points[:, 1]
    bad = replace(oracle, step_displacements=flipped, displacement=flipped[-1])
    result = admit(bad, problem, "flipper")
    assert result.status == "failed"
    assert "inverted at load factor 1" in result.reason and "J = det F" in result.reason
    assert admit(oracle, problem, "reference").status == "ok"


@pytest.mark.fenicsx
def test_fenicsx_inverted_stvk_equilibrium_is_refused():
    """Beyond StVK's limit load on compression2d there is no right-side-out equilibrium, and
    nothing FEniCSx returns may pass: its Newton converges to a mirrored state (J ≈ −1.08)
    and reports it as ok, which admission must refuse as inverted (the oracle raises
    InvertedElement); or it does not converge at all. Which of the two depends on the last
    bit of the JIT's code: FFCx wrote the facet quadrature table 0.7886751345948129 in one
    process and 0.788675134594813 in another, the same form, and the cached module decides
    (both outcomes seen, with identical sources). test_an_inverted_equilibrium_is_not_admitted
    checks the refusal itself on a fixed flipped Solution."""
    from femcheck.admission import admit

    problem = _inverted_compression()
    adapter = get_adapter("fenicsx")
    ok, reason = adapter.available()
    if not ok:
        pytest.skip(reason)
    solution = adapter.solve(problem, {})
    verdict = admit(solution, problem, "fenicsx")
    assert verdict.status == "failed"
    if solution.status == "ok":  # Newton reached the mirrored state: refused, and why
        assert "inverted" in verdict.reason
    else:
        assert "Newton did not converge" in solution.reason


# --- the small-load limit ---------------------------------------------------------------


def test_every_nonlinear_code_approaches_its_linear_solution_as_the_load_squared():
    table = small_load_study(cases=("bending2d",), fractions=(0.004, 0.008, 0.016),
                             adapters=("reference", "skfem"))
    findings = small_load_findings(table)
    assert [status for status, _ in findings] == ["ok", "ok"], findings
    for _, part in table.groupby("adapter"):
        assert fitted_exponent(part["load_fraction"], part["difference"]) == pytest.approx(
            2.0, abs=0.1)


def test_a_linear_solve_labelled_nonlinear_fails_the_small_load_limit():
    """Negative test: a code that answers the nonlinear Problem linearly has no difference
    to fit (0 at every load): the finding must not pass."""
    table = small_load_study(cases=("bending2d",), fractions=(0.004, 0.008),
                             adapters=("tests.fault_adapters:CauchyStrainAdapter",))
    assert (table["difference"] == 0.0).all()
    with np.errstate(divide="ignore", invalid="ignore"):
        (status, _), = small_load_findings(table)
    assert status == "fail"


@pytest.mark.fenicsx
@pytest.mark.parametrize("case", ["bending2d", "bending3d"])
def test_fenicsx_converges_at_small_loads(case):
    """FEniCSx's Newton used to stall above its bar at small loads (a first-step scale of
    ‖f‖ only, no round-off rule): it must converge like the oracle."""
    table = small_load_study(cases=(case,), fractions=(0.002,), adapters=("fenicsx",))
    assert (table["status"] == "ok").all(), table["reason"].tolist()


# --- femcheck bench --nonlinear ---------------------------------------------------------


def test_bench_nonlinear_measures_newton_steps_against_the_linear_assembly():
    from femcheck.work_precision.newton_cost import CASES, measure_newton_cost

    table = measure_newton_cost(adapters=("reference",), repeats=1)
    assert list(table["case"]) == list(CASES)
    assert (table["status"] == "ok").all(), table["reason"].tolist()
    # what the row says is what it measured: time per step = Newton time / iterations
    assert np.allclose(table["per Newton step s"], table["Newton s"] / table["Newton its"],
                       rtol=1e-12)
    assert np.allclose(table["step / linear assembly"],
                       table["per Newton step s"] / table["linear assembly s"], rtol=1e-12)
    assert (table["Newton its"] >= table["load steps"]).all()


def test_bench_nonlinear_fails_when_a_solve_fails(capsys):
    from femcheck.cli import main
    from femcheck.usage import EXIT_FAIL

    status = main(["bench", "--nonlinear", "--repeats", "1", "--quiet",
                   "--adapters", "tests.fault_adapters:RaisingSolveAdapter"])
    assert status == EXIT_FAIL
    assert "stiffness matrix is singular at dof 3" in capsys.readouterr().out


def test_past_the_limit_load_stvk_has_no_equilibrium_and_neo_hookean_has_one():
    from femcheck.stress.strong_compression import force_control_study
    from femcheck.stress.studies import force_control_findings

    table = force_control_study(adapters=("reference", "skfem"))
    statuses = [status for status, _ in force_control_findings(table)]
    assert statuses == ["warn", "warn", "ok", "ok"], table["reason"].tolist()


def test_a_stvk_equilibrium_past_the_limit_load_is_a_failure():
    """Negative test: a code answering linearly (right side out at any load) returns a
    StVK 'equilibrium' the oracle does not have: a failure, not the known weakness."""
    from femcheck.stress.strong_compression import force_control_study
    from femcheck.stress.studies import force_control_findings

    table = force_control_study(laws=("stvk",),
                                adapters=("tests.fault_adapters:CauchyStrainAdapter",))
    (status, text), = force_control_findings(table)
    assert status == "fail" and "where the oracle finds none" in text


def test_a_skipping_adapter_is_a_warning_not_a_failure():
    import pandas as pd

    table = pd.DataFrame([{"dim": 2, "law": "stvk", "angle": 10.0, "adapter": "x",
                           "status": "skipped", "reason": "needs an extra"}])
    assert rotation_findings(table) == [("warn", "2D stvk through x: skipped: needs an extra")]


def test_a_failed_compression_run_is_named_by_its_own_reason():
    """Negative test: a squeeze that solves at the first stretch and fails at the second is
    a failure carrying the failed run's reason (not the first run's empty one)."""
    import pandas as pd

    table = pd.DataFrame([{"law": "stvk", "adapter": "x", "stretch": s, "status": status,
                           "reason": reason}
                          for s, status, reason in ((0.9, "ok", ""),
                                                    (0.5, "failed", "element 3 inverted"))])
    assert compression_findings(table) == [
        ("fail", "stvk through x: the solve failed: element 3 inverted")]


def test_every_failed_small_load_is_named_with_its_load():
    import pandas as pd

    table = pd.DataFrame([{"case": "bending2d", "law": "stvk", "adapter": "x",
                           "load_fraction": f, "status": status, "reason": reason}
                          for f, status, reason in ((0.004, "failed", "no convergence"),
                                                    (0.008, "ok", ""),
                                                    (0.016, "failed", "LU failed"))])
    assert small_load_findings(table) == [
        ("fail", "bending2d (stvk) through x: the solve failed at load 0.004: no convergence; "
                 "0.016: LU failed")]
