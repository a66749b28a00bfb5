"""Arithmetic expressions of x, y, z for case files, parsed safely and differentiated exactly.

A case file gives loads, prescribed values and exact solutions as strings such as
``"p*a**2/(E*(b**2 - a**2)) * x"``. They are parsed with Python's ``ast`` and only a
whitelist is accepted: numbers, the coordinates ``x``, ``y``, ``z``, named constants (the
file's ``constants`` table, E and nu), ``+ - * / **``, unary minus and the functions in
``FUNCTIONS``. Anything else (attributes, subscripts, comparisons, other names or calls) is
an ``ExpressionError`` naming the offending token; nothing is ever passed to ``eval``.
Time ``t`` is a name only where time exists (``parse_expression(..., time=True)``: the
loads, prescribed values and initial state of a case file with a ``[dynamics]`` table);
elsewhere it is refused with its own reason, naming the token (``TIME``).

``Expression.values(points)`` evaluates on (n, dim) coordinates; ``Expression.gradient``
evaluates the exact derivative by forward-mode differentiation (a value and its gradient
carried through every operation), so an exact solution needs no hand-written gradient.
``Expression.time_derivative()`` is ∂/∂t as a new expression (the tree differentiated by
the chain rule): a prescribed motion's velocity and acceleration, which Baumgarte's
constraint of the explicit integrators needs.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

COORDINATES = ("x", "y", "z")

#: time: a name of an expression only where time exists (a case file's [dynamics]: its
#: loads and prescribed values, evaluated at each time step); in a static case it is refused.
TIME = "t"


class ExpressionError(ValueError):
    """An expression that is not in the grammar; ``token`` is the offending piece."""

    def __init__(self, text: str, token: str, message: str):
        super().__init__(f"{message} in {text!r}")
        self.text, self.token = text, token


@dataclass(frozen=True)
class Dual:
    """A value (n,) and its gradient (n, dim) with respect to the coordinates."""

    value: np.ndarray
    grad: np.ndarray


def _chain(outer: Callable, derivative: Callable) -> Callable:
    """f(a) on a plain array or a Dual (f'(a) · ∇a)."""
    def apply(a):
        if isinstance(a, Dual):
            return Dual(outer(a.value), derivative(a.value)[:, None] * a.grad)
        return outer(a)
    return apply


# name -> (function of plain arrays or Duals, number of arguments)
FUNCTIONS: dict[str, tuple[Callable, int]] = {
    "sin": (_chain(np.sin, np.cos), 1),
    "cos": (_chain(np.cos, lambda a: -np.sin(a)), 1),
    "tan": (_chain(np.tan, lambda a: 1.0 / np.cos(a) ** 2), 1),
    "exp": (_chain(np.exp, np.exp), 1),
    "log": (_chain(np.log, lambda a: 1.0 / a), 1),
    "sqrt": (_chain(np.sqrt, lambda a: 0.5 / np.sqrt(a)), 1),
    "abs": (_chain(np.abs, np.sign), 1),
    "sinh": (_chain(np.sinh, np.cosh), 1),
    "cosh": (_chain(np.cosh, np.sinh), 1),
    "tanh": (_chain(np.tanh, lambda a: 1.0 - np.tanh(a) ** 2), 1),
    "asin": (_chain(np.arcsin, lambda a: 1.0 / np.sqrt(1.0 - a**2)), 1),
    "acos": (_chain(np.arccos, lambda a: -1.0 / np.sqrt(1.0 - a**2)), 1),
    "atan": (_chain(np.arctan, lambda a: 1.0 / (1.0 + a**2)), 1),
}
CONSTANTS = {"pi": np.pi}


def _atan2(a, b):
    """atan2(y, x), the angle of (x, y); ∇ = (x ∇y − y ∇x) / (x² + y²)."""
    ya, xb = _value(a), _value(b)
    angle = np.arctan2(ya, xb)
    if not isinstance(a, Dual) and not isinstance(b, Dual):
        return angle
    return Dual(angle, (xb[:, None] * _grad(a, ya) - ya[:, None] * _grad(b, xb))
                / (xb**2 + ya**2)[:, None])


FUNCTIONS["atan2"] = (_atan2, 2)


def _value(a):
    return a.value if isinstance(a, Dual) else a


def _grad(a, like):
    return a.grad if isinstance(a, Dual) else np.zeros((len(like), 0))


def _lift(a, n: int, dim: int) -> Dual:
    if isinstance(a, Dual):
        return a
    return Dual(np.broadcast_to(np.asarray(a, dtype=float), (n,)), np.zeros((n, dim)))


def _binary(op: ast.operator, a, b, n: int, dim: int):
    if not isinstance(a, Dual) and not isinstance(b, Dual):
        return {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply,
                ast.Div: np.divide, ast.Pow: np.power}[type(op)](a, b)
    a, b = _lift(a, n, dim), _lift(b, n, dim)
    u, v = a.value, b.value
    if isinstance(op, ast.Add):
        return Dual(u + v, a.grad + b.grad)
    if isinstance(op, ast.Sub):
        return Dual(u - v, a.grad - b.grad)
    if isinstance(op, ast.Mult):
        return Dual(u * v, v[:, None] * a.grad + u[:, None] * b.grad)
    if isinstance(op, ast.Div):
        return Dual(u / v, (a.grad - (u / v)[:, None] * b.grad) / v[:, None])
    power = u**v
    if not b.grad.any():  # a constant exponent: d(u^c) = c u^(c-1) du, also for u ≤ 0
        return Dual(power, (v * u ** (v - 1.0))[:, None] * a.grad)
    return Dual(power, power[:, None] * (np.log(u)[:, None] * b.grad
                                         + (v / u)[:, None] * a.grad))


_OPERATORS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)
_SYMBOLS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**",
            ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitXor: "^",
            ast.BitAnd: "&", ast.BitOr: "|", ast.LShift: "<<", ast.RShift: ">>"}


