"""Inputs that are valid in type but extreme, or of the wrong type: a clear error naming
the parameter, never a numpy traceback from deep inside a builder or solver.

- A material parameter given as text (``--param nu=abc``) or as a bool is rejected by the
  case registry before the builder runs (``CaseError``) and by ``femcheck.validation`` for
  a Problem built by hand (``InvalidMaterial``), naming the parameter and its value.
"""

from __future__ import annotations

import re

import pytest

import cases
from cases.registry import CaseError, positive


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
    import numpy as np

    problem = cases.build("cantilever", 0, E=30_000_000, nu=np.float64(0.3), P=np.int64(1000))
    assert problem.material.E == 3e7 and problem.material.nu == 0.3


@pytest.mark.parametrize("value", ["1.0", True, None, float("nan"), float("inf"), 0, -2.0])
def test_positive_rejects_non_numbers_and_non_positive_values(value):
    with pytest.raises(CaseError, match=rf"parameter L = {re.escape(repr(value))} must be a "
                                        "finite number > 0"):
        positive(L=value)


def test_positive_accepts_positive_numbers():
    import numpy as np

    positive(L=1, D=2.5, H=np.float32(0.5))
