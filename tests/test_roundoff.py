"""The round-off allowance between two direct solves: ε·κ₁(K_ff), never below 1e-10."""

import numpy as np

from femcheck import cases
from femcheck.roundoff import ROUND_OFF, condition_estimate, free_stiffness, roundoff_tolerance


def test_condition_estimate_matches_the_dense_one_norm_condition_number():
    problem = cases.build("cantilever", 0)
    K = free_stiffness(problem).toarray()
    exact = np.linalg.cond(K, 1)
    # Higham's estimator is a lower bound, exact in practice for small matrices; allow 10 %
    assert 0.9 * exact <= condition_estimate(problem) <= exact * (1 + 1e-8)


def test_well_conditioned_problems_keep_the_fixed_floor():
    tolerance, reason = roundoff_tolerance(cases.build("square", 1))
    assert tolerance == ROUND_OFF and "≤ 1e-10" in reason


def test_ill_conditioned_problems_get_eps_kappa_and_it_stays_tight():
    problem = cases.build("slender_cantilever", 0)
    tolerance, reason = roundoff_tolerance(problem)
    kappa = np.linalg.cond(free_stiffness(problem).toarray(), 1)
    assert ROUND_OFF < tolerance <= 1.01 * np.finfo(float).eps * kappa
    # still eight orders of magnitude below a real mistake (plane mode: ~9 % difference)
    assert tolerance < 1e-8
