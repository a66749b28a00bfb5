"""Tests of femcheck.compare: field and scalar differences between two Solutions."""

import numpy as np
import pytest
import scipy.sparse as sp

from femcheck.compare import (
    compare_fields,
    compare_solutions,
    max_norm_relative_difference,
    relative_difference,
)
from femcheck.contracts.problem import Dirichlet, Material, Mesh, Probe, Problem
from femcheck.contracts.solution import Solution, failed

# Exact arithmetic on these small hand-made fields: only float round-off remains.
ROUNDOFF = 1e-14


def square_problem() -> Problem:
    """The unit square as two triangles, with a probe at node 2."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cells = np.array([[0, 1, 2], [0, 2, 3]])
    mesh = Mesh(points, cells, {"left": np.array([[3, 0]])})
    return Problem(
        name="square", level=0, mesh=mesh, material=Material(1.0, 0.3, "stress"),
        dirichlet=(Dirichlet("left", (0, 1)),), probes={"corner_uy": Probe(2, 1)},
    )


def solution(adapter: str, u: np.ndarray, energy: float | None = None) -> Solution:
    return Solution(adapter=adapter, case="square", level=0, displacement=u,
                    strain_energy=energy, external_work=None if energy is None else 2 * energy)


REFERENCE_U = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 2.0], [0.0, 0.0]])  # max ‖u‖ = 5


def test_field_difference_is_nodal_euclidean_over_max_reference_norm():
    candidate = REFERENCE_U.copy()
    candidate[2] += [0.3, 0.4]  # ‖d‖ = 0.5 at node 2 only
    difference = compare_fields(candidate, REFERENCE_U)
    assert difference.scale == pytest.approx(5.0, abs=ROUNDOFF)
    assert difference.max_absolute == pytest.approx(0.5, abs=ROUNDOFF)
    assert difference.max_relative == pytest.approx(0.1, abs=ROUNDOFF)
    # RMS over 4 nodes: sqrt(0.25 / 4) = 0.25, over the scale 5.
    assert difference.rms_relative == pytest.approx(0.05, abs=ROUNDOFF)
    assert difference.worst_node == 2
    assert difference.relative


def test_identical_fields_differ_by_zero():
    difference = compare_fields(REFERENCE_U, REFERENCE_U.copy())
    assert difference.max_relative == 0.0 and difference.rms_relative == 0.0


def test_zero_reference_field_gives_absolute_difference():
    candidate = np.zeros((4, 2))
    candidate[1] = [0.0, 1e-3]
    difference = compare_fields(candidate, np.zeros((4, 2)))
    assert not difference.relative
    assert difference.max_relative == pytest.approx(1e-3, abs=ROUNDOFF)


def test_bad_fields_are_rejected_with_the_culprit_named():
    with pytest.raises(ValueError, match="shape"):
        compare_fields(np.zeros((3, 2)), np.zeros((4, 2)))
    bad = REFERENCE_U.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="node 3"):
        compare_fields(bad, REFERENCE_U)


def test_relative_difference_and_its_zero_reference_rule():
    assert relative_difference(1.1, 1.0) == pytest.approx(0.1, abs=ROUNDOFF)
    assert relative_difference(-0.9, -1.0) == pytest.approx(0.1, abs=ROUNDOFF)
    assert relative_difference(2e-3, 0.0) == 2e-3  # absolute when the reference is 0
    assert relative_difference(0.0, 0.0) == 0.0
    with pytest.raises(ValueError, match="strain_energy"):
        relative_difference(np.nan, 1.0, "strain_energy")


def test_max_norm_relative_difference_follows_the_same_zero_reference_rule():
    """The field form of relative_difference: max |a − b| / max |b|, absolute when b = 0,
    for arrays and sparse matrices alike (sparse: no densifying, an empty difference is 0)."""
    b = np.array([[1.0, -4.0], [2.0, 0.0]])
    a = b + np.array([[0.0, 0.2], [0.0, -0.1]])
    assert max_norm_relative_difference(a, b) == pytest.approx(0.2 / 4.0, abs=ROUNDOFF)
    assert max_norm_relative_difference(sp.csr_matrix(a), sp.csr_matrix(b)) == pytest.approx(
        0.05, abs=ROUNDOFF)
    assert max_norm_relative_difference(sp.csr_matrix(b), sp.csr_matrix(b)) == 0.0
    assert max_norm_relative_difference(np.full(3, 1e-3), np.zeros(3)) == 1e-3  # absolute
    # one large entry elsewhere does not hide a difference: the scale is b's largest entry
    assert max_norm_relative_difference(np.array([1.0, 1.5]), np.array([1.0, 1.0])) == 0.5


def test_compare_solutions_reports_field_energy_and_probe_differences():
    problem = square_problem()
    candidate_u = REFERENCE_U.copy()
    candidate_u[2, 1] = 2.2  # the probe (node 2, uy) is 10% off
    result = compare_solutions(problem, solution("cand", candidate_u, 1.01),
                               solution("oracle", REFERENCE_U, 1.0))
    assert result["candidate"] == "cand" and result["reference"] == "oracle"
    assert result["max_rel_displacement"] == pytest.approx(0.2 / 5.0, abs=ROUNDOFF)
    assert result["worst_node"] == 2
    assert result["rel_strain_energy"] == pytest.approx(0.01, abs=ROUNDOFF)
    assert result["rel_external_work"] == pytest.approx(0.01, abs=ROUNDOFF)
    assert result["rel_probe_corner_uy"] == pytest.approx(0.1, abs=ROUNDOFF)


def test_compare_solutions_leaves_out_energies_a_solver_did_not_give():
    problem = square_problem()
    result = compare_solutions(problem, solution("cand", REFERENCE_U),
                               solution("oracle", REFERENCE_U, 1.0))
    assert "rel_strain_energy" not in result
    assert result["max_rel_displacement"] == 0.0


def test_compare_solutions_refuses_failed_or_misshapen_solutions():
    problem = square_problem()
    reference = solution("oracle", REFERENCE_U, 1.0)
    with pytest.raises(ValueError, match="'broken'.*singular"):
        compare_solutions(problem, failed("broken", "square", 0, "singular matrix"), reference)
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        compare_solutions(problem, solution("short", REFERENCE_U[:3]), reference)