@dataclass(frozen=True)
class Expression:
    """A parsed expression of the coordinates and named constants."""

    text: str
    constants: Mapping[str, float] = field(default_factory=dict)
    tree: ast.expr = field(default=None, compare=False, repr=False)

    def values(self, points: np.ndarray, t: float | None = None) -> np.ndarray:
        """The expression at each of the (n, dim) points (at time ``t``): (n,) floats."""
        points = np.asarray(points, dtype=float)
        with np.errstate(all="ignore"):  # a domain fault shows as non-finite, named by callers
            result = self._evaluate(self.tree, points, None, t)
        return np.broadcast_to(np.asarray(result, dtype=float), (len(points),)).copy()

    def gradient(self, points: np.ndarray, t: float | None = None) -> np.ndarray:
        """The exact gradient in space at each of the (n, dim) points: (n, dim)."""
        points = np.asarray(points, dtype=float)
        n, dim = points.shape
        with np.errstate(all="ignore"):
            result = self._evaluate(self.tree, points, dim, t)
        return _lift(result, n, dim).grad.copy()

    @property
    def uses_coordinates(self) -> bool:
        return any(isinstance(node, ast.Name) and node.id in COORDINATES
                   for node in ast.walk(self.tree))

    def time_derivative(self, order: int = 1) -> Expression:
        """∂^order/∂t^order of this expression, exact (symbolic chain rule on the tree)."""
        tree = self.tree
        for _ in range(order):
            tree = _d_dt(tree) if self.uses_time else ast.Constant(0.0)
        return Expression(f"d^{order}/dt^{order}({self.text})", self.constants, tree)

    @property
    def uses_time(self) -> bool:
        """Whether ``t`` is time here (not a constant of that name)."""
        return TIME not in self.constants and any(
            isinstance(node, ast.Name) and node.id == TIME for node in ast.walk(self.tree))

    def _evaluate(self, node: ast.expr, points: np.ndarray, dim: int | None,
                  t: float | None):
        n = len(points)
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in COORDINATES:
                axis = COORDINATES.index(node.id)
                if axis >= points.shape[1]:
                    raise ExpressionError(self.text, node.id, f"{node.id!r} is not a "
                                          f"coordinate of a {points.shape[1]}D mesh")
                if dim is None:
                    return points[:, axis]
                return Dual(points[:, axis], np.eye(dim)[axis][None, :].repeat(n, axis=0))
            if node.id == TIME and TIME not in self.constants:
                if t is None:
                    raise ExpressionError(self.text, TIME, "'t' (time) needs a time to be "
                                          "evaluated at")
                return float(t)
            return float(self.constants.get(node.id, CONSTANTS.get(node.id)))
        if isinstance(node, ast.UnaryOp):
            operand = self._evaluate(node.operand, points, dim, t)
            if isinstance(node.op, ast.UAdd):
                return operand
            return Dual(-operand.value, -operand.grad) if isinstance(operand, Dual) else -operand
        if isinstance(node, ast.BinOp):
            return _binary(node.op, self._evaluate(node.left, points, dim, t),
                           self._evaluate(node.right, points, dim, t), n, dim or 0)
        function, _ = FUNCTIONS[node.func.id]
        return function(*(self._evaluate(arg, points, dim, t) for arg in node.args))


