"""From a framework's dof numbering to the Problem's node-major order (dof = node·dim + component).

Every adapter that hands out its own matrices (``Adapter.assemble_matrices``) renumbers them
with these, so the matrices of two frameworks compare entry by entry; also the row-sum
lumped mass and the Problem whose stiffness is the Kelvin–Voigt damping C. The adapters
whose framework hands over K, M and f in its own dofs (ngsolve, felupe, nutils, mfem,
getfem, kratos, sfepy) get their ``assemble_matrices`` from ``FrameworkMatrices``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.dynamic_system import DynamicSystem, damping_constants
from femcheck.contracts.problem import Problem

from .assembled_system import LinearSystem, linear_system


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


class OwnMatrices(NamedTuple):
    """A framework's K, consistent mass M = ∫ρh u·v (None when not asked for) and load f, in
    its own dofs; ``dof_of_node[i, c]`` is the framework dof of node i, component c."""

    K: sp.spmatrix
    M: sp.spmatrix | None
    f: np.ndarray
    dof_of_node: np.ndarray


def own_linear_system(problem: Problem, own: OwnMatrices) -> LinearSystem:
    """The LinearSystem of a framework's own K and f (its M is not used)."""
    return linear_system(problem, own.K, own.f, own.dof_of_node)


class FrameworkMatrices:
    """``assemble_matrices`` for an adapter with ``own_matrices(problem, with_mass)``: its
    framework's K, M and f renumbered node-major, C its K of (c, ν_vis), the Dirichlet dofs
    the Problem's. (Put it before ``Adapter`` among the bases.)"""

    name: str

    def own_matrices(self, problem: Problem, with_mass: bool) -> OwnMatrices:
        raise NotImplementedError

    def assemble_matrices(self, problem: Problem, damping=None) -> DynamicSystem:
        damping = damping_constants(damping)
        own = self.own_matrices(problem, with_mass=True)
        order = own.dof_of_node.ravel()  # node-major dof k is the framework's dof order[k]
        C = (None if damping is None else
             in_node_major(self.own_matrices(viscous_problem(problem, damping), False).K, order))
        system = own_linear_system(problem, own)
        dofs, values = constrained_in_node_major(system.constrained,
                                                 system.prescribed[system.constrained], order)
        M = in_node_major(own.M, order)
        return DynamicSystem(framework=self.name, dim=problem.dim, K=in_node_major(own.K, order),
                             M=M, M_lumped=row_sum_lumping(M), C=C, f=np.asarray(own.f)[order],
                             constrained=dofs, prescribed=values)


__all__ = ["FrameworkMatrices", "OwnMatrices", "constrained_in_node_major", "in_node_major",
           "own_linear_system", "row_sum_lumping", "viscous_problem"]
