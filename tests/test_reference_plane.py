"""Plane stress vs plane strain, and the thickness: uniaxial tension has a linear exact
solution, which P1 reproduces to rounding (1e-12 relative) on an irregular mesh.

Rectangle [0, 2]×[0, 1]; rollers on the left (u_x = 0) and bottom (u_y = 0); traction
(σ, 0) on the right. Plane stress: u_x = σx/E, u_y = −νσy/E. Plane strain (ε_zz = 0):
u_x = (1−ν²)σx/E, u_y = −ν(1+ν)σy/E.
"""

import numpy as np
import pytest

from femcheck.contracts.problem import Dirichlet, Material, PointLoad, Problem, Traction
from femcheck.reference import effective_lame, lame_parameters, plane_stress_lambda, solve
from femcheck.reference.samples import rectangle_mesh

E, NU, SIGMA, H = 50.0, 0.3, 0.2, 0.25
MESH = rectangle_mesh(4, 3, lengths=(2.0, 1.0), jitter=0.3, seed=7)
ROLLERS = (Dirichlet("left", (0,)), Dirichlet("bottom", (1,)))


def exact(plane: str) -> np.ndarray:
    x, y = MESH.points[:, 0], MESH.points[:, 1]
    if plane == "stress":
        return np.column_stack([SIGMA * x / E, -NU * SIGMA * y / E])
    return np.column_stack([(1 - NU**2) * SIGMA * x / E, -NU * (1 + NU) * SIGMA * y / E])


def tension(plane: str, thickness: float = H) -> Problem:
    return Problem("tension", 0, MESH, Material(E=E, nu=NU, plane=plane, thickness=thickness),
                   dirichlet=ROLLERS, tractions=(Traction("right", np.array([SIGMA, 0.0])),))


def tension_by_point_loads(thickness: float) -> Problem:
    """The same load as nodal forces σ·H·|edge|/2, computed here for the thickness H."""
    forces = np.zeros((MESH.n_nodes, 2))
    for a, b in MESH.boundaries["right"]:  # a handful of hand-summed edges, as on the slides
        half = 0.5 * np.linalg.norm(MESH.points[b] - MESH.points[a]) * H * SIGMA
        forces[[a, b], 0] += half
    loads = tuple(PointLoad(int(n), forces[n]) for n in np.flatnonzero(forces[:, 0]))
    return Problem("tension_points", 0, MESH,
                   Material(E=E, nu=NU, plane="stress", thickness=thickness),
                   dirichlet=ROLLERS, point_loads=loads)


def matches(u: np.ndarray, expected: np.ndarray) -> bool:
    """Exact reproduction up to direct-solve rounding: 1e-12 relative to max|u|."""
    return bool(np.abs(u - expected).max() <= 1e-12 * np.abs(expected).max())


def test_plane_stress_lambda_formula():
    lam, mu = lame_parameters(E, NU)
    assert lam == pytest.approx(NU * E / ((1 + NU) * (1 - 2 * NU)), rel=1e-15)
    assert mu == pytest.approx(E / (2 * (1 + NU)), rel=1e-15)
    assert plane_stress_lambda(lam, mu) == pytest.approx(NU * E / (1 - NU**2), rel=1e-14)
    plane_stress = effective_lame(Material(E, NU, plane="stress"))[0]
    assert plane_stress == pytest.approx(NU * E / (1 - NU**2), rel=1e-14)
    assert effective_lame(Material(E, NU, plane="strain"))[0] == pytest.approx(lam, rel=1e-15)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_uniaxial_tension_is_exact(plane):
    assert matches(solve(tension(plane)).displacement, exact(plane))


def test_plane_strain_is_stiffer_along_the_load_and_contracts_more_across():
    stress = solve(tension("stress")).displacement
    strain = solve(tension("strain")).displacement
    tip = int(np.argmax(MESH.points[:, 0] + MESH.points[:, 1]))  # the corner (2, 1)
    # ratio (1−ν²) along x, (1+ν) across: both far from 1 at ν = 0.3
    assert strain[tip, 0] == pytest.approx((1 - NU**2) * stress[tip, 0], rel=1e-12)
    assert strain[tip, 1] == pytest.approx((1 + NU) * stress[tip, 1], rel=1e-12)
    assert 0 < strain[tip, 0] < stress[tip, 0]
    assert strain[tip, 1] < stress[tip, 1] < 0


def test_swapping_plane_stress_and_strain_is_detected():
    """Negative: the plane-stress check rejects a plane-strain solution (error ≈ ν² ≫ 1e-12)."""
    assert not matches(solve(tension("strain")).displacement, exact("stress"))
    assert not matches(solve(tension("stress")).displacement, exact("strain"))


def test_thickness_multiplies_stiffness():
    """Point loads carry no h, so u is exact only if K includes h; dropping h is detected."""
    assert matches(solve(tension_by_point_loads(thickness=H)).displacement, exact("stress"))
    assert not matches(solve(tension_by_point_loads(thickness=1.0)).displacement, exact("stress"))


def test_traction_and_point_load_versions_agree():
    by_traction = solve(tension("stress"))
    by_points = solve(tension_by_point_loads(H))
    assert matches(by_points.displacement, by_traction.displacement)
    assert by_points.strain_energy == pytest.approx(by_traction.strain_energy, rel=1e-12)
