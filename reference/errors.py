"""Error norms of a P1 displacement against a Problem's exact solution, by quadrature.

    l2     = ‖u − u_h‖_L2       = sqrt(∫ |u − u_h|² dx)
    h1     = |u − u_h|_H1       = sqrt(∫ |∇u − ∇u_h|² dx)        (seminorm)
    energy = ‖u − u_h‖_E        = sqrt(∫ ε(e):σ(e) c dx),  σ(e) = λ tr ε(e) I + 2μ ε(e)
with e = u − u_h, the effective (plane-stress aware) λ, μ, and c the cross-section factor
(h in 2D, A in 1D where ε:σ = Eε²). The l2 and h1 norms are geometric (no c), so the
energy norm squared of u equals uᵀKu for a P1 u. "l2_exact", "h1_exact", "energy_exact"
are the same norms of the exact u, for relative errors. The default rule (degree 6,
collapsed Gauss-Jacobi) integrates the quartic |e|² of a quadratic u exactly and leaves
quadrature errors of O(h^7) per element for smooth u, far below the P1 error.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.reference import elements
from femcheck.reference.material import cross_section, effective_lame
from femcheck.reference.quadrature import simplex_rule

CHUNK = 20_000  # elements per quadrature batch: bounds memory on large meshes


def _energy_density(strain: np.ndarray, problem: Problem) -> np.ndarray:
    """ε:σ at points, strain (…, dim, dim) symmetric."""
    if problem.dim == 1:
        return problem.material.E * strain[..., 0, 0] ** 2
    lam, mu = effective_lame(problem.material)
    trace = np.trace(strain, axis1=-2, axis2=-1)
    return lam * trace**2 + 2.0 * mu * np.einsum("...pq,...pq->...", strain, strain)


class ExactSamples:
    """The exact solution at one Problem's quadrature points, kept for every field judged.

    The exact field and its gradient at the quadrature points, the points' weights, the
    P1 gradients and the exact solution's norms depend only on the Problem; evaluating
    them (sines and their derivatives for a manufactured solution) costs more than the
    error of one field. Computed at the first ``error_norms(..., samples=...)`` and reused
    for every other adapter's field on the same mesh, when they fit in ``KEEP_BYTES``
    (else each call evaluates them again, batch by batch).
    """

    #: the most memory the kept samples may take (a 1e6-dof 3D mesh would need several GB)
    KEEP_BYTES = 512 * 2**20

    def __init__(self, problem: Problem, degree: int = 6):
        if problem.exact is None:
            raise ValueError(f"problem {problem.name!r} has no exact solution")
        self.problem, self.degree = problem, degree
        self.barycentric, self.weights = simplex_rule(problem.dim, degree)
        self.factor = cross_section(problem.material, problem.dim)
        dim, n_q = problem.dim, len(self.weights)
        per_cell = 8 * n_q * (dim + dim * dim + 1) + 8 * (dim + 1) * dim
        self.keep = per_cell * problem.mesh.n_cells <= self.KEEP_BYTES
        self._batches: list[tuple] | None = None
        self._exact_norms: dict[str, float] | None = None

    def batches(self):
        """(cells, u_exact, grad_exact, jxw, P1 gradients) per batch of ``CHUNK`` elements."""
        if self._batches is not None:
            yield from self._batches
            return
        kept, exact_totals = [], dict.fromkeys(["l2_exact", "h1_exact", "energy_exact"], 0.0)
        mesh, dim = self.problem.mesh, self.problem.dim
        for start in range(0, mesh.n_cells, CHUNK):  # batches of 20k elements, vectorised inside
            cells = mesh.cells[start:start + CHUNK]
            vertices = mesh.points[cells]  # (n, nv, dim)
            x = np.einsum("qi,nid->nqd", self.barycentric, vertices).reshape(-1, dim)
            u_exact = self.problem.exact.displacement(x).reshape(len(cells), -1, dim)
            grad_exact = self.problem.exact.gradient(x).reshape(len(cells), -1, dim, dim)
            jxw = elements.measures(mesh.points, cells)[:, None] * self.weights[None, :]  # (n, q)
            gradients = elements.gradients(mesh.points, cells)
            strain_exact = 0.5 * (grad_exact + np.swapaxes(grad_exact, -1, -2))
            exact_totals["l2_exact"] += float(np.sum(jxw * np.sum(u_exact**2, axis=-1)))
            exact_totals["h1_exact"] += float(np.sum(jxw * np.sum(grad_exact**2, axis=(-1, -2))))
            exact_totals["energy_exact"] += self.factor * float(
                np.sum(jxw * _energy_density(strain_exact, self.problem)))
            batch = (cells, u_exact, grad_exact, jxw, gradients)
            if self.keep:
                kept.append(batch)
            yield batch
        self._exact_norms = exact_totals
        if self.keep:
            self._batches = kept

    def exact_norms_squared(self) -> dict[str, float]:
        """The squared l2, h1 and energy norms of the exact solution (after ``batches``)."""
        if self._exact_norms is None:
            for _ in self.batches():
                pass
        return dict(self._exact_norms)


def error_norms(problem: Problem, displacement: np.ndarray, degree: int = 6,
                samples: ExactSamples | None = None) -> dict[str, float]:
    """l2, h1 (seminorm) and energy errors of the P1 field, and the exact solution's norms.

    displacement: (n_nodes, dim) nodal values in the Problem's node order (or flat).
    ``samples``: the Problem's ``ExactSamples``, shared by every field judged on it.
    """
    if samples is None:
        samples = ExactSamples(problem, degree)
    elif samples.problem is not problem or samples.degree != degree:
        raise ValueError("error_norms: the samples belong to another problem or degree")
    mesh = problem.mesh
    dim = mesh.dim
    u_nodes = np.asarray(displacement, dtype=float).reshape(mesh.n_nodes, dim)
    totals = dict.fromkeys(["l2", "h1", "energy"], 0.0)
    for cells, u_exact, grad_exact, jxw, gradients in samples.batches():
        u_h = np.einsum("qi,nid->nqd", samples.barycentric, u_nodes[cells])
        grad_h = np.einsum("nip,qin->npq", u_nodes[cells], gradients)  # gradients (dim, nv, n)
        e, grad_e = u_exact - u_h, grad_exact - grad_h[:, None]
        strain_e = 0.5 * (grad_e + np.swapaxes(grad_e, -1, -2))
        totals["l2"] += float(np.sum(jxw * np.sum(e**2, axis=-1)))
        totals["h1"] += float(np.sum(jxw * np.sum(grad_e**2, axis=(-1, -2))))
        totals["energy"] += samples.factor * float(np.sum(jxw * _energy_density(strain_e,
                                                                                 problem)))
    totals |= samples.exact_norms_squared()
    return {name: float(np.sqrt(value)) for name, value in totals.items()}
