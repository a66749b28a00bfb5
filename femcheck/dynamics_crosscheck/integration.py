"""One integrator on any framework's matrices: the oracle's Euler loop on assembled K, M, C, f.

``simulate_matrices`` runs ``reference.dynamics.simulate_system`` (the loop ``simulate``
runs) on a framework's assembled ``DynamicSystem``, so the trajectories of two frameworks
differ only by their matrices.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from femcheck.contracts.dynamic_system import DynamicSystem
from femcheck.reference.dynamics import Trajectory, simulate_system


def simulate_matrices(matrices: DynamicSystem, *, t_end: float, dt: float,
                      method: str = "implicit_euler", mass: str = "consistent",
                      load_schedule: Callable[[float], float] | None = None,
                      u0: np.ndarray | None = None, v0: np.ndarray | None = None,
                      probes: dict[str, int] | None = None, alpha: float = 10.0,
                      load: Callable[[float], np.ndarray] | None = None,
                      prescribed: Callable[[float], np.ndarray] | None = None,
                      prescribed_rates: Callable[[float], tuple[np.ndarray, np.ndarray]]
                      | None = None) -> Trajectory:
    """``reference.dynamics.simulate``'s Euler schemes on given matrices, every step recorded.

    probes: name -> node-major dof. load(t), prescribed(t): the load vector and Dirichlet
    values at each step time, in place of load_schedule(t) times the matrices' f;
    prescribed_rates(t): their velocity and acceleration (explicit Euler). The loop
    and energy account are the oracle's own
    (``simulate_system``), so on the oracle's matrices the result equals ``simulate``'s
    (tested).
    """
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} and dt = {dt!r} must be finite numbers > 0")
    n_steps = int(round(t_end / dt))
    if n_steps < 1 or abs(n_steps * dt - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end = {t_end} must be a whole number ≥ 1 of steps dt = {dt} > 0")
    u, v = (_flat(x, matrices.n_dofs, name) for x, name in ((u0, "u0"), (v0, "v0")))
    return simulate_system(matrices.with_mass(mass), n_steps=n_steps, dt=dt,
                           method=method, u0=u, v0=v, probe_dofs=probes or {},
                           load_schedule=load_schedule, alpha=alpha, mass=mass,
                           info={"n_steps": n_steps, "framework": matrices.framework},
                           load=load, prescribed=prescribed,
                           prescribed_rates=prescribed_rates)


def _flat(value: np.ndarray | None, n_dofs: int, name: str) -> np.ndarray:
    if value is None:
        return np.zeros(n_dofs)
    value = np.asarray(value, dtype=float).ravel()
    if value.shape != (n_dofs,) or not np.isfinite(value).all():
        raise ValueError(f"{name} must hold {n_dofs} finite values, got shape {value.shape}")
    return value.copy()
