"""A framework's error norms from its difference to the oracle equal the quadrature's."""

import numpy as np
import pytest

from femcheck import cases
from femcheck.contracts.problem import ExactSolution, Material, Problem
from femcheck.norms_by_difference import DifferenceNorms
from femcheck.reference import solve
from femcheck.reference.errors import ExactSamples, error_norms
from femcheck.reference.samples import interval_mesh

# The two evaluations are equal in exact arithmetic; in floating point they differ by
# round-off relative to the largest term summed, ~1e-16·‖e_o‖²/‖e_a‖² (≤ 1e-16·MAX_CANCELLATION
# is guarded): 1e-12 relative leaves that a factor 10⁴ of room and still catches any
# missing or mis-scaled term (those differ at the size of the perturbation's share).
RTOL = 1e-12


def parabola_problem() -> Problem:
    """1D: u = x² on [0, 1] (an exact solution P1 cannot represent), E = 3, area 2."""
    exact = ExactSolution(lambda x: x**2, lambda x: (2 * x)[:, :, None])
    return Problem("parabola", 0, interval_mesh(8), Material(E=3.0, nu=0.0, thickness=2.0),
                   exact=exact)


PROBLEMS = {
    "manufactured2d": lambda: cases.build("manufactured2d", 2),  # plane strain
    "cantilever": lambda: cases.build("cantilever", 1),  # plane stress, thickness
    "manufactured3d": lambda: cases.build("manufactured3d", 1),
}


def oracle_field(problem: Problem) -> np.ndarray:
    if problem.dim == 1:  # the nodal interpolant: a P1 field with a known, nonzero error
        return problem.mesh.points**2
    return solve(problem).displacement


@pytest.mark.parametrize("name", [*PROBLEMS, "parabola"])
@pytest.mark.parametrize("scale", [0.0, 1e-10, 1e-3, 1.0])
def test_norms_of_a_nearby_field_equal_the_quadrature(name, scale):
    """From a round-off-sized difference (another framework) to one as large as the field
    itself (a wrong framework): the same norms as reference.errors integrates."""
    problem = PROBLEMS[name]() if name in PROBLEMS else parabola_problem()
    samples = ExactSamples(problem)
    oracle = oracle_field(problem)
    nearby = DifferenceNorms(problem, oracle, samples)
    rng = np.random.default_rng(7)
    field = oracle + scale * np.abs(oracle).max() * rng.standard_normal(oracle.shape)
    expected = error_norms(problem, field, samples=samples)
    obtained = nearby.error_norms(field)
    assert obtained is not None and obtained.keys() == expected.keys()
    for key, value in expected.items():
        assert obtained[key] == pytest.approx(value, rel=RTOL, abs=0.0), key


def test_exact_norms_are_the_quadratures_bit_for_bit():
    problem = PROBLEMS["manufactured2d"]()
    samples = ExactSamples(problem)
    u = oracle_field(problem)
    obtained = DifferenceNorms(problem, u, samples).error_norms(u + 1e-12)
    expected = error_norms(problem, u, samples=samples)
    assert all(obtained[f"{n}_exact"] == expected[f"{n}_exact"] for n in ("l2", "h1", "energy"))


@pytest.mark.parametrize("name", [*PROBLEMS, "parabola", "patch3d"])
def test_the_oracles_own_norms_are_the_quadratures_bit_for_bit(name):
    """Its norms come from the pass that makes the moments: the same sums in the same order."""
    problem = (PROBLEMS[name]() if name in PROBLEMS else cases.build(name, 0)
               if name == "patch3d" else parabola_problem())
    samples = ExactSamples(problem)
    u = oracle_field(problem)
    assert DifferenceNorms(problem, u, samples).oracle_norms() == error_norms(problem, u,
                                                                              samples=samples)


def test_a_patch_test_is_left_to_the_quadrature():
    """The oracle's error is round-off there: no difference form (None), so the reported
    value stays the quadrature's own."""
    problem = cases.build("patch2d", 0)
    samples = ExactSamples(problem)
    u = solve(problem).displacement
    assert DifferenceNorms(problem, u, samples).error_norms(u * (1 + 1e-12)) is None


def test_terms_that_cancel_are_left_to_the_quadrature():
    """Negative case: measured from a far-off field, an accurate one's small error would be
    the difference of large terms; the guard refuses it instead of returning round-off."""
    problem = PROBLEMS["manufactured2d"]()
    samples = ExactSamples(problem)
    u = solve(problem).displacement
    far = u + 100.0 * np.abs(u).max()  # a "reference" shifted by 100 × the field
    assert DifferenceNorms(problem, far, samples).error_norms(u) is None
    assert DifferenceNorms(problem, u, samples).error_norms(u) is not None


def test_samples_of_another_problem_are_refused():
    problem, other = PROBLEMS["manufactured2d"](), cases.build("manufactured2d", 1)
    with pytest.raises(ValueError, match="another problem"):
        DifferenceNorms(problem, oracle_field(problem), ExactSamples(other))
