"""The added frameworks' own K, M, lumped M, C and f (``assemble_matrices``) against the
oracle's, and the trajectories and natural frequencies that follow from them.

The same comparisons as test_dynamics_crosscheck (for scikit-fem and FEniCSx), with its
tolerances: identical P1 discretisation and exact integration leave round-off only in the
matrices (1e-12 relative); trajectories and frequencies within their derived tolerances
(``Scene.tolerance``, ``frequency_tolerance``). A framework not installed here is a skip.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import pytest
from test_dynamics_crosscheck import (
    MATRIX_TOLERANCE,
    VISCOUS,
    frequency_rows,
    matrices_of,
    matrix_problems,
    oracle_trajectory,
    scene,
)

from femcheck.adapters import get_adapter
from femcheck.adapters.matrices import assemble_matrices, matrix_frameworks
from femcheck.compare import max_norm_relative_difference
from femcheck.dynamics_crosscheck.matrix_comparison import matrix_comparison
from femcheck.dynamics_crosscheck.scenes import SCENES
from femcheck.dynamics_crosscheck.trajectories import compare_trajectories

ADDED = ("ngsolve", "felupe", "nutils", "mfem", "getfem", "kratos", "sfepy")
#: Finding: Kratos 10.4's consistent mass of a linear tetrahedron is integrated by the rule
#: it picks for an exact mass (GetIntegrationMethodForExactMassMatrixEvaluation: the
#: 4-point GI_GAUSS_2), whose points are stored to 8 digits (0.58541020, 0.13819660), so
#: M is off by 7.5e-9 relative, whatever INTEGRATION_ORDER says; row sums (the lumped
#: mass) only need linears and are exact. Triangles (3-point rule at 1/6, 2/3) are exact.
KRATOS_TET_MASS = (1e-9, 1e-8)
#: ... which the cantilever3d trajectory shows: its tip drifts by 1.6e-10 of its motion,
#: beyond the round-off tolerance 1e-10
KRATOS_TET_MASS_SCENES = {"cantilever3d"}


@functools.lru_cache(maxsize=None)
def availability(framework: str) -> tuple[bool, str]:
    return get_adapter(framework).available()


def skip_unless_available(framework: str) -> None:
    ok, reason = availability(framework)
    if not ok:
        pytest.skip(reason)


def test_every_added_framework_assembles_its_own_matrices():
    assert set(ADDED) <= set(matrix_frameworks())


@pytest.mark.parametrize("framework", ADDED)
@pytest.mark.parametrize("key", sorted(matrix_problems()))
def test_matrices_equal_the_oracle(framework, key):
    skip_unless_available(framework)
    problem = matrix_problems()[key]
    table = matrix_comparison(problem, VISCOUS, (framework,))
    assert set(table["matrix"]) == {"K", "M", "M_lumped", "C", "f"}
    worst = table.set_index("matrix")["difference"]
    if framework == "kratos" and problem.dim == 3:  # the finding, asserted so a fix shows
        low, high = KRATOS_TET_MASS
        assert low < worst["M"] < high, worst.to_dict()
        worst = worst.drop("M")
    assert (worst <= MATRIX_TOLERANCE).all(), worst.to_dict()
    assert table["same_dirichlet"].all()


@pytest.mark.parametrize("framework", ADDED)
def test_a_wrong_density_is_seen_in_the_matrices(framework):
    """Negative: the framework's M of ρ 1 % too high is 1e-2 from the oracle's, far beyond
    the round-off tolerance (and its K is not affected)."""
    skip_unless_available(framework)
    problem = matrix_problems()["box-prescribed"]
    heavy = replace(problem, material=replace(problem.material, rho=1.01 * problem.material.rho))
    wrong = get_adapter(framework).assemble_matrices(heavy)
    oracle = assemble_matrices("reference", problem)
    assert max_norm_relative_difference(wrong.M, oracle.M) == pytest.approx(0.01, rel=1e-6)
    assert max_norm_relative_difference(wrong.K, oracle.K) <= MATRIX_TOLERANCE


@pytest.mark.parametrize("framework", ADDED)
@pytest.mark.parametrize("name", sorted(SCENES))
def test_trajectories_agree_with_the_oracle(framework, name):
    skip_unless_available(framework)
    s = scene(name)
    differences = compare_trajectories(s.simulate(matrices_of(framework, name)),
                                       oracle_trajectory(name), s.probe)
    tolerance = s.tolerance()  # max(1e-10, (2 + ω₁t)·s₁): see Scene.tolerance
    assert differences["probe_max"] > 0 and differences["energy_max"] > 0
    if framework == "kratos" and name in KRATOS_TET_MASS_SCENES:
        assert differences["probe_difference"] > tolerance, differences  # still the finding
        return
    for key in ("probe_difference", "energy_difference", "dissipation_difference"):
        assert differences[key] <= tolerance, (key, differences[key], tolerance)


@pytest.mark.parametrize("framework", ADDED)
def test_frequencies_agree_with_the_oracle(framework):
    skip_unless_available(framework)
    table = frequency_rows((framework,))
    rows = table[table["framework"] == framework]
    assert len(rows) == 9  # 3 levels × 3 modes
    assert (rows["difference"] <= rows["tolerance"]).all(), rows
    assert rows["tolerance"].max() <= 2e-8  # the eigenproblem's conditioning, no more
