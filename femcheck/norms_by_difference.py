"""Error norms of fields near the oracle's, from the oracle's quadrature and their difference.

Every framework solves the oracle's discrete problem, so its displacement u_a differs from
the oracle's u_o by a small P1 field d = u_a − u_o. Each squared norm (l2, h1 seminorm,
energy) is a quadratic form, so with the oracle's error e_o = u − u_o and e_a = e_o − d:

    ‖e_a‖² = ‖e_o‖² − 2 (e_o, d) + ‖d‖²

(e_o, d) = Σ_i r_i · d_i with the nodal moments r_i = (e_o, φ_i), taken once from the
quadrature of e_o (reference.errors' rule and samples); ‖d‖² is exact for a P1 d from the
element measures and gradients. A framework's norms then cost O(cells) instead of the
degree-6 rule's 64 points per cell in 3D. Equal in exact arithmetic; in floating point the
two differ by round-off relative to the terms summed (about 1e-16·‖e_o‖²), so a result
whose terms cancel by more than ``MAX_CANCELLATION``, or an oracle error at round-off (a
patch test), is left to the quadrature (None).
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.reference import elements
from femcheck.reference.errors import ExactSamples
from femcheck.reference.material import effective_lame

#: the largest (sum of the terms' sizes) / result allowed: beyond it the subtraction would
#: lose more than ~4 of 16 digits (relative error above ~1e-12), and the quadrature is used
MAX_CANCELLATION = 1e4
#: an oracle error below this (relative to the exact solution's norm) is round-off (a patch
#: test): the quadrature's own u − u_h subtraction dominates such a value, so it is left to
#: the quadrature, as before, rather than replaced by another round-off-sized number
RESOLVED_ERROR = 1e-10

NORM_NAMES = ("l2", "h1", "energy")


class DifferenceNorms:
    """The oracle's error moments on one Problem, for the error norms of nearby fields."""

    def __init__(self, problem: Problem, oracle_displacement: np.ndarray,
                 samples: ExactSamples):
        if samples.problem is not problem:
            raise ValueError("DifferenceNorms: the samples belong to another problem")
        mesh, dim = problem.mesh, problem.dim
        self.problem, self.samples = problem, samples
        self.lam, self.mu = effective_lame(problem.material)
        self.oracle = np.asarray(oracle_displacement, dtype=float).reshape(mesh.n_nodes, dim)
        self.squared = dict.fromkeys(NORM_NAMES, 0.0)  # ‖e_o‖² per norm
        moments = {name: np.zeros((mesh.n_nodes, dim)) for name in NORM_NAMES}
        for cells, u_exact, grad_exact, jxw, gradients in samples.batches():
            u_nodes = self.oracle[cells]
            e = u_exact - np.einsum("qi,nid->nqd", samples.barycentric, u_nodes)
            grad_e = grad_exact - np.einsum("nip,qin->npq", u_nodes, gradients)[:, None]
            strain_e = 0.5 * (grad_e + np.swapaxes(grad_e, -1, -2))
            self.squared["l2"] += float(np.sum(jxw * np.sum(e**2, axis=-1)))
            self.squared["h1"] += float(np.sum(jxw * np.sum(grad_e**2, axis=(-1, -2))))
            self.squared["energy"] += samples.factor * float(
                np.sum(jxw * self._density(strain_e)))
            # (e, φ_i ê_k) per element node i and component k: ∫ e_k λ_i, ∫ ∂_l e_k ∂_l λ_i,
            # and the energy's ∫ σ(e)_kl ∂_l λ_i (σ symmetric, ∇λ_i constant per element)
            integrated = np.einsum("nq,nqkl->nkl", jxw, grad_e)
            stress = self._stress(0.5 * (integrated + np.swapaxes(integrated, -1, -2)))
            per_node = {
                "l2": np.einsum("nq,qi,nqk->nik", jxw, samples.barycentric, e),
                "h1": np.einsum("nkl,lin->nik", integrated, gradients),
                "energy": samples.factor * np.einsum("nkl,lin->nik", stress, gradients),
            }
            for name, values in per_node.items():
                for k in range(dim):
                    moments[name][:, k] += np.bincount(cells.ravel(), values[..., k].ravel(),
                                                       minlength=mesh.n_nodes)
        self.moments = moments
        self.exact_squared = samples.exact_norms_squared()
        self.gradients, self.measures = elements.gradients_and_measures(mesh.points, mesh.cells)

    def _stress(self, strain: np.ndarray) -> np.ndarray:
        """σ = λ tr(ε) I + 2μ ε of (…, dim, dim) strains (1D: σ = Eε)."""
        if self.problem.dim == 1:
            return self.problem.material.E * strain
        trace = np.trace(strain, axis1=-2, axis2=-1)
        return self.lam * trace[..., None, None] * np.eye(strain.shape[-1]) + 2.0 * self.mu * strain

    def _density(self, strain: np.ndarray) -> np.ndarray:
        """ε:σ(ε) at points (the integrand of reference.errors' energy norm)."""
        if self.problem.dim == 1:
            return self.problem.material.E * strain[..., 0, 0] ** 2
        trace = np.trace(strain, axis1=-2, axis2=-1)
        return self.lam * trace**2 + 2.0 * self.mu * np.einsum("...pq,...pq->...", strain, strain)

    def difference_squared(self, difference: np.ndarray) -> dict[str, float]:
        """‖d‖² per norm of a P1 field d (n_nodes, dim), exactly (no quadrature needed)."""
        mesh, dim = self.problem.mesh, self.problem.dim
        d = difference[mesh.cells]  # (n, nv, dim)
        # the P1 mass matrix of a simplex: |T| (1 + δ_ij) / ((dim+1)(dim+2))
        mass = (np.sum(d**2, axis=(1, 2)) + np.sum(d.sum(axis=1) ** 2, axis=-1)) \
            / ((dim + 1) * (dim + 2))
        gradient = np.einsum("nip,qin->npq", d, self.gradients)
        strain = 0.5 * (gradient + np.swapaxes(gradient, -1, -2))
        return {"l2": float(self.measures @ mass),
                "h1": float(self.measures @ np.sum(gradient**2, axis=(-1, -2))),
                "energy": self.samples.factor * float(self.measures @ self._density(strain))}

    def oracle_norms(self) -> dict[str, float]:
        """The oracle's own error norms: the same sums, in the same order, as
        ``reference.errors.error_norms`` (so the same numbers, bit for bit), taken from
        the pass that made the moments rather than from a second one."""
        return ({name: float(np.sqrt(value)) for name, value in self.squared.items()}
                | {name: float(np.sqrt(value)) for name, value in self.exact_squared.items()})

    def error_norms(self, displacement: np.ndarray) -> dict[str, float] | None:
        """The l2, h1 and energy errors of ``displacement`` and the exact solution's norms
        (the keys of ``reference.errors.error_norms``), or None when a norm's terms cancel
        too much for the difference form (the caller then integrates by quadrature)."""
        mesh, dim = self.problem.mesh, self.problem.dim
        if any(self.squared[name] <= RESOLVED_ERROR**2 * self.exact_squared[f"{name}_exact"]
               for name in NORM_NAMES):
            return None
        u = np.asarray(displacement, dtype=float).reshape(mesh.n_nodes, dim)
        d = u - self.oracle
        small = self.difference_squared(d)
        norms = {}
        for name in NORM_NAMES:
            cross = float(np.sum(self.moments[name] * d))
            squared = self.squared[name] - 2.0 * cross + small[name]
            terms = self.squared[name] + 2.0 * abs(cross) + small[name]
            if not np.isfinite(squared) or squared <= 0.0 and terms > 0.0 \
                    or terms > MAX_CANCELLATION * squared:
                return None
            norms[name] = float(np.sqrt(max(squared, 0.0)))
        norms |= {name: float(np.sqrt(value)) for name, value in self.exact_squared.items()}
        return norms


__all__ = ["DifferenceNorms", "MAX_CANCELLATION", "RESOLVED_ERROR"]
