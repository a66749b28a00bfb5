"""Explicit Euler's critical time step, measured by bisection against two predictions.

For the Report #5 block (cases "report5_block") with Kelvin–Voigt damping C = λ_c J^λ + μ_c
J^μ and ν_vis = ν (the slides' constants), C = βK with β = c/E exactly, so every mode of
K φ = ω² M φ is a damped oscillator κ² + βω²κ + ω² = 0. Explicit Euler is stable iff
|1 + hκ| ≤ 1 for every κ:

- an underdamped mode (βω < 2, |κ| = ω, Re κ = −βω²/2) allows h ≤ −2 Re κ/|κ|² = β;
- an overdamped one (βω ≥ 2) allows h ≤ 2/|κ_fast|, κ_fast = −βω²/2 − sqrt(β²ω⁴/4 − ω²),
  which decreases with ω, so the bound is set by ω_max of the discrete system
  (``omega_max_bound``).

The second prediction is the full damped spectrum (reference.modes.damped_eigenvalues and
reference.dynamics.explicit_euler_critical_step, no assumption on C). The measurement
bisects on the step of a free vibration from a random initial displacement (every mode
excited): a step is stable when the energy no longer grows over the second half of the
run. Without damping (Re κ = 0) no step is stable; implicit Euler stays bounded at 100×
the critical step.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import scipy.linalg
import scipy.sparse.linalg as spla

from femcheck.contracts.problem import Problem

# Above this many free dofs ω_max comes from eigsh instead of a dense eigh.
DENSE_FREE_DOFS = 1500


def released(t: float) -> float:
    """No load: a free vibration from the initial state."""
    return 0.0


def omega_max(problem: Problem, mass: str) -> float:
    """The largest ω of K φ = ω² M φ on the free dofs."""
    from femcheck.reference.dynamics import dynamic_system

    system = dynamic_system(problem, mass)
    free = system.free
    K, M = system.K[free][:, free], system.M[free][:, free]
    if free.size <= DENSE_FREE_DOFS:
        largest = scipy.linalg.eigh(K.toarray(), M.toarray(), eigvals_only=True)[-1]
    else:
        largest = spla.eigsh(K.tocsc(), k=1, M=M.tocsc(), which="LA", return_eigenvectors=False)[0]
    return float(math.sqrt(largest))


def stiffness_proportional_beta(problem: Problem, damping: tuple[float, float]) -> float | None:
    """β with C = βK, or None when C is not proportional to K (ν_vis ≠ ν)."""
    from femcheck.reference import stiffness_matrix
    from femcheck.reference.dynamics import damping_matrix

    c, nu_vis = damping
    beta = c / problem.material.E
    K = stiffness_matrix(problem)
    difference = damping_matrix(problem, c, nu_vis) - beta * K
    # the same element matrices scaled by two Lamé pairs: equal to round-off when ν_vis = ν
    return beta if spla.norm(difference) <= 1e-12 * beta * spla.norm(K) else None


def omega_max_bound(omega: float, beta: float) -> float:
    """The largest stable explicit-Euler step for the modes up to ω under C = βK."""
    if beta * omega < 2.0:
        return beta
    fast = beta * omega**2 / 2.0 + math.sqrt((beta * omega**2 / 2.0) ** 2 - omega**2)
    return 2.0 / fast


def is_stable(problem: Problem, dt: float, mass: str, damping, u0: np.ndarray,
              n_steps: int) -> bool:
    """Explicit Euler with step dt: the energy does not grow over the second half of the run."""
    from femcheck.reference.dynamics import simulate

    try:
        trajectory = simulate(problem, t_end=n_steps * dt, dt=dt, method="explicit_euler",
                              mass=mass, damping=damping, load_schedule=released, u0=u0,
                              record_every=n_steps // 2)
    except FloatingPointError:  # overflowed: unstable
        return False
    return bool(trajectory.energy[2] <= trajectory.energy[1])


def bisect_critical_step(problem: Problem, mass: str, damping, *, start: float = 1e-5,
                         bracket: float = 1.002, n_steps: int = 2000, seed: int = 1) -> float:
    """The largest stable step, found by doubling from ``start`` and then bisecting (in log)
    until the bracket [stable, unstable] is narrower than the factor ``bracket``."""
    from femcheck.contracts.validation import constrained_dofs

    u0 = np.random.default_rng(seed).standard_normal(problem.n_dofs)  # excites every mode
    u0[constrained_dofs(problem)[0]] = 0.0
    if not is_stable(problem, start, mass, damping, u0, n_steps):
        raise ValueError(f"explicit Euler is unstable already at the starting step {start:g}")
    lower = upper = start
    while is_stable(problem, upper, mass, damping, u0, n_steps):
        lower, upper = upper, 2.0 * upper
        if upper > 1e6 * start:
            raise ValueError("explicit Euler stayed stable over 20 doublings: no critical step")
    while upper / lower > bracket:
        middle = math.sqrt(lower * upper)
        if is_stable(problem, middle, mass, damping, u0, n_steps):
            lower = middle
        else:
            upper = middle
    return lower


def implicit_check(problem: Problem, dt: float, mass: str, damping, n_steps: int = 200,
                   seed: int = 1) -> dict[str, float | bool]:
    """Implicit Euler at step dt from the same random state: bounded, energy never rising."""
    from femcheck.contracts.validation import constrained_dofs
    from femcheck.reference.dynamics import simulate

    u0 = np.random.default_rng(seed).standard_normal(problem.n_dofs)
    u0[constrained_dofs(problem)[0]] = 0.0
    trajectory = simulate(problem, t_end=n_steps * dt, dt=dt, mass=mass, damping=damping,
                          load_schedule=released, u0=u0)
    energy = trajectory.energy
    return {"implicit_max_energy_ratio": float(energy.max() / energy[0]),
            "implicit_final_energy_ratio": float(energy[-1] / energy[0]),
            "implicit_energy_monotone": bool(np.all(np.diff(energy) <= 1e-12 * energy[0]))}


def critical_step_study(levels=(0, 1), masses=("consistent", "lumped"), n_steps: int = 2000,
                        bracket: float = 1.002) -> pd.DataFrame:
    """One row per level × mass: ω_max, both predicted steps, the measured one, implicit Euler."""
    from femcheck import cases
    from femcheck.cases.dynamic_scenes import damping_of
    from femcheck.reference.dynamics import explicit_euler_critical_step
    from femcheck.reference.modes import DENSE_LIMIT, damped_eigenvalues

    rows = []
    for level in levels:
        problem = cases.build("report5_block", level)
        damping = damping_of(problem)
        beta = stiffness_proportional_beta(problem, damping)
        for mass in masses:
            omega = omega_max(problem, mass)
            bound = omega_max_bound(omega, beta) if beta is not None else math.nan
            n_free = problem.n_dofs - _constrained(problem).size
            spectrum = (explicit_euler_critical_step(damped_eigenvalues(problem, mass, damping))
                        if n_free <= DENSE_LIMIT else math.nan)
            undamped = (explicit_euler_critical_step(damped_eigenvalues(problem, mass))
                        if n_free <= DENSE_LIMIT else math.nan)
            measured = bisect_critical_step(problem, mass, damping, n_steps=n_steps,
                                            bracket=bracket)
            rows.append({"level": level, "mass": mass, "n_free_dofs": n_free, "beta": beta,
                         "omega_max": omega, "h_bound_omega_max": bound,
                         "h_bound_spectrum": spectrum, "h_undamped_spectrum": undamped,
                         "h_measured": measured, "measured_over_bound": measured / bound,
                         **implicit_check(problem, 100.0 * bound, mass, damping)})
    return pd.DataFrame(rows)


def _constrained(problem: Problem) -> np.ndarray:
    from femcheck.contracts.validation import constrained_dofs

    return constrained_dofs(problem)[0]
