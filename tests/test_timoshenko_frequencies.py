"""Timoshenko beam theory as the reference the 2D slender cantilever converges to, and the
configurable `femcheck dynamics` (case, levels, parameters, modes)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from femcheck.cases.dynamic_scenes import euler_bernoulli_frequencies
from femcheck.dynamics_crosscheck.frequencies import (
    AGREES,
    DISAGREES,
    INCONCLUSIVE,
    TIMOSHENKO_BAND,
    frequencies,
    frequency_limits,
    frequency_table,
    timoshenko_verdict,
)
from femcheck.dynamics_crosscheck.timoshenko_beam import timoshenko_frequencies


def _shear_correction(slenderness: float) -> np.ndarray:
    beam = dict(D=1.0, E=1000.0, rho=1.0)
    timoshenko = timoshenko_frequencies(L=slenderness, nu=0.3, n_modes=3, **beam)
    return timoshenko / euler_bernoulli_frequencies(L=slenderness, n_modes=3, **beam) - 1


def test_timoshenko_tends_to_euler_bernoulli_as_the_square_of_the_slenderness():
    at_200, at_2000 = _shear_correction(200.0), _shear_correction(2000.0)
    # shear and rotary inertia only lower ω, by a term ∝ (D/L)²: ten times more slender,
    # a hundred times closer (the next term, ∝ (D/L)⁴, moves the ratio by ~1e-4 relative)
    assert np.all(at_200 < 0) and np.all(at_2000 < 0)
    np.testing.assert_allclose(at_200 / at_2000, 100.0, rtol=1e-3)
    assert np.all(np.abs(at_2000) < 1e-5)


def test_a_beam_with_shear_beyond_its_cut_off_is_refused():
    with pytest.raises(ValueError, match="below the shear cut-off"):
        timoshenko_frequencies(L=1.0, D=1.0, E=1000.0, nu=0.3, rho=1.0, n_modes=3)


@pytest.fixture(scope="module")
def oracle_limits() -> pd.DataFrame:
    return frequency_limits(frequency_table((1, 2, 3, 4), ("reference",), 3))


def test_the_2d_cantilever_converges_to_timoshenko_not_to_euler_bernoulli(oracle_limits):
    limits = oracle_limits.set_index("mode")
    # P1 eigenvalues converge at order 2 (pre-asymptotic band ±0.1 on levels 2-4)
    assert np.all(np.abs(limits["order"] - 2.0) < 0.1), limits["order"]
    assert limits["agrees_with_timoshenko"].all(), limits["limit_vs_timoshenko"]
    assert (limits["timoshenko_verdict"] == AGREES).all()
    # the negative: modes 2 and 3 are outside the band around Euler–Bernoulli (measured
    # −1.3 %, −3.0 %): the band tells the theories apart
    assert np.all(np.abs(limits.loc[[2, 3], "limit_vs_euler_bernoulli"]) > 5 * TIMOSHENKO_BAND)


def test_the_verdict_is_the_band_then_the_band_widened_by_the_gci():
    band = TIMOSHENKO_BAND
    assert timoshenko_verdict(-0.9 * band, 0.05) == AGREES
    assert timoshenko_verdict(1.1 * band, 0.0) == DISAGREES  # no uncertainty: the band
    assert timoshenko_verdict(-1.1 * band, 0.05) == INCONCLUSIVE
    assert timoshenko_verdict(band + 0.049, 0.05) == INCONCLUSIVE
    assert timoshenko_verdict(-(band + 0.051), 0.05) == DISAGREES


def test_a_limit_from_coarse_levels_is_inconclusive_not_a_disagreement():
    # levels 0-2 are pre-asymptotic (order 1.75-1.78, GCI 3.8 %): their limit lies 0.39 %
    # below Timoshenko, outside the band, while levels 2-4 put it 0.06-0.12 % above
    limits = frequency_limits(frequency_table((0, 1, 2), ("reference",), 3))
    distance = limits["limit_vs_timoshenko"].abs()
    assert np.all(distance > TIMOSHENKO_BAND) and np.all(distance < limits["gci_fine"])
    assert (limits["timoshenko_verdict"] == INCONCLUSIVE).all()


def test_a_wrong_solver_disagrees_with_timoshenko_beyond_the_gci():
    def too_stiff(problem, n_modes, mass):  # every ω 3 % high: a wrong mass or stiffness
        return 1.03 * frequencies("reference", problem, n_modes, mass)

    table = frequency_table((1, 2, 3), ("reference",), 2, solvers={"too_stiff": too_stiff})
    limits = frequency_limits(table).set_index("framework")
    # levels 1-3: GCI 0.89 %, so 3 % is beyond the band widened by it
    assert (limits.loc["too_stiff", "gci_fine"] < 0.01).all()
    assert (limits.loc["too_stiff", "timoshenko_verdict"] == DISAGREES).all()
    assert (limits.loc["reference", "timoshenko_verdict"] == AGREES).all()


def test_the_limits_need_three_levels():
    assert frequency_limits(frequency_table((0, 1), ("reference",), 1)).empty


def test_femcheck_dynamics_takes_the_case_levels_parameters_and_modes(tmp_path):
    from femcheck.cli import main

    status = main(["dynamics", "--levels", "0,1,2", "--modes", "2", "--param", "nu=0.25",
                   "--report-dir", str(tmp_path)])
    table = pd.read_csv(tmp_path / "frequencies.csv")
    limits = pd.read_csv(tmp_path / "frequency_limits.csv")
    assert sorted(table["mode"].unique()) == [1, 2]
    assert sorted(table["level"].unique()) == [0, 1, 2]
    assert set(limits["framework"]) == set(table["framework"])
    # ν enters Timoshenko's shear modulus: the ν = 0.25 theory, not the default ν = 0.3's
    expected = timoshenko_frequencies(L=20.0, D=1.0, E=1000.0, nu=0.25, rho=1.0, n_modes=2)
    np.testing.assert_allclose(table["omega_timoshenko"].to_numpy()[:2], expected, rtol=1e-12)
    # three coarse levels (0-2) are pre-asymptotic: their limits are inconclusive, which
    # the page says and the exit status does not count
    assert (limits["timoshenko_verdict"] == INCONCLUSIVE).all()
    page = (tmp_path / "index.md").read_text()
    assert f"{len(limits)} Richardson limits outside the" in page and "inconclusive" in page
    trajectories = pd.read_csv(tmp_path / "trajectories.csv")
    failed = (~trajectories["agrees"]).sum() + (~table["agrees"]).sum()  # Kratos' tet mass
    assert status == (1 if failed else 0)


@pytest.mark.parametrize("argv, phrase", [
    (["--modes", "0"], "--modes must be at least 1"),
    (["--param", "nu"], "--param expects NAME=VALUE"),
    (["--param", "poisson=0.3"], "has no parameter 'poisson'"),
    (["--case", "nonsense"], "unknown case 'nonsense'"),
])
def test_bad_dynamics_options_are_usage_errors(capsys, tmp_path, argv, phrase):
    from femcheck.cli import main

    assert main(["dynamics", *argv, "--report-dir", str(tmp_path)]) == 2
    assert phrase in capsys.readouterr().err
