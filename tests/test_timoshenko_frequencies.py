"""Timoshenko beam theory as the reference the 2D slender cantilever converges to, and the
configurable `femcheck dynamics` (case, levels, parameters, modes)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from femcheck.cases.dynamic_scenes import euler_bernoulli_frequencies
from femcheck.dynamics_crosscheck.frequencies import (
    TIMOSHENKO_BAND,
    frequency_limits,
    frequency_table,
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
    # the negative: modes 2 and 3 are outside the band around Euler–Bernoulli (measured
    # −1.3 %, −3.0 %): the band tells the theories apart
    assert np.all(np.abs(limits.loc[[2, 3], "limit_vs_euler_bernoulli"]) > 5 * TIMOSHENKO_BAND)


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
    # three coarse levels (0-2) are pre-asymptotic: the verdict follows the limits' column
    assert status == (0 if limits["agrees_with_timoshenko"].all() else 1)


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
