"""The lowest natural frequencies by each framework's own eigen solution, against the oracle
and against Euler–Bernoulli theory on the slender cantilever."""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd

from adapters.matrices import matrix_adapter
from contracts.problem import Problem

from .frequency_tolerance import frequency_tolerance
from .matrix_comparison import FRAMEWORKS


def frequencies(framework: str, problem: Problem, n_modes: int = 3,
                mass: str = "consistent") -> np.ndarray:
    """The lowest ω by one framework's own eigen solution (``Adapter.natural_frequencies``:
    the oracle's reference.modes, eigsh on scikit-fem's matrices, SLEPc on dolfinx's)."""
    return matrix_adapter(framework).natural_frequencies(problem, n_modes, mass)


FrequencySolver = Callable[[Problem, int, str], np.ndarray]


def frequency_table(levels: tuple[int, ...] = (0, 1, 2, 3),
                    frameworks: tuple[str, ...] = FRAMEWORKS, n_modes: int = 3,
                    mass: str = "consistent", case: str = "slender_cantilever",
                    solvers: dict[str, FrequencySolver] | None = None) -> pd.DataFrame:
    """ω per level, framework and mode on the slender cantilever: the error to
    Euler–Bernoulli, the difference to the oracle and its ``frequency_tolerance``.

    ``solvers`` (name -> f(problem, n_modes, mass) -> ω) are checked besides the frameworks
    (a test passes a deliberately wrong one there)."""
    solvers = {**{name: (lambda p, n, m, name=name: frequencies(name, p, n, m))
                  for name in frameworks}, **(solvers or {})}
    import cases
    from cases.dynamic_scenes import euler_bernoulli_frequencies

    rows = []
    for level in levels:
        problem = cases.build(case, level)
        p = problem.params
        theory = euler_bernoulli_frequencies(L=p["L"], D=p["D"], E=p["E"], rho=p["rho"],
                                             n_modes=n_modes)
        tolerance = frequency_tolerance(problem, n_modes, mass)
        oracle = frequencies("reference", problem, n_modes, mass)
        for name, solver in solvers.items():
            omega = oracle if name == "reference" else solver(problem, n_modes, mass)
            difference = np.abs(omega / oracle - 1)
            for mode in range(n_modes):
                rows.append({"level": level, "n_dofs": problem.n_dofs, "framework": name,
                             "mode": mode + 1, "omega": omega[mode],
                             "omega_euler_bernoulli": theory[mode],
                             "eb_error": omega[mode] / theory[mode] - 1,
                             "difference": difference[mode], "tolerance": tolerance[mode],
                             "agrees": bool(difference[mode] <= tolerance[mode])})
    return pd.DataFrame(rows)
