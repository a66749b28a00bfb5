"""StVK under strong compression against Neo-Hookean: the slides' StVK loses convexity.

The setup (``squeezed_block``): a unit square, two triangles, in uniaxial strain: every
node prescribed (x fixed everywhere, the bottom fixed, the top moved down) to the stretch
s = 1 → ``FINAL_STRETCH`` in ``STEPS`` load steps, so F = diag(1, s) exactly and each code
reports the force its top needs, the reaction R(s) = P_yy(s) × width (thickness 1):

- StVK: E_yy = ½(s² − 1), S_yy = (λ + 2μ) E_yy, P_yy = s S_yy = ½(λ + 2μ)(s³ − s). Its
  compressive force peaks at dP/ds = 0, s* = 1/√3 ≈ 0.577, at P* = −(λ + 2μ)/(3√3), and
  falls to 0 as s → 0: the energy ψ = (λ + 2μ)(s² − 1)²/8 is not convex in s, and a
  flattened element (s = 0) costs only (λ + 2μ)/8 per volume, so nothing keeps an element
  from turning inside out (ψ(−s) = ψ(s));
- Neo-Hookean: P_yy = μ(s − 1/s) + λ ln(s)/s, monotone, → −∞ and ψ → ∞ as J = s → 0.

``compression_study`` solves both laws through every capable adapter and tabulates each
step's force against the closed forms; ``peak_stretch`` finds StVK's peak from a code's
forces (a cubic through them: P_yy is exactly cubic in s). ``force_control_study`` is the
same weakness under a dead load, by Newton: compression2d at pressure ``PRESSURE`` (past
StVK's limit load) has a right-side-out Neo-Hookean equilibrium and none for StVK; every
code must find the first and fail (or be refused at admission, femcheck.admission) on
the second.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from femcheck.contracts.problem import Dirichlet, Material, Problem

E, NU = 10.0, 0.3
FINAL_STRETCH = 0.2
STEPS = 40
LAWS = ("stvk", "neo_hookean")
#: compression2d's pressure (E = 10) beyond StVK's limit load, in 8 load steps
PRESSURE, PRESSURE_STEPS = 3.0, 8


def squeezed_block(law: str = "stvk", final_stretch: float = FINAL_STRETCH,
                   steps: int = STEPS) -> Problem:
    """The block of the module docstring, top moved to y = ``final_stretch`` in ``steps``
    equal steps (the stretch after step k is 1 − (1 − s_final)·k/steps)."""
    from femcheck.cases.meshes import rectangle, with_groups

    if not 0.0 < final_stretch < 1.0:
        raise ValueError(f"final_stretch = {final_stretch!r} must lie in (0, 1): a compression "
                         "that keeps every element right side out")
    mesh = with_groups(rectangle(1, 1), bottom="ymin", top="ymax")
    moved = np.zeros((mesh.n_nodes, 2))
    moved[:, 1] = final_stretch - 1.0
    return Problem(
        name="squeezed_block", level=0, mesh=mesh,
        material=Material(E=E, nu=NU, plane="strain", law=law),
        dirichlet=(Dirichlet("bottom", (0, 1)), Dirichlet("top", (0, 1), moved)),
        load_steps=tuple((k + 1) / steps for k in range(steps)),
        params={"law": law, "final_stretch": final_stretch},
        description=f"unit square, 2 triangles, uniaxial strain to s = {final_stretch:g} in "
                    f"{steps} steps, {law}")


def compression_spec(law: str, final_stretch: float, steps: int) -> dict:
    return {"factory": "femcheck.stress.strong_compression:squeezed_block", "args": [law],
            "kwargs": {"final_stretch": float(final_stretch), "steps": int(steps)}}


def stretches(problem: Problem) -> np.ndarray:
    """The stretch s after each load step."""
    final = problem.params["final_stretch"]
    return 1.0 - (1.0 - final) * np.asarray(problem.load_steps)


def uniaxial_force(law: str, s: np.ndarray, problem: Problem) -> np.ndarray:
    """P_yy(s) × width of the module docstring's closed forms (width 1, thickness 1)."""
    from femcheck.adapters.lame import lame_parameters

    lam, mu = lame_parameters(problem.material, 2)
    s = np.asarray(s, float)
    if law == "stvk":
        return 0.5 * (lam + 2.0 * mu) * (s**3 - s)
    return mu * (s - 1.0 / s) + lam * np.log(s) / s


