"""Each framework's own global matrices K, M, C and load f, in the Problem's dof order.

``assemble_matrices(adapter_name, problem, damping)`` returns a ``Matrices``: the stiffness
K, the consistent mass M, the lumped mass (row sums of the consistent P1 mass, which for P1
simplices is the slides' third/fourth of each element's mass per node), the Kelvin–Voigt
damping C (the elasticity form with the viscous constants (c, ν_vis) in place of (E, ν)),
the applied load f and the Dirichlet dofs with their values. Every matrix is scipy CSR in
node-major dof order (dof = node·dim + component), whatever the framework numbers
internally, so the matrices of two frameworks compare entry by entry and one integrator can
run on any of them.

Frameworks: "reference" (the oracle's assembly), "skfem" (scikit-fem BilinearForms) and
"fenicsx" (UFL forms assembled by dolfinx, serial, in ``adapters.fenicsx.matrices``). Each
framework is imported only when asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
import scipy.sparse as sp

from contracts.problem import Problem


@dataclass(frozen=True)
class Matrices:
    """One framework's assembled matrices of one Problem (node-major dofs, scipy CSR).

    C is None without damping. ``constrained_dofs`` (sorted) and ``prescribed`` (their
    values, same length) are the Dirichlet conditions; the matrices are unconstrained.
    """

    framework: str
    dim: int
    K: sp.csr_matrix
    M: sp.csr_matrix
    M_lumped: sp.csr_matrix
    C: sp.csr_matrix | None
    f: np.ndarray
    constrained_dofs: np.ndarray
    prescribed: np.ndarray

    @property
    def n_dofs(self) -> int:
        return int(self.K.shape[0])

    @property
    def free_dofs(self) -> np.ndarray:
        return np.setdiff1d(np.arange(self.n_dofs), self.constrained_dofs)

    def mass(self, kind: str = "consistent") -> sp.csr_matrix:
        """M ("consistent") or M_lumped ("lumped")."""
        if kind not in ("consistent", "lumped"):
            raise ValueError(f"mass must be 'consistent' or 'lumped', got {kind!r}")
        return self.M if kind == "consistent" else self.M_lumped


def damping_constants(damping) -> tuple[float, float] | None:
    """(c, ν_vis) as floats, checked, or None; a bad pair is named in the error."""
    if damping is None:
        return None
    try:
        c, nu_vis = (float(x) for x in damping)
    except (TypeError, ValueError):
        raise ValueError(f"damping must be (c, nu_vis) or None, got {damping!r}") from None
    if not (np.isfinite(c) and c >= 0):
        raise ValueError(f"damping: the viscous modulus c = {c!r} must be finite and ≥ 0")
    if not -1.0 < nu_vis < 0.5:
        raise ValueError(f"damping: ν_vis = {nu_vis!r} must lie in (−1, 0.5)")
    return c, nu_vis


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


def reference_matrices(problem: Problem, damping: tuple[float, float] | None) -> Matrices:
    """The oracle's own assembly (reference.assembly), its lumped mass the slides' d+1 split."""
    import reference
    from reference.constraints import constrained_dofs
    from reference.dynamics import damping_matrix

    dofs, values = constrained_dofs(problem)
    return Matrices(
        framework="reference", dim=problem.dim, K=reference.stiffness_matrix(problem),
        M=reference.mass_matrix(problem), M_lumped=reference.mass_matrix(problem, lumped=True),
        C=None if damping is None else damping_matrix(problem, *damping),
        f=reference.external_force(problem), constrained_dofs=dofs, prescribed=values)


def skfem_matrices(problem: Problem, damping: tuple[float, float] | None) -> Matrices:
    """scikit-fem: the adapter's K and f, its mass BilinearForm, C as K of (c, ν_vis)."""
    from . import skfem_adapter

    mesh = skfem_adapter.skfem_mesh(problem)
    system = skfem_adapter.assemble(problem, mesh=mesh)
    M = skfem_adapter.mass_matrix(problem, mesh=mesh)
    order = system.dof_of_node.ravel()  # node-major dof k is skfem dof order[k]
    C = (None if damping is None
         else in_node_major(skfem_adapter.assemble(viscous_problem(problem, damping), mesh=mesh).K,
                            order))
    dofs, values = constrained_in_node_major(system.constrained,
                                             system.prescribed[system.constrained], order)
    M = in_node_major(M, order)
    return Matrices(framework="skfem", dim=problem.dim, K=in_node_major(system.K, order), M=M,
                    M_lumped=row_sum_lumping(M), C=C, f=system.f[order],
                    constrained_dofs=dofs, prescribed=values)


def fenicsx_matrices(problem: Problem, damping: tuple[float, float] | None) -> Matrices:
    from .fenicsx.matrices import assemble_matrices as assemble_fenicsx

    return assemble_fenicsx(problem, damping)


MATRIX_ASSEMBLERS: dict[str, Callable[[Problem, tuple[float, float] | None], Matrices]] = {
    "reference": reference_matrices,
    "skfem": skfem_matrices,
    "fenicsx": fenicsx_matrices,
}


def assemble_matrices(adapter_name: str, problem: Problem, damping=None) -> Matrices:
    """K, M (consistent and lumped), C (if ``damping`` = (c, ν_vis)) and f of ``problem``,
    assembled by the framework ``adapter_name``, in the Problem's node-major dof order."""
    if adapter_name not in MATRIX_ASSEMBLERS:
        raise KeyError(f"no matrix assembly for adapter {adapter_name!r}; valid: "
                       f"{', '.join(MATRIX_ASSEMBLERS)}")
    if problem.dim not in (2, 3):
        raise ValueError(f"{problem.name}: matrices are assembled in 2D and 3D only, "
                         f"got dim {problem.dim}")
    return MATRIX_ASSEMBLERS[adapter_name](problem, damping_constants(damping))


__all__ = ["MATRIX_ASSEMBLERS", "Matrices", "assemble_matrices", "damping_constants",
           "in_node_major", "row_sum_lumping", "viscous_problem"]
