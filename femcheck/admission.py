"""Admission: every Solution is checked against its contract where it enters the harness.

An adapter is user code; what it returns (fresh from an isolated child or read back from
the cache) is checked here before anything analyses, caches or reports it. A Solution
that breaks the contract (contracts/solution.py) becomes a failed Solution whose reason
names the adapter and what was wrong, so one bad adapter costs its own row only.
"""

from __future__ import annotations

import math
import typing

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution, SolverInfo, Status, failed

STATUSES = typing.get_args(Status)

# ½uᵀKu of a sound solve is ≥ 0; it may dip below only by round-off, relative to the
# energy scale of the solve (the external work fᵀu, equal to 2·½uᵀKu without
# prescribed displacements).
ENERGY_ROUNDOFF = 1e-10


class Inadmissible(ValueError):
    """What is wrong with a Solution (the message names the field and what was expected)."""


def admit(solution: object, problem: Problem, adapter: str) -> Solution:
    """``solution`` when it keeps the Solution contract for ``problem``, else a failed one.

    A Solution that is not "ok" is passed on as it is (its reason says why); an "ok" one
    must carry a displacement of shape (n_nodes, dim), finite and small enough that its
    squared norms do not overflow, reactions of the same shape (or none), finite energies
    and a label for this case and level.
    """
    try:
        check_solution(solution, problem)
    except Inadmissible as error:
        return failed(adapter, problem.name, problem.level,
                      f"{adapter} returned an invalid result: {error}")
    return solution


def check_solution(solution: object, problem: Problem) -> None:
    """Raise Inadmissible naming the first way ``solution`` breaks the contract."""
    if not isinstance(solution, Solution):
        raise Inadmissible(f"a {type(solution).__name__}, expected a femcheck Solution")
    if solution.status not in STATUSES:
        raise Inadmissible(f"status {solution.status!r}, expected one of {', '.join(STATUSES)}")
    if not isinstance(solution.reason, str):
        raise Inadmissible(f"reason is a {type(solution.reason).__name__}, expected a string")
    if not solution.ok:
        return
    if (solution.case, solution.level) != (problem.name, problem.level):
        raise Inadmissible(f"a Solution for case {solution.case!r} level {solution.level}, "
                           f"expected case {problem.name!r} level {problem.level}")
    shape = (problem.mesh.n_nodes, problem.dim)
    solution.displacement = _nodal_field("displacement", solution.displacement, shape,
                                         required=True)
    solution.reactions = _nodal_field("reactions", solution.reactions, shape, required=False)
    for name in ("strain_energy", "external_work"):
        _finite_number(name, getattr(solution, name))
    _energy_not_negative(solution.strain_energy, solution.external_work)
    _check_steps(solution, shape)
    _no_inverted_element(solution, problem)
    if solution.solver is not None and not isinstance(solution.solver, SolverInfo):
        raise Inadmissible(f"solver is a {type(solution.solver).__name__}, "
                           "expected a SolverInfo or None")
    if not isinstance(solution.timings, dict) or not all(
            isinstance(seconds, (int, float)) and math.isfinite(seconds)
            for seconds in solution.timings.values()):
        raise Inadmissible(f"timings {solution.timings!r}, "
                           "expected a dict of finite seconds per phase")


def _check_steps(solution: Solution, shape: tuple[int, int]) -> None:
    """A nonlinear solve's per-step fields: one (n_nodes, dim) field per LoadStep each."""
    for name in ("step_displacements", "step_reactions"):
        values = getattr(solution, name)
        if values is None:
            continue
        values = np.asarray(values)
        if values.ndim != 3 or len(values) != len(solution.steps):
            raise Inadmissible(f"{name} of shape {values.shape}, expected "
                               f"({len(solution.steps)}, {shape[0]}, {shape[1]}): one field "
                               "per load step")
        for k, field in enumerate(values):
            _nodal_field(f"{name}[{k}]", field, shape, required=True)


def _no_inverted_element(solution: Solution, problem: Problem) -> None:
    """A finite-strain equilibrium keeps every element right side out: J = det F > 0 at
    every step (StVK's energy is finite for J ≤ 0, so a code may converge to a mirrored,
    inverted state and call it a solution; the oracle refuses one, see
    reference.nonlinear.newton). J per element is its deformed over its reference measure."""
    from femcheck.contracts.geometry import signed_measures

    if not problem.nonlinear:
        return
    points, cells = problem.mesh.points, problem.mesh.cells
    reference = signed_measures(points, cells)
    fields = (solution.step_displacements if solution.step_displacements is not None
              else [solution.displacement])
    factors = [step.load_factor for step in solution.steps] or [1.0]
    for factor, field in zip(factors, fields):
        J = signed_measures(points + np.asarray(field, dtype=float), cells) / reference
        if not np.all(J > 0.0):
            element = int(np.flatnonzero(~(J > 0.0))[0])
            raise Inadmissible(f"element {element} inverted at load factor {factor:g}: "
                               f"J = det F = {J[element]:.3e} ≤ 0 (a {problem.material.law} "
                               "equilibrium must keep every element right side out)")


def _nodal_field(name: str, values: object, shape: tuple[int, int],
                 required: bool) -> np.ndarray | None:
    """``values`` as a float array of ``shape``; None allowed unless ``required``."""
    if values is None:
        if required:
            raise Inadmissible(f"status 'ok' but no {name}, "
                               f"expected an array of shape {shape} (n_nodes, dim)")
        return None
    array = np.asarray(values)
    if array.dtype.kind not in "iuf":
        raise Inadmissible(f"{name} of dtype {array.dtype}, expected real numbers (float)")
    if array.shape != shape:
        raise Inadmissible(f"{name} of shape {array.shape}, expected {shape} (n_nodes, dim)")
    array = array.astype(float, copy=False)
    bad = ~np.isfinite(array).all(axis=1)
    if bad.any():
        node = int(np.flatnonzero(bad)[0])
        raise Inadmissible(f"{name} is not finite at {int(bad.sum())} node(s), "
                           f"first at node {node}: {array[node].tolist()}")
    # Norms and differences square the values: beyond this they overflow to inf and no
    # comparison, error norm or tolerance is meaningful.
    limit = math.sqrt(np.finfo(float).max / max(array.size, 1))
    largest = float(np.abs(array).max(initial=0.0))
    if largest > limit:
        raise Inadmissible(f"{name} reaches {largest:.3g}; above {limit:.3g} its squared norm "
                           "overflows float64 and it cannot be compared")
    return array


def _finite_number(name: str, value: object) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise Inadmissible(f"{name} is a {type(value).__name__}, expected a number or None")
    if not math.isfinite(value):
        raise Inadmissible(f"{name} = {value!r}, expected a finite number")


def _energy_not_negative(strain_energy: float | None, external_work: float | None) -> None:
    """½uᵀKu < 0 beyond round-off means an indefinite K: not a solution of elasticity."""
    if strain_energy is None or strain_energy >= 0.0:
        return
    scale = abs(external_work) if external_work is not None else 0.0
    if -strain_energy > ENERGY_ROUNDOFF * scale:
        raise Inadmissible(f"strain_energy = {strain_energy!r} < 0 "
                           f"(beyond round-off {ENERGY_ROUNDOFF:g} × |external work| = "
                           f"{ENERGY_ROUNDOFF * scale:.3g}); "
                           "½uᵀKu of an elastic body is ≥ 0")


__all__ = ["Inadmissible", "admit", "check_solution"]
