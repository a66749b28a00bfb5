"""The dynamic runs compared between frameworks: a Problem, its damping, initial state and load.

The slides' Report #5 block (pressure on, then released), and a slender 2D and a 3D
cantilever released from their static deflection (``SCENES``); and a user's case file with
a ``[dynamics]`` table (``case_file_scene``), whose loads may be fields of x and t: the
oracle integrates the Problem at each time (``reference.dynamics``' ``loads_at``), every
framework its own load assembly of the same nodal fields (``load_basis``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Callable

import numpy as np

from femcheck.contracts.dynamic_system import DynamicSystem
from femcheck.contracts.problem import Problem, Traction
from femcheck.reference.dynamics import Trajectory, simulate

from .frequency_tolerance import FREQUENCY_FLOOR, rounding_sensitivity
from .integration import simulate_matrices
from .load_basis import LoadsInTime


@dataclass(frozen=True)
class Scene:
    """A dynamic run: the Problem, (c, ν_vis) or None, the initial state, the load in time
    (a schedule of the Problem's load, or ``loads_at``: the Problem at each time), the time
    span and step, the probed dof (node-major), the integrator and the mass."""

    name: str
    problem: Problem
    damping: tuple[float, float] | None
    u0: np.ndarray | None
    load_schedule: Callable[[float], float] | None
    t_end: float
    dt: float
    probe: str
    probe_dof: int
    loads_at: Callable[[float], Problem] | None = None
    rates_at: Callable[[float, int], Problem] | None = None
    v0: np.ndarray | None = None
    method: str = "implicit_euler"
    mass: str = "consistent"
    alpha: float = 10.0

    @property
    def n_steps(self) -> int:
        return int(round(self.t_end / self.dt))

    @cached_property
    def loads_in_time(self) -> LoadsInTime | None:
        """The loads at every step time, for the frameworks (None for a schedule)."""
        if self.loads_at is None:
            return None
        return LoadsInTime(self.loads_at, self.dt, self.n_steps,
                           self.rates_at if self.method != "implicit_euler" else None)

    def tolerance(self) -> float:
        """max(1e-10, (2 + ω₁ t_end)·s₁) for the trajectory differences between frameworks.

        s₁ = ``rounding_sensitivity`` of mode 1 (which dominates these motions): the initial
        energy ½u0ᵀKu0 moves by up to 2s₁ with K's rounding, and a frequency error s₁ω₁
        shifts the phase by s₁ω₁t, i.e. the displacement by up to that fraction of its
        amplitude. Stocky bodies are far below the 1e-10 floor of direct solves.
        """
        from femcheck.reference.modes import natural_frequencies

        omega = natural_frequencies(self.problem, 1).omega[0]
        sensitivity = rounding_sensitivity(self.problem, 1)[0]
        return max(FREQUENCY_FLOOR, (2.0 + omega * self.t_end) * sensitivity)

    def simulate_reference(self) -> Trajectory:
        """The oracle's own ``simulate`` of this scene (its loads at each time built and
        integrated by the oracle)."""
        return simulate(self.problem, t_end=self.t_end, dt=self.dt, damping=self.damping,
                        load_schedule=self.load_schedule, u0=self.u0, v0=self.v0,
                        loads_at=self.loads_at, rates_at=self.rates_at, method=self.method,
                        mass=self.mass, alpha=self.alpha)

    def simulate(self, matrices: DynamicSystem) -> Trajectory:
        """``simulate_matrices`` of this scene on a framework's matrices; a load of x and t
        is that framework's own assembly of the nodal fields at each step."""
        load = prescribed = rates = None
        if self.loads_in_time is not None:
            from femcheck.adapters.matrices import assemble_matrices

            def assemble_load(problem: Problem) -> np.ndarray:
                return assemble_matrices(matrices.framework, problem, None).f

            load = self.loads_in_time.framework_load(assemble_load)
            prescribed = self.loads_in_time.prescribed
            if self.loads_in_time.prescribed_rates_values is not None:
                rates = self.loads_in_time.prescribed_rates
        return simulate_matrices(matrices, t_end=self.t_end, dt=self.dt,
                                 load_schedule=self.load_schedule, u0=self.u0, v0=self.v0,
                                 probes={self.probe: self.probe_dof}, method=self.method,
                                 mass=self.mass, alpha=self.alpha, load=load,
                                 prescribed=prescribed, prescribed_rates=rates)


def report5_scene(level: int = 1) -> Scene:
    """The slides' Report #5: viscoelastic block, pressure on for t < 5, then released."""
    from femcheck import cases
    from femcheck.cases.dynamic_scenes import damping_of, load_schedule_of

    problem = cases.build("report5_block", level)
    probe = problem.probes["top_uy"]
    return Scene("report5_block", problem, damping_of(problem), None, load_schedule_of(problem),
                 t_end=10.0, dt=0.05, probe="top_uy",
                 probe_dof=probe.node * problem.dim + probe.component)


def released_scene(problem: Problem, probe: str, t_end: float, dt: float) -> Scene:
    """Released from the oracle's static deflection under the Problem's load: u0 = that
    static u, load off, no damping."""
    from femcheck import reference

    static = reference.solve(problem)
    if not static.ok:
        raise RuntimeError(f"{problem.name}: the static solve failed: {static.reason}")
    node, component = problem.probes[probe].node, problem.probes[probe].component
    return Scene(problem.name, problem, None, static.displacement, lambda t: 0.0, t_end, dt,
                 probe, node * problem.dim + component)


def slender_cantilever_scene(level: int = 0) -> Scene:
    """The L/D = 20 beam under a transverse end shear (in place of the case's axial pull),
    released: bending vibration, one period of mode 1 (2π/ω₁ ≈ 57)."""
    from femcheck import cases
    from femcheck.contracts.problem import Probe

    problem = cases.build("slender_cantilever", level)
    p = problem.params
    tip = problem.probes["tip_ux"].node
    problem = replace(problem, tractions=(Traction("tip", np.array([0.0, p["P"] / p["D"]])),),
                      probes={"tip_uy": Probe(tip, 1)})
    return released_scene(problem, "tip_uy", t_end=60.0, dt=0.25)


def cantilever3d_scene(level: int = 0) -> Scene:
    """The 3D box beam released from its end-shear deflection, about one period of mode 1."""
    from femcheck import cases

    return released_scene(cases.build("cantilever3d", level), "tip_uz", t_end=5.0, dt=0.025)


def case_file_scene(path: str | Path, level: int | None = None) -> Scene:
    """A case file's [dynamics] run (``cases.case_dynamics``) at ``level`` (default: its
    first): its loads of x and t, initial state, integrator, mass and damping."""
    from femcheck.cases.case_dynamics import load_dynamic_case

    case = load_dynamic_case(path, level)
    return Scene(case.label, case.problem, case.damping, case.u0, None, case.t_end, case.dt,
                 case.probe, case.probe_dof,
                 loads_at=case.problem_at if case.time_dependent else None,
                 rates_at=case.rates_at if case.time_dependent else None, v0=case.v0,
                 method=case.method, mass=case.mass, alpha=case.alpha)


SCENES: dict[str, Callable[[], Scene]] = {
    "report5_block": report5_scene,
    "slender_cantilever": slender_cantilever_scene,
    "cantilever3d": cantilever3d_scene,
}
