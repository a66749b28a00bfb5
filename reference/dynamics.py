"""Linear elastodynamics in the slides' notation (FORMULATION §5; Hirai slides 38-42, ETH).

Equation of motion with the Dirichlet dofs as constraints Aᵀu = ū (A the selection matrix):
    M ü = −K u − C u̇ + f_ext(t) + A λ_A,
C = λ_c J^λ + μ_c J^μ the Kelvin–Voigt damping matrix (``damping_matrix``). Three integrators:

- "ivp": Hirai's first-order system (slide 41) with Baumgarte stabilisation
  (Aᵀü) + 2α(Aᵀu̇) + α²(Aᵀu − ū) = 0, so with v = u̇
      u̇ = v,  [[M, −A], [−Aᵀ, 0]] [v̇; λ_A] = [−Ku − Cv + f_ext(t); 2αAᵀv + α²(Aᵀu − ū)],
  the saddle matrix factorised once (SuperLU), integrated by scipy.integrate.solve_ivp;
- "explicit_euler": y_{n+1} = y_n + h F(t_n, y_n) with the same right-hand side F;
- "implicit_euler": the ETH minimisation of f_dyn (see ``ImplicitEuler``), constraints by
  elimination.

The load f_ext(t) (``ExternalLoad``) is either a fixed field times a schedule, s(t) f, or a
load field of x and t: the Problem at each time (``loads_at(t)``, e.g. a case file's
expressions of t evaluated at the nodes), its P1 nodal fields integrated like a static
load (``reference.loads``) and its Dirichlet values prescribed at that time. Implicit
Euler imposes moving prescribed values by elimination; Baumgarte's constraint (explicit
Euler, "ivp") follows them with their velocity and acceleration (``rates_at``):
(Aᵀü − ū'') + 2α(Aᵀu̇ − ū') + α²(Aᵀu − ū) = 0.

Energy bookkeeping (``Trajectory``): kinetic T = ½vᵀMv, strain U = ½uᵀKu, viscous
dissipation D = ∫vᵀCv dt, external work W = ∫f_ext(t)ᵀv dt, constraint (reaction) work
W_c = ∫vᵀAλ_A dt, and for the Euler steppers the energy the scheme itself creates N. For
both Euler schemes the discrete balance is exact (derivation in ``_step_energies``):
T + U + D − W − W_c − N is constant to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.integrate import solve_ivp

from femcheck.contracts.dynamic_system import DynamicSystem, check_mass_kind, damping_constants
from femcheck.contracts.problem import Problem
from femcheck.contracts.validation import constrained_dofs
from femcheck.reference import constraints
from femcheck.reference.assembly import mass_matrix, partial_connection_matrices, stiffness_matrix
from femcheck.reference.loads import external_force
from femcheck.reference.material import effective_lame

Method = Literal["implicit_euler", "explicit_euler", "ivp"]
METHODS = ("implicit_euler", "explicit_euler", "ivp")
LoadSchedule = Callable[[float], float]
#: the Problem at a time: its nodal loads and Dirichlet values at t (mesh and material fixed)
LoadsAt = Callable[[float], Problem]
#: the Problem whose Dirichlet values are the order-th time derivative (1, 2) of ū at t
RatesAt = Callable[[float, int], Problem]


class ExternalLoad:
    """f_ext(t) and the prescribed values ū(t) of a DynamicSystem.

    Either the system's f times ``schedule(t)`` (the built-in scenes: one multiplication
    per step), or ``vector(t)`` (n_dofs,) and ``prescribed(t)`` given at each time (a load
    field of x and t), the last time's kept, since a step asks twice at the same t.
    """

    def __init__(self, system: DynamicSystem, schedule: LoadSchedule | None = None,
                 vector: Callable[[float], np.ndarray] | None = None,
                 prescribed: Callable[[float], np.ndarray] | None = None,
                 rates: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None):
        if schedule is not None and vector is not None:
            raise ValueError("give a load schedule (times the fixed f) or a load vector of "
                             "t, not both")
        self.system, self.schedule = system, schedule or _constant
        self._vector, self._prescribed, self._rates = vector, prescribed, rates
        self._last: dict[str, tuple[float, np.ndarray]] = {}

    @property
    def fixed_prescribed(self) -> bool:
        return self._prescribed is None

    def _at(self, kind: str, function: Callable[[float], np.ndarray], t: float,
            size: int) -> np.ndarray:
        last = self._last.get(kind)
        if last is not None and last[0] == t:
            return last[1]
        value = np.asarray(function(t), dtype=float)
        if value.shape != (size,) or not np.isfinite(value).all():
            raise ValueError(f"the {kind} at t = {t!r} must be {size} finite values, got "
                             f"shape {value.shape}")
        self._last[kind] = (t, value)
        return value

    def __call__(self, t: float) -> np.ndarray:
        """f_ext(t)."""
        if self._vector is None:
            return _load_factor(self.schedule, t) * self.system.f
        return self._at("load", self._vector, t, self.system.n_dofs)

    def power(self, t: float, v: np.ndarray) -> float:
        """f_ext(t)ᵀv (for the schedule, s(t)·(fᵀv): no vector made)."""
        if self._vector is None:
            return _load_factor(self.schedule, t) * float(self.system.f @ v)
        return float(self(t) @ v)

    def prescribed(self, t: float) -> np.ndarray:
        """ū(t) at the constrained dofs."""
        if self._prescribed is None:
            return self.system.prescribed
        return self._at("prescribed values", self._prescribed, t, self.system.constrained.size)

    def rates(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(ū'(t), ū''(t)) at the constrained dofs, or None for fixed ū."""
        if self._rates is None:
            return None
        size = self.system.constrained.size
        return (self._at("prescribed velocity", lambda t: self._rates(t)[0], t, size),
                self._at("prescribed acceleration", lambda t: self._rates(t)[1], t, size))

    def check_fixed_prescribed(self, t: float, method: str) -> None:
        """Baumgarte's constraint (explicit Euler, "ivp") follows a moving ū only with its
        rates ū', ū''."""
        if (self._prescribed is not None and self._rates is None
                and not np.array_equal(self.prescribed(t), self.system.prescribed)):
            raise ValueError(f"{method}: the Dirichlet values change with time (at t = {t:g}) "
                             "and their velocity and acceleration are not given: prescribed "
                             "motion needs implicit_euler (constraints by elimination) or "
                             "rates_at (Baumgarte's constraint follows ū with ū' and ū'')")


