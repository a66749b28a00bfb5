"""Newton's method on the total energy, with a descent line search and load stepping.

FORMULATION §6: minimise Π(u) = U(u) − λ f_extᵀu over the displacements whose constrained
dofs hold their prescribed values (Dirichlet by elimination, as the slides say: the
constrained rows and columns leave the system, which is the slides' zero rows and
columns with 1 on the diagonal). Each iteration solves K_ff d = −r_f with the tangent
K = ∇²U and the residual r = ∇U − λ f_ext, then backtracks α = 1, ½, ¼, … until the
step is admissible (no element inverted where the law needs J > 0) and Π decreases by
Armijo's c·α·r_fᵀd. Where the tangent is not positive definite (StVK under compression)
d may not descend (r_fᵀd ≥ 0): the step is then the steepest descent d = −r_f, so every
accepted step lowers Π. Near the solution the decrease is below the round-off of Π
itself; there a full step that lowers ‖r_f‖ is accepted (quadratic convergence is then
what makes the last digits).

Load steps: each step starts from the previous equilibrium with the constrained dofs
moved to their new values. A step counts as converged when ‖r_f‖ ≤ rtol·scale, scale the
largest of ‖λ f_ext‖, ‖∇U‖ over all dofs (it holds the reactions) and the step's first
‖r_f‖. Adaptive stepping halves a step that fails (no convergence, an inverted start) and
retries, up to ``max_bisections`` times; only the requested load factors are reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse.linalg as spla

from femcheck.contracts.solution import newton_order
from femcheck.contracts.solver_choice import NEWTON_RTOL
from femcheck.reference.nonlinear.energy_assembly import (
    HyperelasticBody,
    InvertedElement,
    raise_if_inverted,
)

#: below this relative size a change of Π is round-off, not a decrease (10⁴ ulp)
ENERGY_ROUND_OFF = 1e4 * np.finfo(float).eps


class NewtonFailure(FloatingPointError):
    """Newton's method did not converge within its iterations at one load factor;
    ``residuals`` holds its history."""

    def __init__(self, message: str, residuals: list[float] = ()):
        super().__init__(message)
        self.residuals = list(residuals)


@dataclass(frozen=True)
class NewtonSettings:
    """rtol: the residual criterion (see the module docstring); armijo: the sufficient
    decrease constant c; adaptive: halve failing load steps (at most max_bisections)."""

    rtol: float = NEWTON_RTOL
    max_iterations: int = 40
    max_backtracks: int = 40
    armijo: float = 1e-4
    adaptive: bool = False
    max_bisections: int = 8

    def __post_init__(self):
        if not 1e-15 <= self.rtol < 1.0:
            raise ValueError(f"Newton rtol must be in [1e-15, 1), got {self.rtol!r}")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be ≥ 1, got {self.max_iterations!r}")


@dataclass
class StepResult:
    """The equilibrium at one requested load factor and how Newton reached it."""

    load_factor: float
    u: np.ndarray
    iterations: int
    residuals: list[float] = field(default_factory=list)
    energies: list[float] = field(default_factory=list)
    converged: bool = True
    substeps: int = 1
    relative_residual: float = 0.0
    scale: float = 1.0

    @property
    def order(self) -> float | None:
        return newton_order(self.residuals, self.scale)




@dataclass(frozen=True)
class LoadPath:
    """What the load factor λ scales: f_ext(λ) = λ f_ext and ū(λ) = λ ū by default;
    ``prescribed_at`` replaces the latter (a rigid rotation by λθ, say)."""

    force: np.ndarray
    constrained: np.ndarray
    prescribed: np.ndarray
    prescribed_at: Callable[[float], np.ndarray] | None = None

    def values_at(self, load_factor: float) -> np.ndarray:
        if self.prescribed_at is not None:
            return np.asarray(self.prescribed_at(load_factor), dtype=float)
        return load_factor * self.prescribed


def total_energy(body: HyperelasticBody, u: np.ndarray, force: np.ndarray) -> float:
    """Π(u) = U(u) − fᵀu."""
    return body.energy(u) - float(force @ u)


def newton_solve(body: HyperelasticBody, path: LoadPath, u_start: np.ndarray,
                 load_factor: float, settings: NewtonSettings) -> StepResult:
    """Newton from ``u_start`` (its constrained dofs moved to ū(λ)) to equilibrium at λ.

    Raises InvertedElement if the start is inadmissible, NewtonFailure if it does not
    converge."""
    n = body.n_dofs
    free = np.ones(n, dtype=bool)
    free[path.constrained] = False
    force = load_factor * path.force
    u = u_start.copy()
    u[path.constrained] = path.values_at(load_factor)
    body.displacement_gradients(u)  # an inverted start raises here, naming the element
    energy = total_energy(body, u, force)
    residuals, energies = [], []
    first = None
    for iteration in range(settings.max_iterations + 1):
        gradient = body.gradient(u)
        r = gradient[free] - force[free]
        norm = float(np.linalg.norm(r))
        first = norm if first is None else first
        scale = max(float(np.linalg.norm(force)), float(np.linalg.norm(gradient)), first)
        residuals.append(norm)
        energies.append(energy)
        # stalled at round-off: quadratic convergence would have taken a residual below
        # 1e-8·scale to below 1e-16·scale; one that does not even halve is the floor
        stalled = iteration >= 2 and residuals[-2] <= 1e-8 * scale and norm > 0.5 * residuals[-2]
        if norm <= settings.rtol * scale or scale == 0.0 or stalled:
            return StepResult(load_factor, u, iteration, residuals, energies,
                              relative_residual=norm / scale if scale else 0.0, scale=scale)
        if iteration == settings.max_iterations:
            break
        K_ff = body.hessian(u)[free][:, free].tocsc()
        with np.errstate(all="ignore"):
            try:
                d = spla.splu(K_ff).solve(-r)
            except RuntimeError:  # an exactly singular tangent: descend along −r instead
                d = np.full_like(r, np.nan)
        slope = float(r @ d)
        if not (np.all(np.isfinite(d)) and slope < 0.0):
            d, slope = -r, -norm ** 2
        u, energy = _line_search(body, u, free, d, slope, energy, force, norm, settings)
    raise NewtonFailure(f"Newton's method did not converge at load factor {load_factor:g} in "
                        f"{settings.max_iterations} iterations (residual {residuals[-1]:.3e}, "
                        f"first {residuals[0]:.3e})", residuals)


def _line_search(body, u, free, d, slope, energy, force, norm, settings):
    """Backtrack α until the step is admissible and Π falls by Armijo's amount (or, in the
    round-off regime of Π, until ‖r_f‖ falls)."""
    alpha = 1.0
    for _ in range(settings.max_backtracks):
        trial = u.copy()
        trial[free] += alpha * d
        trial_energy = total_energy(body, trial, force)
        if np.isfinite(trial_energy):
            decrease = energy - trial_energy
            round_off = ENERGY_ROUND_OFF * (abs(body.energy(trial)) + abs(float(force @ trial)))
            if decrease >= -settings.armijo * alpha * slope and decrease > 0.0:
                return trial, trial_energy
            if abs(alpha * slope) <= round_off and abs(decrease) <= round_off:
                trial_norm = np.linalg.norm(body.gradient(trial)[free] - force[free])
                if trial_norm < norm:
                    return trial, trial_energy
        alpha *= 0.5
    raise NewtonFailure(f"the line search found no descent in {settings.max_backtracks} "
                        f"halvings (residual {norm:.3e})")


def solve_load_steps(body: HyperelasticBody, path: LoadPath, load_factors: tuple[float, ...],
                     settings: NewtonSettings = NewtonSettings()) -> list[StepResult]:
    """Equilibrium at each load factor in turn (increasing, in (0, 1] or any for a custom
    ``prescribed_at``), each step started from the previous equilibrium."""
    results = []
    u = np.zeros(body.n_dofs)
    previous = 0.0
    for target in load_factors:
        result = _step(body, path, u, previous, float(target), settings)
        if body.law.finite_strain:
            raise_if_inverted(body.displacement_gradients(result.u, check=False), target)
        results.append(result)
        u, previous = result.u, float(target)
    return results


def _step(body, path, u, previous, target, settings) -> StepResult:
    """One requested step; with adaptive stepping, failing increments are halved."""
    try:
        return newton_solve(body, path, u, target, settings)
    except (NewtonFailure, InvertedElement) as error:
        if not settings.adaptive:
            _name_load_factor(error, target)
            raise
        last_error = error
    iterations, residuals, energies, substeps = 0, [], [], 0
    reached, increment = previous, 0.5 * (target - previous)
    for _ in range(settings.max_bisections):
        while reached < target:
            goal = min(reached + increment, target)
            try:
                result = newton_solve(body, path, u, goal, settings)
            except (NewtonFailure, InvertedElement) as error:
                last_error = error
                increment *= 0.5
                break
            u, reached = result.u, goal
            iterations += result.iterations
            residuals, energies = result.residuals, result.energies  # the last substep's
            substeps += 1
        else:
            return StepResult(target, u, iterations, residuals, energies, substeps=substeps,
                              relative_residual=result.relative_residual, scale=result.scale)
    _name_load_factor(last_error, target)
    raise last_error


def _name_load_factor(error: Exception, load_factor: float) -> None:
    if isinstance(error, InvertedElement) and error.load_factor is None:
        error.load_factor = load_factor
        error.args = (f"element {error.element} inverted at load factor {load_factor:g}: "
                      f"J = det F = {error.jacobian:.3e} ≤ 0",)
