"""From a framework's dof numbering to the Problem's node-major order (dof = node·dim + component).

Every adapter that hands out its own matrices (``Adapter.assemble_matrices``) renumbers them
with these, so the matrices of two frameworks compare entry by entry; also the row-sum
lumped mass and the Problem whose stiffness is the Kelvin–Voigt damping C.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from contracts.problem import Problem


def viscous_problem(problem: Problem, damping: tuple[float, float]) -> Problem:
    """The Problem with (E, ν) replaced by (c, ν_vis): its stiffness is the damping C."""
    c, nu_vis = damping
    return replace(problem, material=replace(problem.material, E=c, nu=nu_vis))


def row_sum_lumping(M: sp.spmatrix) -> sp.csr_matrix:
    """diag(M·1): the lumped mass from a consistent mass matrix."""
    return sp.diags(np.asarray(M.sum(axis=1)).ravel(), format="csr")


def in_node_major(A: sp.spmatrix, order: np.ndarray) -> sp.csr_matrix:
    """A renumbered so that row/column k is the framework's dof ``order[k]``."""
    return sp.csr_matrix(A)[order][:, order].tocsr()


def constrained_in_node_major(constrained: np.ndarray, values: np.ndarray, order: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Framework dofs ``constrained`` (with ``values``) as sorted node-major dofs."""
    node_major = np.empty(order.size, dtype=np.int64)
    node_major[order] = np.arange(order.size)
    dofs = node_major[np.asarray(constrained, dtype=np.int64)]
    sort = np.argsort(dofs)
    return dofs[sort], np.asarray(values, dtype=float)[sort]


__all__ = ["constrained_in_node_major", "in_node_major", "row_sum_lumping", "viscous_problem"]