def problem_loads(system: DynamicSystem, loads_at: LoadsAt,
                  rates_at: RatesAt | None = None) -> ExternalLoad:
    """The ExternalLoad of a Problem given at each time: f_ext(t) the oracle's integral of
    its nodal loads (``reference.loads``), ū(t) its Dirichlet values, one build per time;
    with ``rates_at``, ū'(t) and ū''(t) from the Dirichlet values of its Problems."""
    last: dict[float, Problem] = {}

    def at(t: float) -> Problem:
        if t not in last:
            last.clear()
            last[t] = loads_at(t)
        return last[t]

    def prescribed(t: float) -> np.ndarray:
        dofs, values = constrained_dofs(at(t))
        if not np.array_equal(dofs, system.constrained):
            raise ValueError(f"loads_at({t!r}) constrains other dofs than at t = 0: only the "
                             "Dirichlet values may change with time")
        return values

    def rates(t: float) -> tuple[np.ndarray, np.ndarray]:
        return tuple(constrained_dofs(rates_at(t, order))[1] for order in (1, 2))

    return ExternalLoad(system, vector=lambda t: external_force(at(t)), prescribed=prescribed,
                        rates=None if rates_at is None else rates)


def damping_matrix(problem: Problem, c: float, nu_vis: float) -> sp.csr_matrix:
    """Kelvin–Voigt C = λ_c J^λ + μ_c J^μ: the Lamé formulas with the viscous modulus c and
    ν_vis in place of E and ν, in the material's plane mode (plane stress uses λ_c*)."""
    if problem.dim == 1:
        raise ValueError("damping: J^λ and J^μ (hence C) are defined in 2D and 3D only")
    c, nu_vis = damping_constants((c, nu_vis))
    lam_c, mu_c = effective_lame(replace(problem.material, E=c, nu=nu_vis))
    J_lambda, J_mu = partial_connection_matrices(problem)
    return (lam_c * J_lambda + mu_c * J_mu).tocsr()