def _num(value: float) -> ast.expr:
    return ast.Constant(float(value))


def _op(op: ast.operator, a: ast.expr, b: ast.expr) -> ast.expr:
    return ast.BinOp(a, op, b)


def _call(name: str, *args: ast.expr) -> ast.expr:
    return ast.Call(ast.Name(name, ast.Load()), list(args), [])


def _d_dt(node: ast.expr) -> ast.expr:
    """∂node/∂t (t the name ``TIME``; every other name a constant or a coordinate)."""
    if isinstance(node, ast.Constant):
        return _num(0.0)
    if isinstance(node, ast.Name):
        return _num(1.0 if node.id == TIME else 0.0)
    if isinstance(node, ast.UnaryOp):
        inner = _d_dt(node.operand)
        return ast.UnaryOp(ast.USub(), inner) if isinstance(node.op, ast.USub) else inner
    if isinstance(node, ast.BinOp):
        u, v, du, dv = node.left, node.right, _d_dt(node.left), _d_dt(node.right)
        if isinstance(node.op, (ast.Add, ast.Sub)):
            return _op(node.op, du, dv)
        if isinstance(node.op, ast.Mult):
            return _op(ast.Add(), _op(ast.Mult(), du, v), _op(ast.Mult(), u, dv))
        if isinstance(node.op, ast.Div):
            return _op(ast.Sub(), _op(ast.Div(), du, v),
                       _op(ast.Div(), _op(ast.Mult(), u, dv), _op(ast.Pow(), v, _num(2.0))))
        # u**v = exp(v log u): d = u**v (v' log u + v u'/u); with v constant, v u**(v−1) u'
        constant_exponent = not any(isinstance(n, ast.Name) and n.id == TIME
                                    for n in ast.walk(v))
        if constant_exponent:
            return _op(ast.Mult(), _op(ast.Mult(), v, _op(ast.Pow(), u, _op(ast.Sub(), v,
                                                                               _num(1.0)))), du)
        return _op(ast.Mult(), node, _op(ast.Add(), _op(ast.Mult(), dv, _call("log", u)),
                                         _op(ast.Div(), _op(ast.Mult(), v, du), u)))
    name, args = node.func.id, node.args
    if name == "atan2":  # atan2(y, x): (x y' − y x') / (x² + y²)
        y, x = args
        return _op(ast.Div(), _op(ast.Sub(), _op(ast.Mult(), x, _d_dt(y)),
                                  _op(ast.Mult(), y, _d_dt(x))),
                   _op(ast.Add(), _op(ast.Pow(), x, _num(2.0)), _op(ast.Pow(), y, _num(2.0))))
    u = args[0]
    outer = {  # f'(u) of each function of one argument
        "sin": lambda: _call("cos", u),
        "cos": lambda: ast.UnaryOp(ast.USub(), _call("sin", u)),
        "tan": lambda: _op(ast.Div(), _num(1.0), _op(ast.Pow(), _call("cos", u), _num(2.0))),
        "exp": lambda: _call("exp", u),
        "log": lambda: _op(ast.Div(), _num(1.0), u),
        "sqrt": lambda: _op(ast.Div(), _num(0.5), _call("sqrt", u)),
        "abs": lambda: _op(ast.Div(), _call("abs", u), u),
        "sinh": lambda: _call("cosh", u),
        "cosh": lambda: _call("sinh", u),
        "tanh": lambda: _op(ast.Sub(), _num(1.0), _op(ast.Pow(), _call("tanh", u), _num(2.0))),
        "asin": lambda: _op(ast.Div(), _num(1.0), _call("sqrt", _op(
            ast.Sub(), _num(1.0), _op(ast.Pow(), u, _num(2.0))))),
        "acos": lambda: ast.UnaryOp(ast.USub(), _op(ast.Div(), _num(1.0), _call("sqrt", _op(
            ast.Sub(), _num(1.0), _op(ast.Pow(), u, _num(2.0)))))),
        "atan": lambda: _op(ast.Div(), _num(1.0), _op(ast.Add(), _num(1.0),
                                                      _op(ast.Pow(), u, _num(2.0)))),
    }[name]
    return _op(ast.Mult(), outer(), _d_dt(u))


