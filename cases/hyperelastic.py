"""Finite-strain cases (FORMULATION §6): the same bodies as the linear cases, with a
hyperelastic law (``law``: "stvk" or "neo_hookean"; "linear" gives the linear model for
comparison) and ``steps`` equal load steps, loads large enough that linear elasticity is
visibly wrong.

- ``bending2d``: a slender plane-strain cantilever (20:1) under a dead tip shear that bends
  it by more than a third of its length;
- ``compression2d``: a square block on rollers pressed by a dead pressure on its top;
- ``bending3d``: the 3D box cantilever of ``cantilever3d`` under ten times its end shear.
No exact solutions: the checks are agreement with the oracle at every load step,
equilibrium, and the stored baselines.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from femcheck.cases.cantilever import beam_rectangle, cantilever3d
from femcheck.cases.meshes import node_at, rectangle, with_groups
from femcheck.cases.registry import CaseError, case, positive
from femcheck.contracts.problem import Dirichlet, Material, Probe, Problem, Traction


def load_factors(steps: int) -> tuple[float, ...]:
    """``steps`` equal load steps ending at the full load, 1.0."""
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise CaseError(f"parameter steps = {steps!r} must be an integer ≥ 1")
    return tuple((k + 1) / steps for k in range(steps))


def _law(law: str, steps: int) -> tuple[str, tuple[float, ...]]:
    if law not in ("linear", "stvk", "neo_hookean"):
        raise CaseError(f"parameter law = {law!r} must be 'stvk', 'neo_hookean' or 'linear'")
    return law, (() if law == "linear" else load_factors(steps))


@case("bending2d", dims=2, levels=(0,), has_exact=False,
      description="slender plane-strain cantilever 20:1 bent by a dead tip shear beyond a third "
                  "of its length, StVK, 4 load steps")
def bending2d(level: int, *, L: float = 10.0, D: float = 0.5, E: float = 1e4, nu: float = 0.3,
              P: float = 4.0, law: str = "stvk", steps: int = 4, ny0: int = 2) -> Problem:
    """round(L/D·ny) × ny cells, ny = ny0·2^ℓ; clamped at x = 0, shear P (total) at x = L."""
    positive(L=L, D=D)
    law, load_steps = _law(law, steps)
    grid, nx, ny = beam_rectangle(level, L, D, ny0, "right")
    mesh = with_groups(grid, clamped="xmin", tip="xmax")
    tip = node_at(mesh.points, (L, 0.0))
    return Problem(
        name="bending2d", level=level, mesh=mesh,
        material=Material(E=E, nu=nu, plane="strain", law=law),
        dirichlet=(Dirichlet("clamped", (0, 1)),),
        tractions=(Traction("tip", np.array([0.0, P / D])),),
        probes={"tip_ux": Probe(tip, 0), "tip_uy": Probe(tip, 1)},
        load_steps=load_steps,
        description=f"cantilever {L}×{D} plane strain, {nx}×{ny} cells, tip shear P={P}, "
                    f"{law}, {len(load_steps) or 1} load steps",
    )


@case("compression2d", dims=2, levels=(0,), has_exact=False,
      description="unit square block on rollers under a dead pressure on its top, "
                  "Neo-Hookean, 4 load steps")
def compression2d(level: int, *, E: float = 10.0, nu: float = 0.3, p: float = 3.0,
                  law: str = "neo_hookean", steps: int = 4) -> Problem:
    """2·2^ℓ × 2·2^ℓ cells; rollers on x = 0 and y = 0, pressure p on y = 1."""
    law, load_steps = _law(law, steps)
    n = 2 * 2**level
    mesh = with_groups(rectangle(n, n, 0.0, 1.0, 0.0, 1.0, diagonal="crossed"),
                       left="xmin", bottom="ymin", top="ymax")
    corner = node_at(mesh.points, (1.0, 1.0))
    return Problem(
        name="compression2d", level=level, mesh=mesh,
        material=Material(E=E, nu=nu, plane="strain", law=law),
        dirichlet=(Dirichlet("left", (0,)), Dirichlet("bottom", (1,))),
        tractions=(Traction("top", np.array([0.0, -p])),),
        probes={"corner_ux": Probe(corner, 0), "corner_uy": Probe(corner, 1)},
        load_steps=load_steps,
        description=f"block 1×1, {mesh.n_cells} triangles, rollers, pressure {p} on top, "
                    f"E={E}, {law}, {len(load_steps) or 1} load steps",
    )


@case("bending3d", dims=3, levels=(0,), has_exact=False,
      description="the cantilever3d box under 10× its end shear (tip deflection ~45 % of the "
                  "length), Neo-Hookean, 2 load steps")
def bending3d(level: int, *, P: float = 10.0, law: str = "neo_hookean", steps: int = 2
              ) -> Problem:
    """cantilever3d's mesh, clamp and probes, end shear P in z."""
    law, load_steps = _law(law, steps)
    linear = cantilever3d(level, P=P)
    return replace(
        linear, name="bending3d", material=replace(linear.material, law=law),
        load_steps=load_steps,
        description=f"3D cantilever 5×1×1, {linear.mesh.n_cells} tets, end shear P={P} in z, "
                    f"{law}, {len(load_steps) or 1} load steps")