def dynamic_system(problem: Problem, mass: str = "consistent",
                   damping: tuple[float, float] | None = None) -> DynamicSystem:
    """Assemble M (consistent or lumped), K, C (if ``damping`` = (c, ν_vis)) and f_ext once."""
    M = mass_matrix(problem, lumped=(check_mass_kind(mass) == "lumped"))
    damping = damping_constants(damping)
    C = None if damping is None else damping_matrix(problem, *damping)
    dofs, values = constrained_dofs(problem)
    return DynamicSystem(dim=problem.dim, K=stiffness_matrix(problem), M=M, C=C,
                         f=external_force(problem), constrained=dofs, prescribed=values,
                         mass_kind=mass)


class BaumgarteAcceleration:
    """v̇ and the reactions Aλ_A from Hirai's saddle system, its matrix factorised once.

    ``__call__(t, u, v)`` returns (v̇, A λ_A) for the load f_ext(t) (an ``ExternalLoad``, or
    a schedule of the fixed f). ``scale``
    multiplies A in the saddle matrix (its multipliers are λ_A/scale), so that its blocks
    are of one size (see reference.constraints.constraint_scale).
    """

    def __init__(self, system: DynamicSystem, alpha: float,
                 load: ExternalLoad | LoadSchedule | None = None):
        if not (np.isfinite(alpha) and alpha >= 0):
            raise ValueError(f"alpha (Baumgarte) = {alpha!r} must be finite and ≥ 0")
        self.system, self.alpha = system, float(alpha)
        self.load = load if isinstance(load, ExternalLoad) else ExternalLoad(system, load)
        self.scale = constraints.constraint_scale(system.M)
        A = self.scale * constraints.selection_matrix(system.constrained, system.n_dofs)
        saddle = sp.bmat([[system.M, -A], [-A.T, None]], format="csc")
        self._lu = spla.splu(saddle)

    def __call__(self, t: float, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s, n = self.system, self.system.n_dofs
        forces = -(s.K @ u) - s.damping_force(v) + self.load(t)
        fixed = s.constrained
        rates = self.load.rates(t)
        if rates is None:
            drift = 2 * self.alpha * v[fixed] + self.alpha**2 * (u[fixed] - s.prescribed)
        else:  # a prescribed motion: (Aᵀü − ū'') + 2α(Aᵀu̇ − ū') + α²(Aᵀu − ū) = 0
            velocity, acceleration = rates
            drift = (2 * self.alpha * (v[fixed] - velocity)
                     + self.alpha**2 * (u[fixed] - self.load.prescribed(t)) - acceleration)
        x = self._lu.solve(np.concatenate([forces, self.scale * drift]))
        reactions = np.zeros(n)
        reactions[s.constrained] = self.scale * x[n:]
        return x[:n], reactions


def first_order_rhs(problem: Problem, *, mass: str = "consistent",
                    damping: tuple[float, float] | None = None, alpha: float = 10.0,
                    load_schedule: LoadSchedule | None = None
                    ) -> Callable[[float, np.ndarray], np.ndarray]:
    """F(t, y) of ẏ = F(t, y), y = [u; v] (node-major), for scipy.integrate.solve_ivp."""
    acceleration = BaumgarteAcceleration(dynamic_system(problem, mass, damping), alpha,
                                         load_schedule)
    n = problem.n_dofs

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[n:], acceleration(t, y[:n], y[n:])[0]])

    return rhs


