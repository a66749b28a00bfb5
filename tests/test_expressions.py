"""Case-file expressions: the whitelist grammar, its errors, values and exact gradients."""

from __future__ import annotations

import numpy as np
import pytest

from femcheck.cases.expressions import ExpressionError, parse_expression

POINTS = np.array([[0.3, 0.7, 1.1], [1.2, -0.4, 0.5], [2.0, 0.1, -0.3]])


@pytest.mark.parametrize("text, expected", [
    ("2*x + y**2 - z/4", lambda x, y, z: 2 * x + y**2 - z / 4),
    ("sin(pi*x)*exp(-y) + sqrt(1 + z**2)",
     lambda x, y, z: np.sin(np.pi * x) * np.exp(-y) + np.sqrt(1 + z**2)),
    ("-a*atan2(y, x) + log(x) * cosh(z)", lambda x, y, z: -2.5 * np.arctan2(y, x)
     + np.log(x) * np.cosh(z)),
    ("x**y", lambda x, y, z: x**y),
    ("abs(y) / (1 + tanh(x))", lambda x, y, z: np.abs(y) / (1 + np.tanh(x))),
])
def test_values_and_exact_gradients_match_numpy_and_central_differences(text, expected):
    parsed = parse_expression(text, {"a": 2.5})
    x, y, z = POINTS.T
    np.testing.assert_allclose(parsed.values(POINTS), expected(x, y, z), rtol=1e-14, atol=0)
    # central differences of step 1e-6 are accurate to ~1e-9 relative for these smooth,
    # O(1)-scaled functions (truncation h² ~ 1e-12, cancellation ε/h ~ 1e-10)
    step = 1e-6
    numeric = np.column_stack([
        (expected(*(POINTS + step * np.eye(3)[k]).T) - expected(*(POINTS - step * np.eye(3)[k]).T))
        / (2 * step) for k in range(3)])
    np.testing.assert_allclose(parsed.gradient(POINTS), numeric, rtol=1e-7, atol=1e-8)


def test_a_constant_expression_has_a_zero_gradient_and_broadcasts():
    parsed = parse_expression("3*pi/2")
    np.testing.assert_array_equal(parsed.values(POINTS), np.full(3, 1.5 * np.pi))
    np.testing.assert_array_equal(parsed.gradient(POINTS), np.zeros((3, 3)))
    assert not parsed.uses_coordinates


@pytest.mark.parametrize("text, token", [
    ("__import__('os').system('true')", "__import__"),
    ("x.real", "x.real"),
    ("x[0]", "x[0]"),
    ("x % 2", "%"),
    ("x if y else z", "x if y else z"),
    ("x < 1", "x < 1"),
    ("q * x", "q"),
    ("sin(x, y)", "sin(x, y)"),
    ("eval('1')", "eval"),
    ("'1' + x", "'1'"),
    ("lambda: 1", "lambda: 1"),
    ("x +", "x +"),
    ("True * x", "True"),
    ("not x", "not x"),
])
def test_anything_outside_the_grammar_is_refused_naming_the_token(text, token):
    with pytest.raises(ExpressionError) as error:
        parse_expression(text)
    assert token in error.value.token or error.value.token in token
    assert repr(text) in str(error.value)


def test_a_coordinate_the_mesh_does_not_have_is_named():
    parsed = parse_expression("x + z")
    with pytest.raises(ExpressionError, match="'z' is not a coordinate of a 2D mesh"):
        parsed.values(POINTS[:, :2])


def test_time_is_a_name_only_where_time_exists():
    """t with time=True is evaluated at the given time (its gradient is in space only);
    without it, t is refused naming the token; a t-expression needs a time to evaluate."""
    parsed = parse_expression("x*sin(2*t) + t**2", time=True)
    assert parsed.uses_time
    x = POINTS[:, 0]
    np.testing.assert_allclose(parsed.values(POINTS, 0.3), x * np.sin(0.6) + 0.09,
                               rtol=1e-15, atol=0)
    np.testing.assert_allclose(parsed.gradient(POINTS, 0.3)[:, 0], np.full(3, np.sin(0.6)),
                               rtol=1e-15, atol=0)
    with pytest.raises(ExpressionError, match="needs a time") as error:
        parsed.values(POINTS)
    assert error.value.token == "t"
    with pytest.raises(ExpressionError, match="'t' \\(time\\) is for dynamics only") as error:
        parse_expression("x*sin(2*t)")
    assert error.value.token == "t"
    assert not parse_expression("x*t", {"t": 2.0}).uses_time  # a constant named t


def test_an_unknown_name_beside_time_is_named_and_t_listed_as_known():
    with pytest.raises(ExpressionError, match=r"unknown name 'tau' \(known: .*\bt\b") as error:
        parse_expression("sin(tau*t)", time=True)
    assert error.value.token == "tau"


@pytest.mark.parametrize("text, first, second", [
    ("x*sin(3*t) + t**2", lambda x, t: 3 * x * np.cos(3 * t) + 2 * t,
     lambda x, t: -9 * x * np.sin(3 * t) + 2),
    ("exp(-t)*cos(2*t + x)", lambda x, t: -np.exp(-t) * (np.cos(2 * t + x)
                                                        + 2 * np.sin(2 * t + x)),
     lambda x, t: np.exp(-t) * (-3 * np.cos(2 * t + x) + 4 * np.sin(2 * t + x))),
    ("(1 + t)**t", lambda x, t: (1 + t)**t * (np.log(1 + t) + t / (1 + t)),
     lambda x, t: (1 + t)**t * ((np.log(1 + t) + t / (1 + t))**2
                                + 1 / (1 + t) + 1 / (1 + t)**2)),
    ("atan2(t, x + 1)/y", lambda x, t: (x + 1) / ((x + 1)**2 + t**2),
     lambda x, t: -2 * t * (x + 1) / ((x + 1)**2 + t**2)**2),
])
def test_time_derivatives_are_exact(text, first, second):
    """∂/∂t of the tree, once and twice, against the hand derivatives (1e-13: round-off of
    a few operations; "/y" checks that a coordinate is a constant in t)."""
    parsed = parse_expression(text, time=True)
    x, y, t = POINTS[:, 0], POINTS[:, 1], 0.37
    divide = y if "/y" in text else 1.0
    np.testing.assert_allclose(parsed.time_derivative(1).values(POINTS, t),
                               first(x, t) / divide, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(parsed.time_derivative(2).values(POINTS, t),
                               second(x, t) / divide, rtol=1e-13, atol=1e-14)
    static = parse_expression("x*sin(y)")
    assert not static.time_derivative(1).values(POINTS, t).any()
