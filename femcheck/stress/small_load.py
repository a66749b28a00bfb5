"""The small-load limit: every nonlinear code approaches its own linear solution.

For a load scaled by t → 0 the hyperelastic equilibrium is u(t) = t u₁ + t² u₂ + O(t³),
u₁ the linear model's solution, so u_nonlinear − u_linear = t² u₂ + O(t³): the difference
falls as the load squared. For the cantilevers the leading term is the axial shortening
of the bent beam (u_x ∝ t², the deflection's correction is O(t³)).

``small_load_study`` solves ``CASES`` at the load fractions ``FRACTIONS`` of their full
load, nonlinearly (one load step) and linearly, through every adapter with the case's
law; ``fitted_exponent`` is the slope of log max|u_nl − u_lin| on log t. The fractions
keep the difference well above Newton's tolerance floor κ₁(K_T)·NEWTON_RTOL (≈ 7e-6 of
the displacement for the 20:1 beam) and low enough that the O(t³) term bends the slope by
a few hundredths only.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: case: (its law here, its full load parameter and value)
CASES = {"bending2d": ("stvk", "P", 4.0), "bending3d": ("neo_hookean", "P", 10.0)}
FRACTIONS = (0.002, 0.004, 0.008, 0.016, 0.032)


def load_spec(case: str, fraction: float, law: str) -> dict:
    """The case at ``fraction`` of its full load, one load step (or linear)."""
    _, parameter, full = CASES[case]
    return {"factory": "femcheck.cases:build", "args": [case, 0],
            "kwargs": {parameter: full * fraction, "law": law, "steps": 1}}


def fitted_exponent(fractions, differences) -> float:
    """The exponent p of difference ∝ fraction^p, least squares in log-log."""
    return float(np.polyfit(np.log(np.asarray(fractions, float)),
                            np.log(np.asarray(differences, float)), 1)[0])


def small_load_study(cases=tuple(CASES), fractions=FRACTIONS, adapters=None) -> pd.DataFrame:
    """One row per case × adapter × load fraction: max|u_nl − u_lin| of that code's two
    solves, relative to max|u_lin| too."""
    from femcheck.stress.framework_solves import capable_adapters, solve_specs

    runs, keys = [], []
    for case in cases:
        law = CASES[case][0]
        for name in capable_adapters((law,), adapters):
            for fraction in fractions:
                runs += [(name, load_spec(case, fraction, law)),
                         (name, load_spec(case, fraction, "linear"))]
                keys.append((case, law, name, fraction))
    solutions = solve_specs(runs)
    rows = []
    for k, (case, law, name, fraction) in enumerate(keys):
        nonlinear, linear = solutions[2 * k], solutions[2 * k + 1]
        failed = [s for s in (nonlinear, linear) if s.status != "ok"]
        row = {"case": case, "law": law, "adapter": name, "load_fraction": fraction,
               "status": "ok" if not failed else failed[0].status,
               "reason": failed[0].reason if failed else ""}
        if not failed:
            gap = float(np.abs(nonlinear.displacement - linear.displacement).max())
            row.update(difference=gap,
                       relative_difference=gap / float(np.abs(linear.displacement).max()),
                       newton_iterations=nonlinear.solver.iterations)
        rows.append(row)
    return pd.DataFrame(rows)