class ImplicitEuler:
    """One implicit-Euler step as the minimisation of the ETH slides' f_dyn.

    With u_n = u_p + Δ, v_n = Δ/h, a_n = (v_n − v_p)/h and the damping term generalised from
    the slides' (h/2)γ v_nᵀv_n to (h/2) v_nᵀCv_n,
        f_dyn(Δ) = (h²/2) a_nᵀMa_n + ½u_nᵀKu_n + (h/2) v_nᵀCv_n − f_ext(t_n)ᵀu_n
    is quadratic in Δ; ∂f_dyn/∂Δ = 0, times h², is the linear system
        (M + hC + h²K) Δ = h M v_p + h² (f_ext(t_n) − K u_p).
    The constraints are imposed by elimination: the constrained components of u_n are
    prescribed (Δ_c = ū − u_p,c), f_dyn is minimised over the free ones only (the free rows,
    with the S_fc Δ_c column moved to the right-hand side), and the reactions are the
    residual of the constrained rows. S_ff is factorised once. An initial state violating
    the constraints is thus put back on them in the first step (no Baumgarte needed).
    """

    def __init__(self, system: DynamicSystem, dt: float,
                 load: ExternalLoad | LoadSchedule | None = None):
        self.system, self.dt = system, dt
        self.load = load if isinstance(load, ExternalLoad) else ExternalLoad(system, load)
        S = system.M + dt**2 * system.K
        if system.C is not None:
            S = S + dt * system.C
        self.S = S.tocsr()
        self.free = system.free
        self._lu = spla.splu(sp.csc_matrix(self.S[self.free][:, self.free]))

    def __call__(self, t_next: float, u: np.ndarray, v: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u_n, v_n, reactions Aλ_A) at t_next from (u_p, v_p)."""
        s, h = self.system, self.dt
        rhs = h * (s.M @ v) + h**2 * (self.load(t_next) - s.K @ u)
        step = np.zeros_like(u)
        step[s.constrained] = self.load.prescribed(t_next) - u[s.constrained]
        step[self.free] = self._lu.solve((rhs - self.S @ step)[self.free])
        reactions = np.zeros_like(u)
        reactions[s.constrained] = ((self.S @ step - rhs)[s.constrained]) / h**2
        return u + step, step / h, reactions


@dataclass(frozen=True)
class Trajectory:
    """A simulated motion, sampled at ``times``.

    displacement: (n_t, n_nodes, dim) if recorded ("all"), else None; probes: probe name ->
    (n_t,). Energies (n_t,) as in the module docstring; ``numerical`` (N, the energy the
    Euler scheme adds: < 0 for implicit, > 0 for explicit Euler) is None for "ivp".
    constraint_violation: max |Aᵀu − ū| at each time.
    """

    times: np.ndarray
    probes: dict[str, np.ndarray]
    kinetic: np.ndarray
    strain: np.ndarray
    dissipated: np.ndarray
    external_work: np.ndarray
    constraint_work: np.ndarray
    numerical: np.ndarray | None
    constraint_violation: np.ndarray
    final_displacement: np.ndarray
    final_velocity: np.ndarray
    displacement: np.ndarray | None = None
    method: str = ""
    mass: str = ""
    dt: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def energy(self) -> np.ndarray:
        """Mechanical energy T + U."""
        return self.kinetic + self.strain

    @property
    def balance(self) -> np.ndarray:
        """T + U + D − W − W_c − N: constant for an exact energy account."""
        numerical = 0.0 if self.numerical is None else self.numerical
        return (self.energy + self.dissipated - self.external_work - self.constraint_work
                - numerical)


def simulate(problem: Problem, *, t_end: float, dt: float, method: Method = "implicit_euler",
             mass: str = "consistent", damping: tuple[float, float] | None = None,
             load_schedule: LoadSchedule | None = None, u0: np.ndarray | None = None,
             v0: np.ndarray | None = None, alpha: float = 10.0, record: str = "probes",
             record_every: int = 1, rtol: float = 1e-8, atol: float = 1e-12,
             ivp_method: str = "DOP853", loads_at: LoadsAt | None = None,
             rates_at: RatesAt | None = None) -> Trajectory:
    """Integrate the Problem's motion from (u0, v0) (default: at rest, undeformed) to t_end.

    dt: the Euler step, or the sampling interval of "ivp" (whose own steps are adaptive,
        to ``rtol``/``atol`` with ``ivp_method``). load_schedule(t) scales f_ext (default 1).
    loads_at: instead of a schedule, the Problem at each time t (its loads and Dirichlet
        values at t, the same mesh, material and constrained dofs): a load field of x and t.
    rates_at: with loads_at, the Problem whose Dirichlet values are ū's time derivative of
        order 1 or 2 at t, which "explicit_euler" and "ivp" need when ū moves.
    damping: (c, ν_vis) for Kelvin–Voigt C, or None. alpha: Baumgarte's α (1/time) for
        "ivp" and "explicit_euler". record: "probes" or "all" (the full displacement
        history); every ``record_every``-th step is kept (energies accumulate every step).
    u0, v0: (n_nodes, dim) or flat (n_dofs,).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if record not in ("probes", "all"):
        raise ValueError(f"record must be 'probes' or 'all', got {record!r}")
    for name, value in (("t_end", t_end), ("dt", dt)):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} must be a finite number > 0")
    if not isinstance(record_every, int) or record_every < 1:
        raise ValueError(f"record_every = {record_every!r} must be an integer ≥ 1")
    n_steps = int(round(t_end / dt))
    if n_steps < 1 or abs(n_steps * dt - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end = {t_end} must be a whole number of steps dt = {dt}")
    if loads_at is not None and load_schedule is not None:
        raise ValueError("give load_schedule (times the fixed f) or loads_at, not both")
    system = dynamic_system(problem, mass, damping)
    load = (problem_loads(system, loads_at, rates_at) if loads_at is not None
            else ExternalLoad(system, load_schedule))
    u = _initial(u0, problem, "u0")
    v = _initial(v0, problem, "v0")
    # a trajectory records dofs: the nodal displacement probes (not points, ε or σ)
    probe_dofs = {name: p.node * problem.dim + p.component for name, p in problem.probes.items()
                  if p.is_nodal_displacement}
    recorder = _Recorder(system, record, probe_dofs, load)
    info = {"n_steps": n_steps, "alpha": alpha, "damping": damping}
    if method == "ivp":
        info["nfev"] = _integrate_ivp(system, recorder, u, v, n_steps, dt, alpha, load,
                                      rtol, atol, ivp_method, record_every)
    else:
        _integrate_euler(system, recorder, u, v, n_steps, dt, method, alpha, load,
                         record_every)
    return recorder.trajectory(method=method, mass=mass, dt=dt, info=info)


def simulate_system(system: DynamicSystem, *, n_steps: int, dt: float,
                    method: Method = "implicit_euler", u0: np.ndarray, v0: np.ndarray,
                    probe_dofs: dict[str, int], load_schedule: LoadSchedule | None = None,
                    alpha: float = 10.0, mass: str = "consistent", info: dict | None = None,
                    load: Callable[[float], np.ndarray] | None = None,
                    prescribed: Callable[[float], np.ndarray] | None = None,
                    prescribed_rates: Callable[[float], tuple[np.ndarray, np.ndarray]] | None
                    = None) -> Trajectory:
    """``simulate``'s Euler schemes on an assembled DynamicSystem (e.g. a framework's own
    M, K, C), every step recorded: the same loop and energy account as ``simulate``.

    load(t), prescribed(t): f_ext (n_dofs,) and ū at the constrained dofs at each time, in
    place of the schedule of the system's f (a load field of x and t); prescribed_rates(t):
    (ū', ū'') for explicit Euler's constraint of a moving ū."""
    if method not in ("implicit_euler", "explicit_euler"):
        raise ValueError(f"method must be 'implicit_euler' or 'explicit_euler', got {method!r}")
    external = ExternalLoad(system, load_schedule if load is None else None, load, prescribed,
                            prescribed_rates)
    recorder = _Recorder(system, "probes", probe_dofs, external)
    _integrate_euler(system, recorder, np.array(u0, dtype=float), np.array(v0, dtype=float),
                     n_steps, dt, method, alpha, external, 1)
    return recorder.trajectory(method=method, mass=mass, dt=dt, info=info or {"n_steps": n_steps})


def explicit_euler_critical_step(eigenvalues: np.ndarray) -> float:
    """The largest h with |1 + hκ| ≤ 1 for every eigenvalue κ of the first-order system.

    |1 + hκ|² = 1 + 2h Re κ + h²|κ|² ≤ 1 ⇔ h ≤ −2 Re κ / |κ|²; an eigenvalue with Re κ ≥ 0
    (undamped oscillation, Re κ = 0) allows no h > 0, so the result is 0.
    """
    kappa = np.asarray(eigenvalues, dtype=complex)
    kappa = kappa[np.abs(kappa) > 0]
    if kappa.size == 0:
        raise ValueError("no non-zero eigenvalues: the step is unbounded")
    return float(max(0.0, np.min(-2.0 * kappa.real / np.abs(kappa) ** 2)))


# --- integration loops and recording ---------------------------------------------------------

def _constant(t: float) -> float:
    return 1.0


def _load_factor(schedule: LoadSchedule, t: float) -> float:
    factor = schedule(t)
    if not np.isscalar(factor) or not np.isfinite(factor):
        raise ValueError(f"load_schedule({t!r}) returned {factor!r}: it must be a finite number")
    return float(factor)


def _initial(value: np.ndarray | None, problem: Problem, name: str) -> np.ndarray:
    n, dim = problem.mesh.n_nodes, problem.dim
    if value is None:
        return np.zeros(n * dim)
    value = np.asarray(value, dtype=float)
    if value.shape not in ((n, dim), (n * dim,)):
        raise ValueError(f"{name} must have shape ({n}, {dim}) or ({n * dim},), got {value.shape}")
    if not np.isfinite(value).all():
        raise ValueError(f"{name} holds non-finite values (first at dof "
                         f"{int(np.argmax(~np.isfinite(value.ravel())))})")
    return value.ravel().copy()


class _Recorder:
    """Collects the sampled history and the running energy account."""

    def __init__(self, system: DynamicSystem, record: str, probe_dofs: dict[str, int],
                 load: ExternalLoad):
        self.system, self.record, self.load = system, record, load
        self.probe_dofs = probe_dofs  # name -> node-major dof
        self.rows: list[tuple] = []
        self.u = self.v = None

    def add(self, t: float, u: np.ndarray, v: np.ndarray, dissipated: float, work: float,
            constraint_work: float, numerical: float | None) -> None:
        s = self.system
        if self.load.fixed_prescribed:
            violation = s.violation(u)
        else:
            gap = u[s.constrained] - self.load.prescribed(t)
            violation = float(np.abs(gap).max()) if gap.size else 0.0
        self.rows.append((t, 0.5 * v @ (s.M @ v), 0.5 * u @ (s.K @ u), dissipated, work,
                          constraint_work, numerical, violation,
                          u.copy() if self.record == "all" else u[list(self.probe_dofs.values())]))
        self.u, self.v = u, v

    def trajectory(self, **meta) -> Trajectory:
        columns = list(zip(*self.rows))
        t, T, U, D, W, Wc, N, g, states = columns
        states = np.array(states)
        s = self.system
        if self.record == "all":
            probes = {name: states[:, dof] for name, dof in self.probe_dofs.items()}
            displacement = states.reshape(len(t), s.n_nodes, s.dim)
        else:
            probes = {name: states[:, k] for k, name in enumerate(self.probe_dofs)}
            displacement = None
        return Trajectory(
            times=np.array(t), probes=probes, kinetic=np.array(T), strain=np.array(U),
            dissipated=np.array(D), external_work=np.array(W), constraint_work=np.array(Wc),
            numerical=None if N[0] is None else np.array(N), constraint_violation=np.array(g),
            final_displacement=self.u.reshape(s.n_nodes, s.dim),
            final_velocity=self.v.reshape(s.n_nodes, s.dim), displacement=displacement, **meta)


def _step_energies(system: DynamicSystem, du: np.ndarray, dv: np.ndarray) -> float:
    """½δvᵀMδv + ½ΔuᵀKΔu: the energy one Euler step adds (explicit) or removes (implicit).

    Explicit Euler (Δu = h v_p, M δv = h(−Ku_p − Cv_p + f_p + Aλ)): multiplying by v_p,
    T_n − T_p = h v_pᵀ(−Ku_p − Cv_p + f_p + Aλ) + ½δvᵀMδv and U_n − U_p = h v_pᵀKu_p +
    ½ΔuᵀKΔu, so the step adds the dissipation and work at v_p plus this term. Implicit Euler
    (Δu = h v_n, M δv = h(−Ku_n − Cv_n + f_n + Aλ)), multiplied by v_n: the same with v_n
    and this term subtracted.
    """
    return 0.5 * dv @ (system.M @ dv) + 0.5 * du @ (system.K @ du)


def _integrate_euler(system: DynamicSystem, recorder: _Recorder, u: np.ndarray, v: np.ndarray,
                     n_steps: int, dt: float, method: str, alpha: float,
                     load: ExternalLoad, record_every: int) -> None:
    implicit = method == "implicit_euler"
    step = (ImplicitEuler(system, dt, load) if implicit
            else BaumgarteAcceleration(system, alpha, load))
    sign = -1.0 if implicit else 1.0
    D = W = Wc = N = 0.0
    recorder.add(0.0, u, v, D, W, Wc, N)
    for k in range(n_steps):  # the time loop; each step is vectorised over all dofs
        t = k * dt
        if implicit:
            u_new, v_new, reactions = step(t + dt, u, v)
            t_power, v_power = t + dt, v_new
        else:
            load.check_fixed_prescribed(t, method)
            acceleration, reactions = step(t, u, v)
            u_new, v_new = u + dt * v, v + dt * acceleration
            t_power, v_power = t, v
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is reported below
            D += dt * float(v_power @ system.damping_force(v_power))
            W += dt * load.power(t_power, v_power)
            Wc += dt * float(reactions @ v_power)
            N += sign * _step_energies(system, u_new - u, v_new - v)
        if not (np.isfinite(v_new).all() and np.isfinite(N) and np.isfinite(D)):
            raise FloatingPointError(f"{method} diverged (non-finite values) at step {k + 1}, "
                                     f"t = {t + dt:g}: the step dt = {dt:g} is unstable")
        u, v = u_new, v_new
        if (k + 1) % record_every == 0 or k + 1 == n_steps:
            recorder.add(t + dt, u, v, D, W, Wc, N)


def _integrate_ivp(system: DynamicSystem, recorder: _Recorder, u: np.ndarray, v: np.ndarray,
                   n_steps: int, dt: float, alpha: float, load: ExternalLoad, rtol: float,
                   atol: float, ivp_method: str, record_every: int) -> int:
    """solve_ivp on y = [u; v; D; W; W_c] (the energy integrals ride along as extra states);
    returns the number of right-hand-side evaluations."""
    acceleration = BaumgarteAcceleration(system, alpha, load)
    n = system.n_dofs

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        u, v = y[:n], y[n:2 * n]
        load.check_fixed_prescribed(t, "ivp")
        a, reactions = acceleration(t, u, v)
        power = [float(v @ system.damping_force(v)), load.power(t, v), float(reactions @ v)]
        return np.concatenate([v, a, power])

    sample = sorted(set(range(0, n_steps + 1, record_every)) | {n_steps})
    times = dt * np.array(sample, dtype=float)
    result = solve_ivp(rhs, (0.0, times[-1]), np.concatenate([u, v, np.zeros(3)]),
                       method=ivp_method, t_eval=times, rtol=rtol, atol=atol)
    if not result.success:
        raise FloatingPointError(f"solve_ivp ({ivp_method}) failed: {result.message}")
    for t, y in zip(result.t, result.y.T):
        recorder.add(float(t), y[:n], y[n:2 * n], y[2 * n], y[2 * n + 1], y[2 * n + 2], None)
    return int(result.nfev)
