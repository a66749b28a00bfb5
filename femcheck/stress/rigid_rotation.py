"""Large rotation, the slides' artifact: a bar turned rigidly by its Dirichlet data.

The setup (``rotated_bar``): a bar L × 1 (× 1 in 3D) one element thick, so every node lies
on the boundary, every node prescribed to its place after a rigid rotation by θ about the
z axis through the origin, u = (R(θ) − I) X, in one load step. No node is free, so the
exact answer of every model is that rigid rotation and what each code reports is its
strain energy of a rotated body:

- linear (Cauchy strain ε = ½(F + Fᵀ) − I): F = R gives ε = (cos θ − 1)(I − e_z⊗e_z) in
  3D and (cos θ − 1) I in 2D, so tr ε = 2(cos θ − 1), tr ε² = 2(cos θ − 1)² and

      U_linear(θ) = 2 (λ + μ) (1 − cos θ)² V      (V the volume, times the thickness in 2D)

  in 2D (plane strain) and 3D alike: the spurious energy grows as (1 − cos θ)², ~θ⁴/2
  for small θ, and is 8 (λ + μ) V at 180°;
- StVK and Neo-Hookean (Green strain E = ½(FᵀF − I) = 0 for F = R): U = 0, up to the
  round-off of F = D_s D_m⁻¹ from the rotated coordinates (``round_off_bound``).

``rotation_study`` solves each angle × law through every capable adapter (the linear law:
every adapter) and tabulates the energy against the closed form.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from femcheck.contracts.problem import Dirichlet, Material, Problem

ANGLES = (10.0, 45.0, 90.0, 180.0)
LAWS = ("linear", "stvk", "neo_hookean")
E, NU = 1.0, 0.3
LENGTH = 4.0
CELLS_ALONG = 8


def rotation_matrix(theta_degrees: float, dim: int) -> np.ndarray:
    """R(θ) about the z axis (2 × 2 in 2D)."""
    theta = np.radians(theta_degrees)
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return R[:dim, :dim]


def rotated_bar(angle: float, law: str = "stvk", dim: int = 2) -> Problem:
    """The bar of the module docstring, every node at R(θ)X: one load step (1.0) for a
    hyperelastic law, a linear solve for ``law="linear"``."""
    from femcheck.cases.meshes import box, rectangle, with_groups

    if dim == 2:
        grid = rectangle(CELLS_ALONG, 1, 0.0, LENGTH, 0.0, 1.0)
    elif dim == 3:
        grid = box(CELLS_ALONG, 1, 1, upper=(LENGTH, 1.0, 1.0))
    else:
        raise ValueError(f"rotated_bar: dim must be 2 or 3, got {dim!r}")
    mesh = with_groups(grid, everywhere="boundary")
    R = rotation_matrix(angle, dim)
    values = mesh.points @ (R - np.eye(dim)).T
    return Problem(
        name=f"rotated_bar{dim}d", level=0, mesh=mesh,
        material=Material(E=E, nu=NU, plane="strain" if dim == 2 else None, law=law),
        dirichlet=(Dirichlet("everywhere", tuple(range(dim)), values),),
        load_steps=() if law == "linear" else (1.0,),
        params={"angle": angle, "law": law},
        description=f"bar {LENGTH:g}×1{'×1' if dim == 3 else ''}, one element thick, every "
                    f"node rotated rigidly by {angle:g}°, {law}")


def rotation_spec(angle: float, law: str, dim: int) -> dict:
    """The spec an isolated child builds the Problem from."""
    return {"factory": "femcheck.stress.rigid_rotation:rotated_bar", "args": [float(angle)],
            "kwargs": {"law": law, "dim": dim}}


def volume(problem: Problem) -> float:
    """The body's volume (area × thickness in 2D)."""
    from femcheck.contracts.geometry import signed_measures

    return float(signed_measures(problem.mesh.points, problem.mesh.cells).sum()
                 * (problem.material.thickness if problem.dim == 2 else 1.0))


def linear_rotation_energy(problem: Problem, angle: float) -> float:
    """U_linear(θ) = 2 (λ + μ) (1 − cos θ)² V (the module docstring)."""
    from femcheck.adapters.lame import lame_parameters

    lam, mu = lame_parameters(problem.material, problem.dim)
    return 2.0 * (lam + mu) * (1.0 - np.cos(np.radians(angle))) ** 2 * volume(problem)


def round_off_bound(problem: Problem) -> float:
    """The energy a rigid rotation may show from round-off alone.

    The prescribed u = (R − I)X carries an error ε·|X|; differenced over an element of
    size h it puts ε·(|X|_max / h) into each entry of F, so E and ln J are off by
    δ = C ε |X|_max / h (C = 10 for the few products that form them). Neo-Hookean's
    ψ = μ tr E − μ ln J + (λ/2)(ln J)² is first order in δ (its two first-order terms
    cancel only exactly): |ψ| ≤ d (λ + 2μ) δ; StVK's is second order, far below."""
    from femcheck.adapters.lame import lame_parameters

    lam, mu = lame_parameters(problem.material, problem.dim)
    extent = float(np.abs(problem.mesh.points).max())
    delta = 10.0 * np.finfo(float).eps * extent / problem.h
    return problem.dim * (lam + 2.0 * mu) * delta * volume(problem)


def rotation_study(angles=ANGLES, laws=LAWS, dims=(2, 3), adapters=None) -> pd.DataFrame:
    """One row per dim × law × angle × adapter: the strain energy, the closed form (linear)
    or the round-off bound, and the displacement's largest difference to (R − I)X."""
    from femcheck.stress.framework_solves import capable_adapters, solve_specs

    runs, keys = [], []
    for law in laws:
        names = capable_adapters(() if law == "linear" else (law,), adapters)
        for dim in dims:
            for angle in angles:
                for name in names:
                    runs.append((name, rotation_spec(angle, law, dim)))
                    keys.append((dim, law, angle, name))
    rows = []
    for (dim, law, angle, name), solution in zip(keys, solve_specs(runs)):
        problem = rotated_bar(angle, law, dim)
        exact = problem.dirichlet[0].values
        expected = linear_rotation_energy(problem, angle) if law == "linear" else 0.0
        ok = solution.status == "ok"
        rows.append({
            "dim": dim, "law": law, "angle": angle, "adapter": name, "status": solution.status,
            "reason": "" if ok else solution.reason,
            "strain_energy": solution.strain_energy if ok else np.nan,
            "expected_energy": expected, "round_off_bound": round_off_bound(problem),
            "energy_over_volume": (solution.strain_energy / volume(problem)) if ok else np.nan,
            "max_displacement_error": (float(np.abs(solution.displacement - exact).max())
                                       if ok else np.nan)})
    return pd.DataFrame(rows)
