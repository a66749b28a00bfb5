"""A case file's ``[dynamics]`` table: the motion of a user's Problem over time.

``load_dynamic_case(path, level)`` returns a ``DynamicCase``: the Problem at t = 0, the
Problem at any time t (``problem_at``: the loads and Dirichlet values whose expressions use
``t`` evaluated at the nodes at t, the P1 nodal fields every code receives), the time step
and number of steps, the integrator, the mass, Kelvin–Voigt damping, the initial
displacement and velocity (expressions of x, y, z) and the probe compared over time.
The keys are declared and checked with the rest of the file (``cases.mesh_file``:
``DYNAMICS_KEYS``); docs/case-files.md documents them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from femcheck.cases.case_fields import FieldError, vector_field
from femcheck.cases.expressions import parse_expression
from femcheck.cases.mesh_file import (
    CaseFileError,
    dirichlet_rates_at,
    expression_constants,
    family_levels,
    loads_at,
    read_description,
)
from femcheck.cases.registry import build
from femcheck.contracts.problem import Problem

#: the defaults of the [dynamics] keys that have one (docs/case-files.md)
DYNAMICS_DEFAULTS = {"method": "implicit_euler", "mass": "consistent", "rho": 1.0,
                     "alpha": 10.0}


@dataclass(frozen=True)
class DynamicCase:
    """One level of a case file with a ``[dynamics]`` table, ready to integrate.

    ``problem`` is the Problem at t = 0; ``time_dependent`` whether some load or prescribed
    value uses t (else ``problem_at`` returns ``problem``); u0 and v0 are flat node-major.
    """

    path: Path
    label: str
    problem: Problem
    time_dependent: bool
    dt: float
    n_steps: int
    method: str
    mass: str
    damping: tuple[float, float] | None
    alpha: float
    u0: np.ndarray
    v0: np.ndarray
    probe: str

    @property
    def t_end(self) -> float:
        return self.n_steps * self.dt

    @property
    def probe_dof(self) -> int:
        probe = self.problem.probes[self.probe]
        return probe.node * self.problem.dim + probe.component

    def rates_at(self, t: float, order: int) -> Problem:
        """The Problem whose Dirichlet values are the ``order``-th time derivative of its
        prescribed values at t (velocity 1, acceleration 2): Baumgarte's constraint of
        explicit Euler follows a prescribed motion with them."""
        return replace(self.problem, dirichlet=dirichlet_rates_at(
            self._description, self.problem.mesh, self.path, float(t), order))

    def problem_at(self, t: float) -> Problem:
        """The Problem with its loads and Dirichlet values at time t."""
        if not self.time_dependent:
            return self.problem
        return replace(self.problem, **loads_at(self._description, self.problem.mesh,
                                                self.path, float(t)))

    @property
    def _description(self) -> dict:
        return read_description_cached(self.path)


_DESCRIPTIONS: dict[Path, tuple[float, dict]] = {}


def read_description_cached(path: Path) -> dict:
    """The checked description, read again only when the file changed (problem_at asks at
    every time step)."""
    stamp = path.stat().st_mtime_ns
    cached = _DESCRIPTIONS.get(path)
    if cached is None or cached[0] != stamp:
        _DESCRIPTIONS[path] = (stamp, read_description(path))
    return _DESCRIPTIONS[path][1]


def uses_time(description: dict) -> bool:
    """Whether an expression of the loads or prescribed values uses t (read after the
    Problem at t = 0 was built, so every expression parses)."""
    constants = expression_constants(description)
    values = list(description.get("body_force", []))
    for item in (*description.get("dirichlet", []), *description.get("tractions", [])):
        values += [*item.get("value", []), item.get("pressure", 0.0)]
    return any(parse_expression(value, constants, time=True).uses_time
               for value in values if isinstance(value, str))


def _initial(description: dict, key: str, problem: Problem, path: Path) -> np.ndarray:
    table = description["dynamics"]
    if key not in table:
        return np.zeros(problem.n_dofs)
    value = table[key]
    if len(value) != problem.dim:
        raise CaseFileError(path, f"dynamics.{key}", f"expected {problem.dim} numbers or "
                            f"expressions (the mesh is {problem.dim}D); got {value!r}")
    try:  # a field of x, y, z: t is refused (it is the state at t = 0)
        field = vector_field(value, problem.mesh.points, expression_constants(description),
                             f"dynamics.{key}")
    except FieldError as error:
        raise CaseFileError(path, error.key, str(error)) from None
    return field.ravel()


def load_dynamic_case(path: str | Path, level: int | None = None) -> DynamicCase:
    """The ``DynamicCase`` of the case file at ``path`` (its first level by default)."""
    path = Path(path).resolve()
    description = read_description_cached(path)
    if "dynamics" not in description:
        raise CaseFileError(path, "dynamics", "missing; femcheck dynamics --case-file needs a "
                            "[dynamics] table (dt, and t_end or steps)")
    level = family_levels(description)[0] if level is None else level
    problem = build("mesh_file", level, path=str(path), time=0.0)
    table = {**DYNAMICS_DEFAULTS, **description["dynamics"]}
    dt = float(table["dt"])
    if "steps" in table:
        n_steps = int(table["steps"])
    else:
        n_steps = int(round(table["t_end"] / dt))
        if n_steps < 1 or abs(n_steps * dt - table["t_end"]) > 1e-9 * table["t_end"]:
            raise CaseFileError(path, "dynamics.t_end", f"t_end = {table['t_end']} must be a "
                                f"whole number ≥ 1 of steps dt = {dt}")
    nodal = [name for name, probe in problem.probes.items() if probe.is_nodal_displacement]
    probe = table.get("probe", nodal[0] if nodal else None)
    if probe is None or probe not in nodal:
        raise CaseFileError(path, "dynamics.probe", f"expected the name of a displacement "
                            f"probe at a node (this file's: {nodal or 'none'}); got {probe!r}")
    damping = table.get("damping")
    return DynamicCase(
        path=path, label=path.stem, problem=problem, time_dependent=uses_time(description),
        dt=dt, n_steps=n_steps, method=table["method"], mass=table["mass"],
        damping=None if damping is None else (float(damping["c"]), float(damping["nu_vis"])),
        alpha=float(table["alpha"]),
        u0=_initial(description, "initial_displacement", problem, path),
        v0=_initial(description, "initial_velocity", problem, path), probe=probe)