def stvk_peak(problem: Problem) -> tuple[float, float]:
    """(s*, P*) = (1/√3, −(λ + 2μ)/(3√3)): StVK's largest compressive force."""
    from femcheck.adapters.lame import lame_parameters

    lam, mu = lame_parameters(problem.material, 2)
    return 1.0 / np.sqrt(3.0), -(lam + 2.0 * mu) / (3.0 * np.sqrt(3.0))


def peak_stretch(s: np.ndarray, force: np.ndarray) -> tuple[float, float]:
    """The stretch and force of the largest compression, from a cubic least-squares fit of
    force against stretch (exact for StVK in uniaxial strain): the root of its derivative
    inside the sampled range where the force is smallest; (nan, nan) if it has none."""
    cubic = np.polynomial.Polynomial.fit(s, force, 3)
    roots = cubic.deriv().roots()
    inside = [float(r.real) for r in roots
              if abs(r.imag) < 1e-12 and s.min() < r.real < s.max()]
    if not inside:
        return float("nan"), float("nan")
    best = min(inside, key=lambda r: cubic(r))
    return best, float(cubic(best))


def top_force(solution, problem: Problem) -> np.ndarray:
    """The y reaction summed over the top nodes, per load step."""
    top = np.unique(problem.mesh.boundaries["top"])
    return solution.step_reactions[:, top, 1].sum(axis=1)


def compression_study(laws=LAWS, final_stretch: float = FINAL_STRETCH, steps: int = STEPS,
                      adapters=None) -> pd.DataFrame:
    """One row per law × adapter × load step: the stretch, the code's top force, the
    closed form, the strain energy per volume (the block's volume is 1)."""
    from femcheck.stress.framework_solves import capable_adapters, solve_specs

    runs = [(name, compression_spec(law, final_stretch, steps))
            for law in laws for name in capable_adapters((law,), adapters)]
    rows = []
    for (name, spec), solution in zip(runs, solve_specs(runs)):
        law = spec["args"][0]
        problem = squeezed_block(law, final_stretch, steps)
        s = stretches(problem)
        expected = uniaxial_force(law, s, problem)
        if solution.status != "ok" or solution.step_reactions is None:
            rows.append({"law": law, "adapter": name, "status": solution.status,
                         "reason": solution.reason or "no per-step reactions", "stretch": np.nan})
            continue
        force = top_force(solution, problem)
        for k, step in enumerate(solution.steps):
            rows.append({"law": law, "adapter": name, "status": "ok", "reason": "",
                         "stretch": s[k], "force": force[k], "expected_force": expected[k],
                         "energy_per_volume": step.strain_energy})
    return pd.DataFrame(rows)


def force_control_study(laws=LAWS, adapters=None) -> pd.DataFrame:
    """One row per law × adapter: compression2d at ``PRESSURE``, the Solution as admitted
    (status, reason) and the top corner's vertical displacement."""
    from femcheck import cases
    from femcheck.admission import admit
    from femcheck.runner import problem_spec
    from femcheck.stress.framework_solves import capable_adapters, solve_specs

    runs = [(name, problem_spec("compression2d", 0, {"law": law, "p": PRESSURE,
                                                     "steps": PRESSURE_STEPS}))
            for law in laws for name in capable_adapters((law,), adapters)]
    rows = []
    for (name, spec), solution in zip(runs, solve_specs(runs)):
        problem = cases.build(*spec["args"], **spec["kwargs"])
        solution = admit(solution, problem, name)
        corner = problem.probes["corner_uy"].node
        rows.append({"law": spec["kwargs"]["law"], "adapter": name, "pressure": PRESSURE,
                     "status": solution.status, "reason": solution.reason,
                     "corner_uy": float(solution.displacement[corner, 1]) if solution.ok
                     else np.nan})
    return pd.DataFrame(rows)
