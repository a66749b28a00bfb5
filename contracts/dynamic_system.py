"""DynamicSystem: the contract for one Problem's assembled dynamics, whoever assembled it.

K, M, C and f in node-major dof order (dof = node·dim + component), scipy CSR, with the
Dirichlet dofs and their values: what the oracle's integrators and eigen solvers run on
and what each framework's adapter returns (``Adapter.assemble_matrices``), so two
frameworks' matrices compare entry by entry and one integrator runs on any of them. The
Kelvin–Voigt damping constants (c, ν_vis) are checked here, once, for every assembler.
Beside ``contracts.problem`` it imports nothing of the project.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

MASSES = ("consistent", "lumped")


def check_mass_kind(kind: str) -> str:
    """``kind`` if it names a mass ("consistent" or "lumped"), else a ValueError naming it."""
    if kind not in MASSES:
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {kind!r}")
    return kind


def damping_constants(damping) -> tuple[float, float] | None:
    """(c, ν_vis) as floats, checked, or None (undamped); a bad pair is named in the error."""
    if damping is None:
        return None
    try:
        c, nu_vis = (float(x) for x in damping)
    except (TypeError, ValueError):
        raise ValueError(f"damping must be (c, nu_vis) or None, got {damping!r}") from None
    if not (math.isfinite(c) and c >= 0):
        raise ValueError(f"damping: the viscous modulus c = {c!r} must be finite and ≥ 0")
    if not -1.0 < nu_vis < 0.5:
        raise ValueError(f"damping: ν_vis = {nu_vis!r} must lie in (−1, 0.5)")
    return c, nu_vis


@dataclass(frozen=True)
class DynamicSystem:
    """One Problem's assembled matrices, unconstrained, node-major, scipy CSR.

    M is the mass the integrators use, of kind ``mass_kind``; a framework's matrices also
    carry the row-sum lumped mass ``M_lumped`` beside a consistent M, so both compare. C is
    None without damping. ``constrained`` (sorted) and ``prescribed`` (their values, same
    length) are the Dirichlet conditions. ``framework`` names who assembled it.
    """

    dim: int
    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix | None
    f: np.ndarray
    constrained: np.ndarray
    prescribed: np.ndarray
    mass_kind: str = "consistent"
    M_lumped: sp.csr_matrix | None = None
    framework: str = "reference"

    @property
    def n_dofs(self) -> int:
        return int(self.K.shape[0])

    @property
    def n_nodes(self) -> int:
        return self.n_dofs // self.dim

    @property
    def free(self) -> np.ndarray:
        return np.setdiff1d(np.arange(self.n_dofs), self.constrained)

    def mass(self, kind: str = "consistent") -> sp.csr_matrix:
        """The mass of ``kind``: M itself, or the lumped mass carried beside a consistent M."""
        check_mass_kind(kind)
        if kind == self.mass_kind:
            return self.M
        if kind == "lumped" and self.M_lumped is not None:
            return self.M_lumped
        raise ValueError(f"{self.framework}: this system holds a {self.mass_kind} mass only, "
                         f"not a {kind} one")

    def with_mass(self, kind: str) -> DynamicSystem:
        """The same system with M the mass of ``kind`` (what the integrators then use)."""
        return self if kind == self.mass_kind else replace(self, M=self.mass(kind), mass_kind=kind)

    def damping_force(self, v: np.ndarray) -> np.ndarray:
        return np.zeros_like(v) if self.C is None else self.C @ v

    def violation(self, u: np.ndarray) -> float:
        """max |Aᵀu − ū| (0 without constraints)."""
        g = u[self.constrained] - self.prescribed
        return float(np.abs(g).max()) if g.size else 0.0


__all__ = ["DynamicSystem", "MASSES", "check_mass_kind", "damping_constants"]
