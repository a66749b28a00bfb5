"""The case registry: case name -> builder, and ``build`` that checks what it builds.

A case is a function ``builder(level, **params) -> Problem``. Registering it with ``@case``
records its keyword parameters and their defaults (from the signature), and wraps it so the
Problem it returns carries its name, level and the full parameter set actually used
(defaults filled in): ``build(problem.name, problem.level, **problem.params)`` rebuilds the
identical Problem, which is how a Problem crosses process boundaries.
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.validation import validate


class CaseError(ValueError):
    """A case asked for by a wrong name, level or parameter."""


class UnknownCase(CaseError):
    pass


class UnknownParameter(CaseError):
    pass


@dataclass(frozen=True)
class CaseInfo:
    """What the registry knows about a case.

    dims: the space dimension (0 for ``mesh_file``, where the file decides).
    levels: the refinement levels of the default suite (empty: not in the default suite).
    parameters: keyword parameter -> default (``inspect.Parameter.empty`` if required).
    """

    name: str
    builder: Callable[..., Problem]
    description: str
    dims: int
    levels: tuple[int, ...]
    has_exact: bool
    parameters: dict[str, Any]

    @property
    def required(self) -> tuple[str, ...]:
        return tuple(k for k, v in self.parameters.items() if v is inspect.Parameter.empty)


CASES: dict[str, CaseInfo] = {}


def case(name: str, *, dims: int, levels: tuple[int, ...], has_exact: bool,
         description: str) -> Callable:
    """Register ``builder(level, *, **params)`` under ``name``."""

    def register(builder: Callable[..., Problem]) -> Callable[..., Problem]:
        signature = inspect.signature(builder)
        parameters = {p.name: p.default for p in signature.parameters.values()
                      if p.kind is inspect.Parameter.KEYWORD_ONLY}

        @functools.wraps(builder)
        def wrapped(level: int, **params: Any) -> Problem:
            full = _full_parameters(name, parameters, params)
            if not isinstance(level, int) or isinstance(level, bool) or level < 0:
                raise CaseError(f"case {name!r}: level = {level!r} must be an integer ≥ 0")
            problem = builder(level, **full)
            return replace(problem, name=name, level=level, params=full)

        CASES[name] = CaseInfo(name, wrapped, description, dims, tuple(levels), has_exact,
                               parameters)
        return wrapped

    return register


def _full_parameters(name: str, parameters: dict[str, Any], given: dict[str, Any]) -> dict:
    unknown = sorted(set(given) - set(parameters))
    if unknown:
        raise UnknownParameter(
            f"case {name!r} has no parameter {', '.join(map(repr, unknown))}; "
            f"its parameters are {sorted(parameters)}")
    for key, value in given.items():
        _check_number_type(name, key, value, parameters[key])
    full = {**parameters, **given}
    missing = [k for k, v in full.items() if v is inspect.Parameter.empty]
    if missing:
        raise CaseError(f"case {name!r} needs parameter(s) {missing}")
    return full


def is_number(value: Any) -> bool:
    """A real number (int, float, numpy scalar) and not a bool (True is an int in Python,
    but E = True is a mistake, not 1.0)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _check_number_type(name: str, key: str, value: Any, default: Any) -> None:
    """A parameter whose default is a number must be given a number: a string from the
    command line (``--param nu=abc``) would otherwise reach the builder's arithmetic."""
    if is_number(default) and not is_number(value):
        raise CaseError(f"case {name!r}: parameter {key} = {value!r} ({type(value).__name__}) "
                        f"must be a number, like its default {default!r}")


def get(name: str) -> CaseInfo:
    """The registered case ``name``; an error listing the known cases otherwise."""
    try:
        return CASES[name]
    except KeyError:
        raise UnknownCase(f"unknown case {name!r}; the cases are {sorted(CASES)}") from None


def build(name: str, level: int, **params: Any) -> Problem:
    """Build case ``name`` at refinement ``level`` and validate it (deterministic)."""
    problem = get(name).builder(level, **params)
    validate(problem)
    return problem


def list_cases() -> list[CaseInfo]:
    """All registered cases, by name."""
    return [CASES[name] for name in sorted(CASES)]


def positive(**values: float) -> None:
    """Reject non-numeric (strings, bools), non-positive or non-finite geometric/load-size
    parameters, naming them."""
    for key, value in values.items():
        if not (is_number(value) and math.isfinite(value) and value > 0):
            raise CaseError(f"parameter {key} = {value!r} must be a finite number > 0")
