"""Conditioning of the constrained stiffness K_ff and CG+AMG iterations against h, ν and the
element aspect ratio.

The problem is a rectangle fixed on its whole boundary under a uniform body force, plane
strain (``box_problem``), in the series of ``conditioning_study``. For each mesh:

- κ₂(K_ff) = λ_max/λ_min from scipy's eigsh (λ_max by Lanczos, λ_min in shift-invert about
  0), and femcheck.roundoff's κ₁ estimate (Higham's 1-norm estimator);
- the CG + pyamg smoothed-aggregation iterations to a relative residual 1e-10
  (reference.solve(..., dirichlet="elimination", solver="cg+pyamg-sa")).

Theory: κ₂ ∝ h⁻² on a quasi-uniform mesh; κ₂ ∝ λ/μ ∝ 1/(1 − 2ν) as ν → 0.5 when the
mesh has enough divergence-free fields that λ_min stays put (crossed diagonals) — on
one-diagonal meshes locking lifts λ_min too and κ₂ grows more slowly; elements of aspect a
in a fixed domain give κ₂ ∝ (h/a)⁻², while stretching domain and elements together leaves
κ₂ bounded (λ_min and λ_max both grow like a). ``fitted_slope`` gives the observed exponent
from a log-log fit.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import scipy.linalg
import scipy.sparse.linalg as spla

from femcheck.contracts.problem import BodyForce, Dirichlet, Material, Problem

# Below this many free dofs both extreme eigenvalues come from a dense eigvalsh.
DENSE_FREE_DOFS = 600
# The "aspect-cells" series refines as it stretches: keep its finest mesh affordable.
MAX_STRETCHED_CELLS = 5_000


def box_problem(nx: int, ny: int | None = None, *, width: float = 1.0, nu: float = 0.3,
                diagonal: str = "right", E: float = 1.0) -> Problem:
    """[0, width] × [0, 1], nx × ny cells, fixed boundary, body force (0, −1), plane strain."""
    from femcheck.cases.meshes import rectangle, with_groups

    ny = nx if ny is None else ny
    mesh = with_groups(rectangle(nx, ny, 0.0, width, 0.0, 1.0, diagonal=diagonal),
                       boundary="boundary")
    return Problem(name="box", level=0, mesh=mesh, material=Material(E=E, nu=nu, plane="strain"),
                   dirichlet=(Dirichlet("boundary", (0, 1)),),
                   body_forces=(BodyForce(np.array([0.0, -1.0])),),
                   description=f"[0,{width:g}]×[0,1], {nx}×{ny} cells ({diagonal}), fixed "
                               f"boundary, ν={nu}")


def extreme_eigenvalues(problem: Problem) -> tuple[float, float]:
    """(λ_min, λ_max) of the oracle's K_ff."""
    from femcheck.roundoff import free_stiffness

    K = free_stiffness(problem)
    if K.shape[0] <= DENSE_FREE_DOFS:
        values = scipy.linalg.eigvalsh(K.toarray())
        return float(values[0]), float(values[-1])
    largest = spla.eigsh(K, k=1, which="LA", return_eigenvectors=False, tol=1e-8)[0]
    smallest = spla.eigsh(K, k=1, sigma=0.0, which="LM", return_eigenvectors=False)[0]
    return float(smallest), float(largest)


def conditioning_row(problem: Problem) -> dict:
    """κ₂ (eigsh), κ₁ (estimate) and CG+AMG iterations of one problem."""
    from femcheck import reference
    from femcheck.roundoff import condition_estimate

    smallest, largest = extreme_eigenvalues(problem)
    solution = reference.solve(problem, dirichlet="elimination", solver="cg+pyamg-sa")
    return {"n_dofs": problem.n_dofs, "h": problem.h, "lambda_min": smallest,
            "lambda_max": largest, "kappa2": largest / smallest,
            "kappa1_estimate": condition_estimate(problem),
            "cg_amg_iterations": solution.solver.iterations,
            "cg_converged": solution.solver.converged}


def fitted_slope(x, y) -> float:
    """The exponent p of y ∝ x^p, least squares in log-log."""
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def conditioning_study(sizes=(4, 8, 16, 32), nus=(0.3, 0.45, 0.49, 0.499, 0.4999),
                       aspects=(1, 4, 16, 64), n: int = 16) -> pd.DataFrame:
    """One row per mesh, in five series:

    "h": n × n cells of the unit square; "nu" / "nu-crossed": ν on n × n cells with one /
    crossed diagonals; "aspect-domain": n × n cells of [0, a] × [0, 1] (domain and elements
    stretched together); "aspect-cells": n × a·n cells of the unit square (elements of
    aspect a, the smallest edge h/a).
    """
    series = [("h", size, dict(nx=size)) for size in sizes]
    series += [("nu", nu, dict(nx=n, nu=nu)) for nu in nus]
    series += [("nu-crossed", nu, dict(nx=n, nu=nu, diagonal="crossed")) for nu in nus]
    series += [("aspect-domain", a, dict(nx=n, width=float(a))) for a in aspects]
    series += [("aspect-cells", a, dict(nx=n, ny=a * n)) for a in aspects
               if a * n * n <= MAX_STRETCHED_CELLS]
    return pd.DataFrame([{"series": name, "parameter": value,
                          **conditioning_row(box_problem(**kwargs))}
                         for name, value, kwargs in series])


def conditioning_slopes(table: pd.DataFrame) -> pd.DataFrame:
    """Per series, the fitted exponent of κ₂ against its variable (1/h, 1/(1 − 2ν), a) and
    the CG+AMG iterations at its two ends."""
    variables = {"h": ("1/h", lambda p: p),  # parameter = cells per side ∝ 1/h
                 "nu": ("1/(1-2nu)", lambda p: 1.0 / (1.0 - 2.0 * p)),
                 "nu-crossed": ("1/(1-2nu)", lambda p: 1.0 / (1.0 - 2.0 * p)),
                 "aspect-domain": ("aspect ratio", lambda p: p),
                 "aspect-cells": ("aspect ratio", lambda p: p)}
    rows = []
    for series, (name, variable) in variables.items():
        part = table[table["series"] == series]
        if len(part) >= 2:
            rows.append({"series": series, "against": name,
                         "kappa2_exponent": fitted_slope(variable(part["parameter"].astype(float)),
                                                         part["kappa2"]),
                         "kappa2_first": float(part["kappa2"].iloc[0]),
                         "kappa2_last": float(part["kappa2"].iloc[-1]),
                         "iterations_first": int(part["cg_amg_iterations"].iloc[0]),
                         "iterations_last": int(part["cg_amg_iterations"].iloc[-1])})
    return pd.DataFrame(rows)
