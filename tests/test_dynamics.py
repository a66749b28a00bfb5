"""reference.dynamics: Kelvin–Voigt damping, Hirai's Baumgarte-stabilised equation of motion
(solve_ivp), explicit and implicit Euler, their energy behaviour and stability.

Most checks are exact in a modal coordinate: a mode φ (K φ = ω² M φ, M-normalised) of a
problem whose damping is proportional (ν_vis = ν makes C = (c/E) K) evolves on its own, so
the Euler steppers must follow the 2 × 2 recurrences (I ± hA)^{∓1} of q̈ + (c/E)ω² q̇ + ω² q = 0
to round-off, and solve_ivp the closed-form damped oscillation to its tolerance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from femcheck import cases, reference
from femcheck.cases.dynamic_scenes import damping_of, load_schedule_of
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference.dynamics import (
    damping_matrix,
    dynamic_system,
    explicit_euler_critical_step,
    first_order_rhs,
    simulate,
)
from femcheck.reference.modes import damped_eigenvalues, natural_frequencies

E, C_VISCOUS = 30.0, 20.0  # the slides' E and c (slide 42)


def released(t: float) -> float:
    """Free vibration: no load at any time."""
    return 0.0


@functools.lru_cache(maxsize=None)
def block(level: int):
    return cases.build("report5_block", level)


@functools.lru_cache(maxsize=None)
def static_displacement(level: int) -> np.ndarray:
    return reference.solve(block(level)).displacement.ravel()


def first_mode(problem) -> tuple[float, np.ndarray]:
    modes = natural_frequencies(problem, 1)
    return float(modes.omega[0]), modes.shapes[0].ravel()


# --- the damping matrix -----------------------------------------------------------------------

@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_kelvin_voigt_matrix_is_K_with_the_viscous_constants(plane):
    name = "report5_block" if plane == "strain" else "slender_cantilever"
    problem = cases.build(name, 0, E=E, nu=0.35)
    K = reference.stiffness_matrix(problem)
    # λ and μ are both ∝ E (and λ* ∝ E in plane stress), so ν_vis = ν gives C = (c/E) K:
    # the two assemblies differ by rounding only
    C = damping_matrix(problem, C_VISCOUS, 0.35)
    assert abs(C - (C_VISCOUS / E) * K).max() <= 1e-13 * abs(K).max()
    # another ν_vis is not a multiple of K (this is what makes the damping non-proportional)
    other = damping_matrix(problem, C_VISCOUS, 0.2)
    assert abs(other - (C_VISCOUS / E) * K).max() > 1e-2 * abs(C).max()
    # C annihilates rigid motion (no viscous force without a strain rate); rounding only
    rigid = rigid_body_modes(problem.mesh.points)
    assert np.abs(other @ rigid).max() <= 1e-12 * abs(other).max() * np.abs(rigid).max()


def test_damping_matrix_follows_the_materials_plane_mode():
    # negative case: the plane-strain formulas on a plane-stress problem give a different C
    stress = cases.build("slender_cantilever", 0, E=E, nu=0.35)
    strain = replace(stress, material=replace(stress.material, plane="strain"))
    gap = abs(damping_matrix(stress, C_VISCOUS, 0.35) - damping_matrix(strain, C_VISCOUS, 0.35))
    assert gap.max() > 1e-2 * abs(damping_matrix(stress, C_VISCOUS, 0.35)).max()


# --- the Euler steppers against the modal recurrence -----------------------------------------

@pytest.mark.parametrize("method", ["explicit_euler", "implicit_euler"])
@pytest.mark.parametrize("damped", [False, True], ids=["undamped", "damped"])
def test_euler_steps_follow_the_modal_recurrence(method, damped):
    problem = block(0)
    omega, phi = first_mode(problem)
    c = 0.5  # light proportional damping: c/E·ω₁ ≈ 0.08, an underdamped mode
    zeta2 = (c / E) * omega**2 if damped else 0.0  # 2ζω of the mode
    # explicit Euler amplifies the rounding-sized content of the highest mode by
    # sqrt(1 + (hω_max)²) per step: hω_max = 0.5 keeps that below 100× over 40 steps
    omega_max = np.abs(damped_eigenvalues(problem)).max()
    h, n = 0.5 / omega_max, 40
    trajectory = simulate(problem, t_end=n * h, dt=h, method=method, u0=phi,
                          damping=(c, 0.35) if damped else None, load_schedule=released,
                          record="all")
    A = np.array([[0.0, 1.0], [-omega**2, -zeta2]])
    step = (np.eye(2) + h * A if method == "explicit_euler"
            else np.linalg.inv(np.eye(2) - h * A))
    modal = np.array([np.linalg.matrix_power(step, k) @ [1.0, 0.0] for k in range(n + 1)])
    expected = modal[:, :1] * phi  # (n+1, n_dofs)
    # exact linear algebra on both sides; the mode itself is accurate to ~1e-14 (dense eigh)
    got = trajectory.displacement.reshape(n + 1, -1)
    assert np.abs(got - expected).max() <= 1e-10 * np.abs(phi).max()
    energy = trajectory.energy
    # M-normalised mode: E = ½(q̇² + ω²q²); undamped explicit Euler multiplies it by exactly
    # 1 + h²ω² per step (|1 + iωh|² > 1 for every h: unconditionally unstable), implicit Euler
    # divides it by the same factor (numerical damping); rounding only
    growth = (1.0 + (h * omega) ** 2) ** (1 if method == "explicit_euler" else -1)
    if not damped:
        np.testing.assert_allclose(energy, 0.5 * omega**2 * growth ** np.arange(n + 1),
                                   rtol=1e-10)
    if method == "implicit_euler" or not damped:
        change = np.diff(energy)
        assert np.all(change < 0) if method == "implicit_euler" else np.all(change > 0)


@pytest.mark.parametrize("method", ["explicit_euler", "implicit_euler"])
@pytest.mark.parametrize("dim", [2, 3])
def test_discrete_energy_balance_is_exact(method, dim):
    """T + U + D − W − W_c − N is constant for both Euler schemes (derived in dynamics.py)."""
    if dim == 2:
        problem, damping, mass = block(0), (C_VISCOUS, 0.2), "consistent"
        dt = 3e-4 if method == "explicit_euler" else 0.02  # explicit: half its critical step
    else:  # the tetrahedral box beam, lumped mass
        problem, damping, mass = cases.build("cantilever3d", 0), (100.0, 0.2), "lumped"
        dt = 2e-4 if method == "explicit_euler" else 0.02  # explicit: below its critical step
    n = 300
    trajectory = simulate(problem, t_end=n * dt, dt=dt, method=method, mass=mass,
                          damping=damping, load_schedule=lambda t: math.sin(3 * t))
    scale = np.abs(trajectory.external_work).max()
    assert scale > 0 and trajectory.dissipated[-1] > 0.01 * scale  # the terms are not vacuous
    # every term is an exact identity of the step: sums of n dot products, rounding only
    assert np.ptp(trajectory.balance) <= 1e-12 * scale * n
    # negative: leave out the scheme's own energy N and the account no longer closes (N is
    # measured at 8e-4·W for explicit, 2e-2·W for implicit Euler here; rounding is 1e-15·W)
    without_numerical = trajectory.balance + trajectory.numerical
    assert np.ptp(without_numerical) > 1e-4 * scale


# --- solve_ivp on Hirai's first-order system -------------------------------------------------

def test_ivp_conserves_the_energy_of_a_free_vibration():
    problem = block(0)
    u0 = static_displacement(0)  # the scene's deformed shape, released at t = 0
    trajectory = simulate(problem, t_end=4.0, dt=0.02, method="ivp", u0=u0,
                          load_schedule=released, rtol=1e-11, atol=1e-15)
    E0 = trajectory.energy[0]
    # DOP853 at rtol 1e-11 takes ~850 steps: accumulated local errors ≲ 1e-9 relative
    # (measured drift 6e-12)
    assert np.abs(trajectory.energy / E0 - 1).max() <= 1e-9
    # it is a vibration: energy moves between strain and kinetic and the top swings through 0
    assert trajectory.kinetic.max() > 0.3 * E0
    assert trajectory.probes["top_uy"].max() > 0.5 * abs(trajectory.probes["top_uy"][0])


def test_kelvin_voigt_dissipation_equals_the_energy_drop():
    problem = block(0)
    # ν_vis ≠ ν: the damping is not proportional, modes exchange energy; c is small so that
    # the explicit Runge–Kutta integrator is not stiffness-bound
    trajectory = simulate(problem, t_end=3.0, dt=0.02, method="ivp", u0=static_displacement(0),
                          damping=(0.3, 0.2), load_schedule=released, rtol=1e-11, atol=1e-15)
    E0 = trajectory.energy[0]
    drop = E0 - trajectory.energy
    assert drop[-1] > 0.2 * E0  # a real loss, not a rounding-sized one
    # D = ∫vᵀCv dt is integrated along with the motion: equal to the drop to the solver's
    # tolerance (rtol 1e-11 per step, ~1e3 steps; measured 1e-12)
    assert np.abs(drop - trajectory.dissipated).max() <= 1e-9 * E0
    assert np.all(np.diff(trajectory.energy) <= 1e-12 * E0)  # the energy never rises


def test_ivp_follows_the_closed_form_damped_mode():
    problem = block(0)
    omega, phi = first_mode(problem)
    c = 0.3
    decay = 0.5 * (c / E) * omega**2  # ζω, with C = (c/E)K for ν_vis = ν
    damped_omega = math.sqrt(omega**2 - decay**2)
    trajectory = simulate(problem, t_end=3.0, dt=0.05, method="ivp", u0=phi,
                          damping=(c, 0.35), load_schedule=released, record="all",
                          rtol=1e-11, atol=1e-15)
    t = trajectory.times
    q = np.exp(-decay * t) * (np.cos(damped_omega * t)
                              + decay / damped_omega * np.sin(damped_omega * t))
    got = trajectory.displacement.reshape(len(t), -1)
    # solve_ivp's tolerance (1e-11) accumulated over ~500 steps
    assert np.abs(got - q[:, None] * phi).max() <= 1e-8 * np.abs(phi).max()


def test_first_order_rhs_is_the_constrained_newton_law():
    problem = block(0)
    system = dynamic_system(problem)
    free = system.free
    rng = np.random.default_rng(0)
    u, v = rng.standard_normal((2, problem.n_dofs))
    u[system.constrained], v[system.constrained] = 0.0, 0.0  # on the constraint
    rhs = first_order_rhs(problem, load_schedule=lambda t: 2.0 * t)
    y_dot = rhs(0.75, np.concatenate([u, v]))
    n = problem.n_dofs
    expected = np.zeros(n)
    M_ff = system.M[free][:, free].toarray()
    expected[free] = np.linalg.solve(M_ff, (1.5 * system.f - system.K @ u)[free])
    np.testing.assert_array_equal(y_dot[:n], v)
    # a sparse LU and a dense solve of the same SPD system: rounding × κ(M) ≈ 1e-14
    np.testing.assert_allclose(y_dot[n:], expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    # and it integrates with solve_ivp like simulate(method="ivp") does
    direct = solve_ivp(rhs, (0.0, 0.2), np.concatenate([u, v]), method="DOP853", rtol=1e-11,
                       atol=1e-15)
    via_simulate = simulate(problem, t_end=0.2, dt=0.2, method="ivp", u0=u, v0=v,
                            load_schedule=lambda t: 2.0 * t, rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(direct.y[:n, -1], via_simulate.final_displacement.ravel(),
                               rtol=0, atol=1e-9 * np.abs(u).max())


# --- stability -------------------------------------------------------------------------------

def _explicit_euler_is_stable(problem, h, mass, damping, u0, n_steps=1000) -> bool:
    """Stable: the energy no longer grows over the second half of n_steps free steps."""
    try:
        trajectory = simulate(problem, t_end=n_steps * h, dt=h, method="explicit_euler",
                              mass=mass, damping=damping, load_schedule=released, u0=u0,
                              record_every=n_steps // 2)
    except FloatingPointError:  # diverged to overflow: unstable
        return False
    return bool(trajectory.energy[2] <= trajectory.energy[1])


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_explicit_euler_critical_step_matches_the_spectrum(mass):
    problem = block(0)
    damping = damping_of(problem)  # the slides' c = 20, ν_vis = 0.35
    kappa = damped_eigenvalues(problem, mass, damping)
    theory = explicit_euler_critical_step(kappa)
    assert theory > 0
    u0 = np.random.default_rng(1).standard_normal(problem.n_dofs)  # excites every mode
    u0[constrained_dofs(problem)[0]] = 0.0
    lower = upper = 1e-4
    while _explicit_euler_is_stable(problem, upper, mass, damping, u0):
        lower, upper = upper, 2 * upper
    while upper / lower > 1.005:
        middle = math.sqrt(lower * upper)
        if _explicit_euler_is_stable(problem, middle, mass, damping, u0):
            lower = middle
        else:
            upper = middle
    # over 500 steps a growth factor 1 + |κ|δh shows once δh/h ≳ 1/500: with the 0.5 %
    # bisection bracket the measured step lies within 1 % of |1 + hκ| = 1 (measured: 0.03 %
    # consistent, 0.07 % lumped)
    assert lower == pytest.approx(theory, rel=0.01)
    # implicit Euler at 100× the critical step: bounded, energy decreasing every step
    implicit = simulate(problem, t_end=200 * 100 * theory, dt=100 * theory, damping=damping,
                        mass=mass, load_schedule=released, u0=u0)
    assert np.all(np.diff(implicit.energy) <= 0) and implicit.energy[-1] < implicit.energy[0]


def test_undamped_spectrum_allows_no_explicit_euler_step():
    problem = block(0)
    kappa = damped_eigenvalues(problem)  # ±iω: Re κ is rounding only
    assert np.abs(kappa.real).max() <= 1e-9 * np.abs(kappa).max()
    damped = explicit_euler_critical_step(damped_eigenvalues(problem, damping=damping_of(problem)))
    assert explicit_euler_critical_step(kappa) <= 1e-6 * damped


# --- Baumgarte stabilisation -----------------------------------------------------------------

@pytest.mark.parametrize("alpha", [3.0])
def test_baumgarte_violation_decays_critically_damped(alpha):
    problem = block(0)
    dofs, _ = constrained_dofs(problem)
    u0 = np.zeros(problem.n_dofs)
    u0[dofs] = 1e-3 * np.cos(np.arange(dofs.size))  # the ground moved away from its place
    trajectory = simulate(problem, t_end=2.0, dt=0.05, method="ivp", u0=u0, alpha=alpha,
                          load_schedule=released, rtol=1e-11, atol=1e-15)
    t = trajectory.times
    # every component obeys g̈ + 2αġ + α²g = 0 with ġ(0) = 0 exactly (the saddle solve
    # enforces it), so max|g| = max|g₀| e^{−αt}(1 + αt); solve_ivp's tolerance only
    # (rtol 1e-11 accumulated; measured 7e-16 of g₀)
    expected = 1e-3 * np.exp(-alpha * t) * (1 + alpha * t)
    assert np.abs(trajectory.constraint_violation - expected).max() <= 1e-8 * 1e-3
    # negative: without stabilisation (α = 0) the violation does not decay at all
    frozen = simulate(problem, t_end=0.5, dt=0.05, method="ivp", u0=u0, alpha=0.0,
                      load_schedule=released, rtol=1e-11, atol=1e-15)
    assert np.abs(frozen.constraint_violation - 1e-3).max() <= 1e-10
    # implicit Euler eliminates the constrained dofs: back on the constraint after one step
    implicit = simulate(problem, t_end=0.5, dt=0.05, u0=u0, load_schedule=released)
    assert implicit.constraint_violation[0] == pytest.approx(1e-3)
    assert np.all(implicit.constraint_violation[1:] == 0.0)


# --- the static limit and the Report #5 scene ------------------------------------------------

def test_slowly_applied_damped_load_reaches_the_static_solution():
    problem = block(1)
    static = static_displacement(1)
    ramp = 2.0  # load factor t/2 up to t = 2, then 1

    def error(t_end: float) -> float:
        trajectory = simulate(problem, t_end=t_end, dt=0.05, damping=damping_of(problem),
                              load_schedule=lambda t: min(t / ramp, 1.0))
        return np.abs(trajectory.final_displacement.ravel() - static).max() / np.abs(static).max()

    kappa = damped_eigenvalues(problem, damping=damping_of(problem))
    slowest = np.abs(kappa.real).min()  # Kelvin–Voigt creep rate E/c = 1.5
    # after the ramp every mode shrinks per implicit step by at least 1/(1 + h·|Re κ|min):
    # over 18 s that is 5e-12 of the lag at t = 2 (31 %); 1e-9 leaves 600× for transients
    assert slowest == pytest.approx(E / C_VISCOUS, rel=1e-3)
    assert error(20.0) <= 1e-9
    assert error(ramp) > 0.1  # negative: at the end of the ramp the body still lags


def test_report5_block_presses_down_then_recovers():
    problem = block(1)
    static_top = static_displacement(1)[problem.probes["top_uy"].node * 2 + 1]
    duration = problem.params["load_duration"]
    dt = 0.01
    trajectory = simulate(problem, t_end=2 * duration, dt=dt, damping=damping_of(problem),
                          load_schedule=load_schedule_of(problem))
    top = trajectory.probes["top_uy"]
    # the pressure acts on the middle third of the top: total force p·(W/3)·thickness, down
    p = problem.params
    pressed = np.unique(problem.mesh.boundaries["pressed"])
    assert problem.mesh.points[pressed, 0].min() == pytest.approx(p["width"] / 3, rel=1e-12)
    assert problem.mesh.points[pressed, 0].max() == pytest.approx(2 * p["width"] / 3, rel=1e-12)
    force = reference.external_force(problem).reshape(-1, 2).sum(axis=0)
    np.testing.assert_allclose(force, [0.0, -p["pressure"] * p["width"] / 3 * p["thickness"]],
                               rtol=1e-13, atol=1e-15)  # sums of a few exact terms
    assert static_top < 0  # pushed down
    loaded_end = round(duration / dt) - 1  # the last step with the load on
    # creep towards the static deflection at rate E/c = 1.5 for 5 s: e^{-7.5} ≈ 6e-4 left
    assert top[loaded_end] == pytest.approx(static_top, rel=2e-3)
    # released: it recovers by the same law (viscoelastic, no permanent set)
    assert abs(top[-1]) <= 2e-3 * abs(static_top)
    assert np.all(top <= 1e-6 * abs(static_top))  # overdamped: it never overshoots upward


# --- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, message", [
    (dict(method="rk4"), "method must be one of"),
    (dict(mass="diagonal"), "mass must be 'consistent' or 'lumped'"),
    (dict(dt=0.3), "whole number of steps"),
    (dict(dt=-0.1), "dt = -0.1"),
    (dict(damping=(20.0,)), r"damping must be \(c, nu_vis\)"),
    (dict(damping=(20.0, 0.5)), "ν_vis = 0.5"),
    (dict(damping=(-1.0, 0.3)), "c = -1.0"),
    (dict(u0=np.zeros(5)), r"u0 must have shape \(21, 2\)"),
    (dict(v0=np.full(42, np.nan)), "v0 holds non-finite values"),
    (dict(load_schedule=lambda t: float("nan")), r"load_schedule\(.*\) returned nan"),
    (dict(record="some"), "record must be"),
    (dict(alpha=-1.0), "alpha"),
])
def test_bad_input_is_named(kwargs, message):
    arguments = dict(t_end=1.0, dt=0.1, method="explicit_euler")
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        simulate(block(0), **arguments)


def test_an_unstable_explicit_step_is_reported_not_returned_as_nan():
    problem = block(0)
    with pytest.raises(FloatingPointError, match="unstable"):
        simulate(problem, t_end=400.0, dt=0.05, method="explicit_euler",
                 u0=static_displacement(0), load_schedule=released)
