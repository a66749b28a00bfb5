"""Dynamic scenes (FORMULATION §5): the slides' Report #5 block and a slender cantilever.

Neither is in the default static suite (``levels=()``); both are ordinary, valid static
Problems too (their loads applied at once), so every solver can still be cross-checked on them.
What a Problem cannot hold (the viscous constants, how long the load acts) is in
``problem.params`` and read back by ``damping_of`` and ``load_schedule_of``.

``report5_block`` — Hirai, slide 43 (Report #5): a rectangle W × H of a viscoelastic material,
its bottom (group "ground") fixed, a uniform downward pressure p on the middle third of its
top surface (group "pressed") for ``load_duration``, then released. Slide 42's constants:
E = 30, ν = 0.35, Kelvin–Voigt c = 20, ν_vis = 0.35, plane strain (the slides' λ is the 3D
one), ρ = 1. Level ℓ: 6·2^ℓ × 2·2^ℓ cells (the number across is a multiple of 3, so the
middle third is a union of facets, and even, so the top centre is a node: probe "top_uy").

``slender_cantilever`` — a beam [0, L] × [−D/2, D/2] in plane stress, clamped at x = 0
(group "clamped"), with a small uniform axial pull P on x = L (group "tip") so it is a static
case too; probe "tip_ux". The load is axial on purpose: a slender beam's bending response is
too sensitive to the rounding of K's entries for the static cross-checks' 1e-10
(docs/decisions.md). For modal checks against Euler–Bernoulli,
``euler_bernoulli_frequencies``: ω_n = (β_nL)² sqrt(EI/(ρA L⁴)) (thickness cancels).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from femcheck.cases.cantilever import beam_rectangle
from femcheck.cases.meshes import node_at, rectangle
from femcheck.cases.registry import CaseError, case, positive
from femcheck.contracts.problem import Dirichlet, Material, Mesh, Probe, Problem, Traction

#: β_nL of a clamped-free Euler–Bernoulli beam: the roots of cos βL cosh βL = −1.
CANTILEVER_BETA_L = (1.875104068711961, 4.694091132974175, 7.854757438237613,
                     10.995540734875467)


def euler_bernoulli_frequencies(*, L: float, D: float, E: float, rho: float,
                                n_modes: int = 3) -> np.ndarray:
    """ω_n = (β_nL)² sqrt(EI/(ρA L⁴)) of a clamped-free beam of depth D (I/A = D²/12)."""
    if not 1 <= n_modes <= len(CANTILEVER_BETA_L):
        raise ValueError(f"n_modes = {n_modes}: the table holds {len(CANTILEVER_BETA_L)} roots")
    beta_L = np.asarray(CANTILEVER_BETA_L[:n_modes])
    return beta_L**2 * np.sqrt(E * D**2 / (12.0 * rho * L**4))


def _middle_third(top: np.ndarray, points: np.ndarray, x0: float, x1: float) -> np.ndarray:
    """The top facets whose midpoints lie in the middle third of [x0, x1]."""
    middle = points[top].mean(axis=1)[:, 0]
    third = (x1 - x0) / 3.0
    tol = 1e-12 * (x1 - x0)
    return top[(middle > x0 + third - tol) & (middle < x1 - third + tol)]


@case("report5_block", dims=2, levels=(), has_exact=False,
      description="Hirai Report #5: viscoelastic block fixed at the bottom, pressure on the "
                  "middle third of the top for a while (plane strain; dynamics)")
def report5_block(level: int, *, width: float = 3.0, height: float = 1.0,
                  pressure: float = 1.0, load_duration: float = 5.0, E: float = 30.0,
                  nu: float = 0.35, c: float = 20.0, nu_vis: float = 0.35, rho: float = 1.0,
                  thickness: float = 1.0, diagonal: str = "right") -> Problem:
    """6·2^ℓ × 2·2^ℓ cells; the pressure acts for t < load_duration (see load_schedule_of)."""
    positive(width=width, height=height, pressure=pressure, load_duration=load_duration,
             thickness=thickness, rho=rho)
    if not (isinstance(c, (int, float)) and c >= 0 and np.isfinite(c)):
        raise CaseError(f"parameter c = {c!r} (the viscous modulus) must be finite and ≥ 0")
    nx, ny = 6 * 2**level, 2 * 2**level
    grid = rectangle(nx, ny, 0.0, width, 0.0, height, diagonal=diagonal)
    pressed = _middle_third(grid.boundaries["ymax"], grid.points, 0.0, width)
    mesh = Mesh(grid.points, grid.cells, {"ground": grid.boundaries["ymin"], "pressed": pressed},
                grid.diagonal)
    return Problem(
        name="report5_block", level=level, mesh=mesh,
        material=Material(E=E, nu=nu, plane="strain", thickness=thickness, rho=rho),
        dirichlet=(Dirichlet("ground", (0, 1)),),
        tractions=(Traction("pressed", np.array([0.0, -pressure])),),
        probes={"top_uy": Probe(node_at(mesh.points, (width / 2, height)), 1)},
        description=f"Report #5 block {width}×{height}, {nx}×{ny} cells ({diagonal}), pressure "
                    f"{pressure} on the middle third of the top for t < {load_duration}; "
                    f"E={E}, ν={nu}, c={c}, ν_vis={nu_vis}, ρ={rho}, plane strain",
    )


@case("slender_cantilever", dims=2, levels=(), has_exact=False,
      description="slender plane-stress cantilever (L/D = 20) clamped at x=0, for natural "
                  "frequencies against Euler–Bernoulli theory")
def slender_cantilever(level: int, *, L: float = 20.0, D: float = 1.0, E: float = 1000.0,
                       nu: float = 0.3, rho: float = 1.0, P: float = 1e-3, ny0: int = 2,
                       diagonal: str = "right") -> Problem:
    """ny = ny0·2^ℓ cells across the depth, round(L/D·ny) along; axial end pull P (resultant)."""
    positive(L=L, D=D, E=E, rho=rho)
    grid, nx, ny = beam_rectangle(level, L, D, ny0, diagonal)
    mesh = Mesh(grid.points, grid.cells,
                {"clamped": grid.boundaries["xmin"], "tip": grid.boundaries["xmax"]},
                grid.diagonal)
    omega = euler_bernoulli_frequencies(L=L, D=D, E=E, rho=rho)
    return Problem(
        name="slender_cantilever", level=level, mesh=mesh,
        material=Material(E=E, nu=nu, plane="stress", thickness=1.0, rho=rho),
        dirichlet=(Dirichlet("clamped", (0, 1)),),
        tractions=(Traction("tip", np.array([P / D, 0.0])),),
        probes={"tip_ux": Probe(node_at(mesh.points, (L, 0.0)), 0)},
        description=f"slender cantilever {L}×{D} (L/D={L / D:g}), {nx}×{ny} cells "
                    f"({diagonal}), plane stress; Euler–Bernoulli ω₁..₃ = "
                    f"{', '.join(f'{w:.5g}' for w in omega)}",
    )


def damping_of(problem: Problem) -> tuple[float, float] | None:
    """The Kelvin–Voigt constants (c, ν_vis) a case put in its params, or None."""
    if "c" in problem.params and "nu_vis" in problem.params:
        return float(problem.params["c"]), float(problem.params["nu_vis"])
    return None


def load_schedule_of(problem: Problem) -> Callable[[float], float]:
    """The load factor over time: 1 for t < load_duration, then 0 (1 throughout if the case
    has no load_duration)."""
    duration = problem.params.get("load_duration")
    if duration is None:
        return lambda t: 1.0
    return lambda t: 1.0 if t < duration else 0.0
