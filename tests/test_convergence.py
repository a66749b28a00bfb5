"""Convergence of the oracle (reference/) on the cases with exact solutions.

These tests check the cases and the oracle together: a P1 solution must reproduce a linear
field exactly, converge at order 2 in L2 and 1 in H1 / energy on the manufactured solutions,
converge to the Timoshenko tip deflection, and be in equilibrium. A deliberately wrong
problem (body force off by 10 %, wrong plane mode) must NOT converge to the exact solution.

Observed orders are slopes of np.polyfit(log h, log e, 1), h the largest edge length.
Rate bands are ±0.1 around the theoretical order: P1 on these smooth solutions is in its
asymptotic range on the finest levels used (measured slopes are within 0.07 of theory).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from femcheck import cases
from femcheck.cases.cantilever import tip_deflection
from femcheck.reference import solve
from femcheck.reference.errors import error_norms


def observed_order(h: list[float], e: list[float]) -> float:
    """Slope of log e against log h (least squares)."""
    return float(np.polyfit(np.log(h), np.log(e), 1)[0])


def error_table(problems, quadrature_degree: int = 6, **solve_options) -> dict[str, list]:
    """h and the l2/h1/energy errors of the oracle's solution over a list of Problems."""
    table = {"h": [], "l2": [], "h1": [], "energy": [], "l2_rel": []}
    for problem in problems:
        solution = solve(problem, **solve_options)
        errors = error_norms(problem, solution.displacement, degree=quadrature_degree)
        table["h"].append(problem.h)
        for norm in ("l2", "h1", "energy"):
            table[norm].append(errors[norm])
        table["l2_rel"].append(errors["l2"] / errors["l2_exact"])
    return table


# ---- patch tests -------------------------------------------------------------------------


@pytest.mark.parametrize("name,levels,params", [
    ("patch2d", (0, 1, 2), dict(plane="strain")),
    ("patch2d", (0, 1, 2), dict(plane="stress", diagonal="crossed")),
    ("patch3d", (0, 1), dict()),
    ("patch3d", (0,), dict(pattern="five")),
    ("tetrahedron", (0, 1, 2), dict()),
    ("tetrahedron", (2,), dict(pattern="five", perturb=0.3)),
])
@pytest.mark.parametrize("dirichlet", ["lagrange", "elimination"])
def test_linear_field_is_reproduced_exactly(name, levels, params, dirichlet):
    for level in levels:
        problem = cases.build(name, level, **params)
        u = solve(problem, dirichlet=dirichlet).displacement
        exact = problem.exact.displacement(problem.mesh.points)
        # Identical discretisation, direct solve: only round-off (~1e-15 × condition) is left.
        np.testing.assert_allclose(u, exact, rtol=0, atol=1e-12 * np.abs(exact).max())


# ---- manufactured solutions ----------------------------------------------------------------


@pytest.mark.parametrize("params", [dict(plane="strain", diagonal="right"),
                                    dict(plane="stress", diagonal="crossed", nu=0.4),
                                    dict(plane="strain", diagonal="alternating", perturb=0.2)],
                         ids=["strain-right", "stress-crossed", "perturbed"])
def test_manufactured_2d_rates(params):
    # Levels 0..4 = 4..64 cells per side. Level 0-1 (4 and 8 cells for sin 2πx) are
    # pre-asymptotic (L2 slope 1.6-1.9), so the fit uses levels 2, 3, 4.
    table = error_table([cases.build("manufactured2d", level, **params) for level in range(5)])
    finest = slice(2, None)
    assert observed_order(table["h"][finest], table["l2"][finest]) == pytest.approx(2.0, abs=0.1)
    assert observed_order(table["h"][finest], table["h1"][finest]) == pytest.approx(1.0, abs=0.1)
    assert (observed_order(table["h"][finest], table["energy"][finest])
            == pytest.approx(1.0, abs=0.1))
    assert table["l2_rel"][-1] < 2e-3  # and the error really goes to zero


def test_manufactured_3d_rates():
    # Levels 0..3 = 2..16 cubes per side (up to 16³·6 = 24576 tets). 3D P1 is slow to
    # reach its asymptotic range: the pairwise L2 slopes are about 1.2, 1.75, 1.93, so the
    # orders are measured on the two finest levels and the slopes must rise towards 2.
    # CG + smoothed-aggregation AMG to rtol 1e-12 (its error is ~1e-12 relative, far
    # below the discretisation error ~1e-2) and a degree-4 quadrature (error O(h^5)) keep
    # this test at a few seconds.
    table = error_table([cases.build("manufactured3d", level) for level in range(4)],
                        quadrature_degree=4, dirichlet="elimination", solver="cg+pyamg-sa",
                        rtol=1e-12)
    finest = slice(2, None)
    assert observed_order(table["h"][finest], table["l2"][finest]) == pytest.approx(2.0, abs=0.1)
    assert observed_order(table["h"][finest], table["h1"][finest]) == pytest.approx(1.0, abs=0.1)
    assert (observed_order(table["h"][finest], table["energy"][finest])
            == pytest.approx(1.0, abs=0.1))
    pairwise = np.diff(np.log(table["l2"])) / np.diff(np.log(table["h"]))
    assert np.all(np.diff(pairwise) > 0), pairwise  # approaching order 2 from below


