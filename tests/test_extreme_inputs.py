"""Inputs that are valid in type but extreme, or of the wrong type: a clear error naming
the parameter, never a numpy traceback from deep inside a builder or solver.

- A material parameter given as text (``--param nu=abc``) or as a bool is rejected by the
  case registry before the builder runs (``CaseError``) and by ``contracts.validation`` for
  a Problem built by hand (``InvalidMaterial``), naming the parameter and its value.
- An E so small or large that the solve's numbers leave double precision (E = 1e-300,
  1e300) is rejected naming E and the usable range; an E inside that range, however
  extreme, solves to the correctly scaled answer.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from femcheck import cases
from femcheck.cases.registry import CaseError, positive
from femcheck.contracts.validation import InvalidLoad, InvalidMaterial, usable_E_range


@pytest.mark.parametrize("name,params,culprit", [
    ("cantilever", dict(nu="abc"), "nu = 'abc'"),
    ("cantilever", dict(E="3e7x"), "E = '3e7x'"),
    ("square", dict(E=True), "E = True"),
    ("square", dict(thickness="1"), "thickness = '1'"),
    ("cantilever3d", dict(P=None), "P = None"),
    ("tetrahedron", dict(nu=[0.3]), "nu = [0.3]"),
])
def test_non_numeric_case_parameter_is_named(name, params, culprit):
    # Before: TypeError "unsupported operand type(s)" from the builder's arithmetic, or
    # (E=True) a Problem silently built with E = 1.
    with pytest.raises(CaseError, match=rf"case '{name}': parameter {re.escape(culprit)} .*"
                                        "must be a number"):
        cases.build(name, 0, **params)


def test_numeric_parameters_of_any_real_type_are_accepted():
    # ints for float parameters and numpy scalars are numbers: negative control.
    problem = cases.build("cantilever", 0, E=30_000_000, nu=np.float64(0.3), P=np.int64(1000))
    assert problem.material.E == 3e7 and problem.material.nu == 0.3


@pytest.mark.parametrize("value", ["1.0", True, None, float("nan"), float("inf"), 0, -2.0])
def test_positive_rejects_non_numbers_and_non_positive_values(value):
    with pytest.raises(CaseError, match=rf"parameter L = {re.escape(repr(value))} must be a "
                                        "finite number > 0"):
        positive(L=value)


def test_positive_accepts_positive_numbers():
    positive(L=1, D=2.5, H=np.float32(0.5))


# ---- extreme but valid E ---------------------------------------------------------------
#
# Every number of a solve (K's entries, loads, displacements, reactions, energies) must
# have a normal double as its square, since norms and energies are sums of squares. For
# the cantilever at level 1 (P = 1000, L = 48, D = 12) validation derives the usable E as
# about [4e-138, 1e144]; outside it the solve would overflow or underflow, so the Problem
# is rejected naming E and that range.


def test_tiny_E_is_rejected_naming_E_and_the_usable_range():
    # Before: the Problem was accepted; the solve gave displacements ~1e303 and the
    # harness died on a tolerance of inf (ValueError, no report).
    with pytest.raises(InvalidMaterial, match=r"material E = 1e-300 is too small.*"
                                              r"Usable E with these loads: \[") as info:
        cases.build("cantilever", 1, E=1e-300)
    assert info.value.parameter == "E"


def test_huge_E_is_rejected_naming_E_not_missing_constraints():
    # Before: accepted; K's entries overflowed to inf and every solver failed with "is the
    # body fully constrained against rigid motion?", which is not the problem.
    with pytest.raises(InvalidMaterial, match=r"material E = 1e\+300 is too large.*stiffness "
                                              r"matrix entries would be ~1\.3e\+300") as info:
        cases.build("cantilever", 1, E=1e300)
    assert info.value.parameter == "E"
    assert "constrained" not in str(info.value)


def test_usable_E_range_spans_all_practical_units():
    # Negative control: the range is not a guard against ordinary values. Steel in Pa on a
    # metre-size mesh (2e11), rubber in MPa (1e-3) and everything between must pass.
    low, high = usable_E_range(cases.build("cantilever", 1))
    assert low < 1e-100 and high > 1e100


@pytest.mark.parametrize("where", ["near the low end", "near the high end"])
def test_extreme_E_inside_the_range_solves_to_the_scaled_answer(where):
    # Loads fixed and the clamp's prescribed displacement ∝ 1/E (exact field): u ∝ 1/E
    # exactly, so E·u(E) must equal E₀·u(E₀) up to the direct solve's round-off
    # (κ·ε ≈ 1e-12 for this mesh; 1e-9 leaves room for SuperLU's pivoting on other
    # numbers). Finite, correctly scaled answers show the accepted range is usable. The
    # range counts the load-driven scales; this case's clamp values (∝ 1/E) narrow it by
    # about 1e4 at the low end, hence 1e6 inside each end.
    from femcheck.reference import solve

    nominal = cases.build("cantilever", 1)
    low, high = usable_E_range(nominal)
    E = low * 1e6 if where == "near the low end" else high / 1e6
    extreme = solve(cases.build("cantilever", 1, E=E))
    reference = solve(nominal)
    assert extreme.status == "ok" and np.isfinite(extreme.displacement).all()
    scaled = nominal.material.E * reference.displacement
    np.testing.assert_allclose(E * extreme.displacement, scaled, rtol=1e-9,
                               atol=1e-9 * np.abs(scaled).max())
    assert np.isclose(E * extreme.strain_energy, nominal.material.E * reference.strain_energy,
                      rtol=1e-9)


def test_applied_force_outside_the_double_range_is_named():
    # 1e200 on the square's loaded edge (length 1, thickness 1): a total force of 1e200,
    # whose square overflows whatever E is; the load is named, not E.
    with pytest.raises(InvalidLoad, match=r"the applied force \(~1\.0e\+200 in all\)"):
        cases.build("square", 0, pressure=(1e200, 0.0))


@pytest.mark.parametrize("E", ["1e-300", "1e300"])
def test_a_run_with_extreme_E_reports_the_error_instead_of_a_traceback(E, tmp_path, capsys):
    # Before: E = 1e-300 raised ValueError (atol = inf) out of main with no report; E =
    # 1e300 failed every solver with the rigid-motion hint. Now the build error naming E
    # is the recorded reason, and the report is written. (Whether it exits 1 or 2 is the
    # CLI's decision.)
    from femcheck.cli import main

    code = main(["run", "--cases", "cantilever", "--levels", "1", "--param", f"E={E}",
                 "--adapters", "reference", "--no-cache", "--quiet",
                 "--report-dir", str(tmp_path / "report"),
                 "--baseline-dir", str(tmp_path / "baselines")])
    output = capsys.readouterr()
    text = output.out + output.err
    assert code in (1, 2)
    assert f"material E = {float(E)!r} is too" in text
    assert "Traceback" not in text and "constrained against rigid motion" not in text
