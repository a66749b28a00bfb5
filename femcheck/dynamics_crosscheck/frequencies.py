"""The lowest natural frequencies by each framework's own eigen solution, against the oracle,
and on the slender cantilever against beam theory: Euler–Bernoulli (the slender limit) and
Timoshenko (shear and rotary inertia, κ = 5/6), which the 2D solid converges to.

``frequency_limits`` extrapolates each framework's ω over the levels (Richardson, the GCI
study of ``femcheck.convergence``) and compares the limit with both theories: the error to
Euler–Bernoulli grows with refinement because the limit is not Euler–Bernoulli's."""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd

from femcheck.adapters.matrices import matrix_adapter
from femcheck.contracts.problem import Problem

from .frequency_tolerance import frequency_tolerance
from .matrix_comparison import FRAMEWORKS
from .timoshenko_beam import timoshenko_frequencies


def frequencies(framework: str, problem: Problem, n_modes: int = 3,
                mass: str = "consistent") -> np.ndarray:
    """The lowest ω by one framework's own eigen solution (``Adapter.natural_frequencies``:
    the oracle's reference.modes, eigsh on scikit-fem's matrices, SLEPc on dolfinx's)."""
    return matrix_adapter(framework).natural_frequencies(problem, n_modes, mass)


FrequencySolver = Callable[[Problem, int, str], np.ndarray]


def beam_theories(problem: Problem, n_modes: int) -> dict[str, np.ndarray]:
    """Euler–Bernoulli's and Timoshenko's ω of a beam case (one with L, D, E, ν, ρ among
    its parameters, such as the slender cantilever); empty for any other case."""
    from femcheck.cases.dynamic_scenes import euler_bernoulli_frequencies

    p = problem.params
    if not {"L", "D", "E", "nu", "rho"} <= set(p) or problem.dim != 2:
        return {}
    thickness = problem.material.thickness
    return {
        "euler_bernoulli": euler_bernoulli_frequencies(L=p["L"], D=p["D"], E=p["E"],
                                                       rho=p["rho"], n_modes=n_modes),
        "timoshenko": timoshenko_frequencies(L=p["L"], D=p["D"], E=p["E"], nu=p["nu"],
                                             rho=p["rho"], thickness=thickness,
                                             n_modes=n_modes),
    }


def frequency_table(levels: tuple[int, ...] = (0, 1, 2, 3),
                    frameworks: tuple[str, ...] = FRAMEWORKS, n_modes: int = 3,
                    mass: str = "consistent", case: str = "slender_cantilever",
                    solvers: dict[str, FrequencySolver] | None = None,
                    params: dict | None = None) -> pd.DataFrame:
    """ω per level, framework and mode of ``case`` (with ``params``): the difference to the
    oracle and its ``frequency_tolerance``, and for a beam case the errors to
    Euler–Bernoulli and Timoshenko theory.

    ``solvers`` (name -> f(problem, n_modes, mass) -> ω) are checked besides the frameworks
    (a test passes a deliberately wrong one there)."""
    solvers = {**{name: (lambda p, n, m, name=name: frequencies(name, p, n, m))
                  for name in frameworks}, **(solvers or {})}
    from femcheck import cases

    rows = []
    for level in levels:
        problem = cases.build(case, level, **(params or {}))
        theories = beam_theories(problem, n_modes)
        tolerance = frequency_tolerance(problem, n_modes, mass)
        oracle = frequencies("reference", problem, n_modes, mass)
        for name, solver in solvers.items():
            omega = oracle if name == "reference" else solver(problem, n_modes, mass)
            difference = np.abs(omega / oracle - 1)
            for mode in range(n_modes):
                row = {"level": level, "n_dofs": problem.n_dofs, "h": problem.h,
                       "framework": name, "mode": mode + 1, "omega": omega[mode]}
                if theories:
                    eb, timoshenko = theories["euler_bernoulli"], theories["timoshenko"]
                    row |= {"omega_euler_bernoulli": eb[mode],
                            "eb_error": omega[mode] / eb[mode] - 1,
                            "omega_timoshenko": timoshenko[mode],
                            "timoshenko_error": omega[mode] / timoshenko[mode] - 1}
                rows.append(row | {"difference": difference[mode],
                                   "tolerance": tolerance[mode],
                                   "agrees": bool(difference[mode] <= tolerance[mode])})
    return pd.DataFrame(rows)


# Timoshenko theory is itself a model of the 2D solid: what it leaves out (the section's
# warping, the transverse normal stress) costs of order (D/L)² × the shear correction.
# Measured on the slender cantilever (L/D = 20, 5 levels): the Richardson limits sit 0.055 %,
# 0.080 % and 0.124 % above Timoshenko's modes 1–3, against 0.14 %, 1.3 % and 3.0 % below
# Euler–Bernoulli's; a band of 0.2 % separates the two theories from mode 2 on.
TIMOSHENKO_BAND = 2e-3

#: The verdicts of a limit against Timoshenko (``timoshenko_verdict``).
AGREES, DISAGREES, INCONCLUSIVE = "agrees", "disagrees", "inconclusive"


def timoshenko_verdict(limit_vs_timoshenko: float, gci_fine: float) -> str:
    """AGREES within TIMOSHENKO_BAND; DISAGREES beyond the band widened by the finest
    level's GCI; INCONCLUSIVE between the two.

    The GCI bounds the finest level's error (conservatively: safety factor 1.25), and the
    Richardson limit is no worse in the asymptotic range; from coarse levels that bound
    exceeds the band (levels 0-2 of the slender cantilever: GCI 3.8 %, the limit 0.39 %
    below Timoshenko, against 0.06 % above it from levels 2-4), so a limit outside the
    band is then no evidence that the solid and the beam differ: finer levels decide.
    """
    distance = abs(limit_vs_timoshenko)
    if distance <= TIMOSHENKO_BAND:
        return AGREES
    return DISAGREES if distance > TIMOSHENKO_BAND + abs(gci_fine) else INCONCLUSIVE


def frequency_limits(table: pd.DataFrame) -> pd.DataFrame:
    """Per framework and mode, the Richardson limit of ω over the table's levels (three at
    least; the finest three are used) with its order and GCI, against beam theory
    (``timoshenko_verdict``)."""
    from femcheck.convergence import grid_convergence

    rows = []
    if table.empty or table["level"].nunique() < 3:
        return pd.DataFrame(rows)
    for (name, mode), group in table.groupby(["framework", "mode"], sort=False):
        group = group.sort_values("level")
        study = grid_convergence(group["h"].to_numpy(), group["omega"].to_numpy())
        row = {"framework": name, "mode": mode,
               "levels": ",".join(str(level) for level in group["level"]),
               "omega_finest": group["omega"].iloc[-1], "omega_limit": study.phi_extrapolated,
               "order": study.p, "gci_fine": study.gci21,
               "asymptotic_ratio": study.asymptotic_ratio}
        limit = study.phi_extrapolated
        for theory, column in (("timoshenko", "omega_timoshenko"),
                               ("euler_bernoulli", "omega_euler_bernoulli")):
            if column in group:
                value = group[column].iloc[0]
                row |= {column: value,
                        f"limit_vs_{theory}": limit / value - 1 if limit else np.nan}
        if "omega_timoshenko" in row:
            row["timoshenko_verdict"] = timoshenko_verdict(row["limit_vs_timoshenko"],
                                                           study.gci21)
            row["agrees_with_timoshenko"] = row["timoshenko_verdict"] == AGREES
        rows.append(row)
    return pd.DataFrame(rows)