def test_wrong_body_force_does_not_converge():
    # Negative control: f scaled by 1.1. The discrete solutions converge to 1.1·u, so the
    # relative L2 error plateaus at 0.1 instead of falling like h².
    problems = []
    for level in range(5):
        problem = cases.build("manufactured2d", level)
        force = problem.body_forces[0]
        problems.append(replace(problem, body_forces=(replace(force, values=1.1 * force.values),)))
    table = error_table(problems)
    assert table["l2_rel"][-1] == pytest.approx(0.1, abs=0.01)
    assert observed_order(table["h"][2:], table["l2"][2:]) < 0.3  # a plateau, not order 2


# ---- Timoshenko beam ---------------------------------------------------------------------


def tip_errors(problems) -> np.ndarray:
    """Relative error of the probe tip_uy against the exact plane-stress deflection."""
    errors = []
    for problem in problems:
        probe = problem.probes["tip_uy"]
        u = solve(problem).displacement[probe.node, probe.component]
        p = problem.params
        exact = tip_deflection(L=p["L"], D=p["D"], E=p["E"], nu=p["nu"], P=p["P"],
                               plane="stress")
        errors.append(abs(u - exact) / abs(exact))
    return np.array(errors)


def test_cantilever_tip_deflection_converges_at_order_2():
    # Levels 0..4: 8×2 .. 128×32 cells (L=48, D=12). P1 triangles lock in bending on the
    # coarse levels (58 % error at 8×2), then the error falls by ~4 per level.
    problems = [cases.build("cantilever", level) for level in range(5)]
    errors = tip_errors(problems)
    assert np.all(np.diff(errors) < 0), errors  # monotone
    h = [p.h for p in problems]
    assert observed_order(h[2:], errors[2:]) == pytest.approx(2.0, abs=0.1)
    assert errors[-1] < 0.01
    # The whole field, too: energy-norm error of order 1.
    table = error_table(problems[2:])
    assert observed_order(table["h"], table["energy"]) == pytest.approx(1.0, abs=0.1)


def test_wrong_plane_mode_breaks_the_cantilever():
    # Negative control: solve in plane strain against the plane-stress exact solution
    # (same clamped values and traction). The tip error plateaus near the plane-strain
    # stiffening (~ν² = 9 %) instead of falling like h².
    problems = []
    for level in range(5):
        problem = cases.build("cantilever", level)
        problems.append(replace(problem, material=replace(problem.material, plane="strain")))
    errors = tip_errors(problems)
    assert errors[-1] > 0.05
    h = [p.h for p in problems]
    assert observed_order(h[2:], errors[2:]) < 0.5


# ---- the slides' square: equilibrium --------------------------------------------------------


@pytest.mark.parametrize("level", [0, 1, 2, 3])
@pytest.mark.parametrize("dirichlet", ["lagrange", "elimination"])
def test_square_wall_reactions_balance_the_pressure(level, dirichlet):
    problem = cases.build("square", level)
    solution = solve(problem, dirichlet=dirichlet)
    reactions = solution.reactions
    wall = problem.mesh.boundary_nodes("wall")
    off_wall = np.setdiff1d(np.arange(problem.mesh.n_nodes), wall)
    # Load resultant: p · |P2P5| · h with |P2P5| = 1.
    pressure = np.asarray(problem.params["pressure"])
    load = pressure * 1.0 * problem.material.thickness
    # Force balance: reactions + load = 0 (direct solve: round-off, 1e-10 relative).
    scale = np.abs(load).max()
    np.testing.assert_allclose(reactions[wall].sum(axis=0), -load, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(reactions[off_wall], 0.0, atol=1e-10 * scale)
    # Moment balance about the origin: the uniform load acts at the midpoint (2, 0.5) of
    # P2P5; the reactions act at the wall nodes.
    x = problem.mesh.points
    moment = np.sum(x[wall, 0] * reactions[wall, 1] - x[wall, 1] * reactions[wall, 0])
    moment += 2.0 * load[1] - 0.5 * load[0]
    assert abs(moment) < 1e-10 * scale
