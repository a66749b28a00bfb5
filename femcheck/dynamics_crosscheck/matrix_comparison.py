"""Each framework's K, M, lumped M, C and f against the oracle's, entry by entry.

The discretisation and the (exact) integration are identical, so the max-norm relative
differences are round-off only.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from femcheck.adapters.matrices import assemble_matrices, matrix_frameworks
from femcheck.compare import max_norm_relative_difference
from femcheck.contracts.problem import Problem

#: every registered framework that assembles its own matrices, the oracle first
FRAMEWORKS = matrix_frameworks()


#: The parts of a ``DynamicSystem`` compared entry by entry.
MATRIX_FIELDS = ("K", "M", "M_lumped", "C", "f")


def available_frameworks(frameworks: tuple[str, ...] = FRAMEWORKS) -> tuple[str, ...]:
    """The frameworks among ``frameworks`` whose library imports here."""
    from femcheck.adapters import get_adapter

    return tuple(name for name in frameworks if get_adapter(name).available()[0])


def matrix_comparison(problem: Problem, damping=None,
                      frameworks: tuple[str, ...] = FRAMEWORKS[1:]) -> pd.DataFrame:
    """One row per framework and matrix: its max-norm relative difference to the oracle's."""
    oracle = assemble_matrices("reference", problem, damping)
    rows = []
    for name in frameworks:
        matrices = assemble_matrices(name, problem, damping)
        same_constraints = (np.array_equal(matrices.constrained, oracle.constrained)
                            and np.array_equal(matrices.prescribed, oracle.prescribed))
        for field in MATRIX_FIELDS:
            mine, theirs = getattr(matrices, field), getattr(oracle, field)
            if theirs is None:
                continue
            rows.append({"case": problem.name, "level": problem.level, "framework": name,
                         "matrix": field, "n_dofs": problem.n_dofs,
                         "difference": max_norm_relative_difference(mine, theirs),
                         "same_dirichlet": same_constraints})
    return pd.DataFrame(rows)