def parse_expression(text: str, constants: Mapping[str, float] | None = None, *,
                     time: bool = False) -> Expression:
    """``text`` parsed against the grammar (module docstring); ExpressionError otherwise.

    ``time``: whether ``t`` (time) is a name here; a constant named t is always a constant."""
    constants = dict(constants or {})
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as error:
        token = (error.text or text).strip()[max((error.offset or 1) - 1, 0):][:10]
        raise ExpressionError(text, token, f"not an arithmetic expression (syntax error at "
                              f"{token!r})") from None
    called = {id(node.func) for node in ast.walk(tree) if isinstance(node, ast.Call)}
    for node in ast.walk(tree):
        if id(node) not in called:  # a function's name is checked with its call
            _check_node(node, text, constants, time)
    return Expression(text, constants, tree)


def _check_node(node: ast.AST, text: str, constants: Mapping[str, float], time: bool) -> None:
    token = ast.get_source_segment(text.strip(), node) or type(node).__name__
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ExpressionError(text, token, f"{token} is not a number")
    elif isinstance(node, ast.Name):
        if node.id == TIME and TIME not in constants and not time:
            raise ExpressionError(text, node.id, "'t' (time) is for dynamics only: a case file "
                                  "is a static problem without a [dynamics] table, and with "
                                  "one only its loads and prescribed values may use t "
                                  "(docs/case-files.md, 'Time')")
        if (node.id not in COORDINATES and node.id not in constants and node.id not in CONSTANTS
                and not (time and node.id == TIME)):
            known = sorted({*COORDINATES, *constants, *CONSTANTS, *((TIME,) if time else ())})
            raise ExpressionError(text, node.id, f"unknown name {node.id!r} (known: "
                                  f"{', '.join(known)})")
    elif isinstance(node, ast.BinOp):
        if not isinstance(node.op, _OPERATORS):
            symbol = _SYMBOLS.get(type(node.op), type(node.op).__name__)
            raise ExpressionError(text, symbol, f"the operator {symbol!r} is not allowed "
                                  "(use + - * / **)")
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, (ast.USub, ast.UAdd)):
            raise ExpressionError(text, token, f"{token!r}: only unary + and - are allowed")
    elif isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in FUNCTIONS or node.keywords:
            called = ast.get_source_segment(text.strip(), node.func) or token
            raise ExpressionError(text, called, f"{called!r} is not an allowed function "
                                  f"(allowed: {', '.join(sorted(FUNCTIONS))})")
        if len(node.args) != FUNCTIONS[name][1]:
            raise ExpressionError(text, token, f"{name} takes {FUNCTIONS[name][1]} "
                                  f"argument(s); got {len(node.args)} in {token!r}")
    elif not isinstance(node, (ast.operator, ast.unaryop, ast.expr_context)):
        raise ExpressionError(text, token, f"{token!r} is not allowed in an arithmetic "
                              "expression")
