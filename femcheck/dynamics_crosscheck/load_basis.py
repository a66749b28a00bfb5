"""A load field of x and t handed to every framework: the same P1 nodal fields at each step,
integrated by the framework's own load assembly.

A framework's load vector is linear in the nodal fields of its tractions and body forces,
but its only entry point is ``assemble_matrices(problem)``: assembling it at each of the
n steps would cost n assemblies. The fields at all step times t_k are stacked as the
columns of G (one row per nodal value of every load record), and G = U Σ Vᵀ (its SVD,
truncated at the round-off of G); each column of U is a Problem whose loads that
framework assembles (R ≤ min(rows, steps) assemblies, one for a load f(x)·s(t)), and
    f(t_k) = Σ_r σ_r V[k, r] f_r + (the point loads),
which is that framework's own integral of the fields at t_k to round-off. The Dirichlet
values at t_k (and their velocity and acceleration, for explicit Euler's constraint) are
the Problem's, in the node-major dofs every framework shares.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from femcheck.contracts.problem import BodyForce, Problem, Traction, nodal_field
from femcheck.contracts.validation import constrained_dofs


def load_fields(problem: Problem) -> np.ndarray:
    """The nodal values of every traction and body force, stacked in one vector."""
    n, dim = problem.mesh.n_nodes, problem.dim
    return np.concatenate([nodal_field(record.values, n, dim).ravel()
                           for record in (*problem.tractions, *problem.body_forces)]
                          or [np.zeros(0)])


def with_load_fields(problem: Problem, fields: np.ndarray) -> Problem:
    """The Problem whose tractions and body forces hold ``fields`` (``load_fields``' layout),
    without its point loads."""
    n, dim = problem.mesh.n_nodes, problem.dim
    parts = iter(fields.reshape(-1, n, dim))
    return replace(problem,
                   tractions=tuple(Traction(t.boundary, next(parts)) for t in problem.tractions),
                   body_forces=tuple(BodyForce(next(parts)) for _ in problem.body_forces),
                   point_loads=())


def point_load_vector(problem: Problem) -> np.ndarray:
    """The point loads as a node-major vector (given as nodal forces: the same for all)."""
    force = np.zeros((problem.mesh.n_nodes, problem.dim))
    for load in problem.point_loads:
        force[load.node] += np.asarray(load.force, dtype=float)
    return force.ravel()


class LoadsInTime:
    """A Problem's loads and Dirichlet values at the step times t_k = k·dt, k = 0..n_steps,
    sampled once from ``loads_at``, in a basis any framework can assemble (module docstring).
    """

    def __init__(self, loads_at: Callable[[float], Problem], dt: float, n_steps: int,
                 rates_at: Callable[[float, int], Problem] | None = None):
        self.dt, self.n_steps = dt, n_steps
        problems = [loads_at(k * dt) for k in range(n_steps + 1)]
        self.problem = problems[0]
        G = np.column_stack([load_fields(p) for p in problems])
        #: the step whose load fields are largest (where the matrix comparison looks at f)
        self.peak_step = int(np.argmax(np.abs(G).max(axis=0, initial=0.0)))
        self.point_loads = np.column_stack([point_load_vector(p) for p in problems])
        # a traction's field is zero off its group: the SVD of the rows that are not
        used = np.flatnonzero(np.abs(G).max(axis=1, initial=0.0) > 0)
        U, sigma, Vt = np.linalg.svd(G[used], full_matrices=False)
        kept = sigma > sigma[:1].max(initial=0.0) * max(G.shape) * np.finfo(float).eps
        self.basis = np.zeros((G.shape[0], int(kept.sum())))  # (rows, R): the fields assembled
        self.basis[used] = U[:, kept]
        self.coefficients = (sigma[kept, None] * Vt[kept]).T  # (n_steps + 1, R)
        dofs = [constrained_dofs(p) for p in problems]
        self.constrained = dofs[0][0]
        if any(not np.array_equal(d, self.constrained) for d, _ in dofs):
            raise ValueError("the constrained dofs change with time: only the Dirichlet "
                             "values may")
        self.prescribed_values = np.array([values for _, values in dofs])
        self.prescribed_rates_values = None if rates_at is None else [
            np.array([constrained_dofs(rates_at(k * dt, order))[1] for k in range(n_steps + 1)])
            for order in (1, 2)]

    @property
    def rank(self) -> int:
        return self.basis.shape[1]

    def step(self, t: float) -> int:
        """The k of t = k·dt (the integrators only ask at the step times)."""
        k = int(round(t / self.dt))
        if not 0 <= k <= self.n_steps or abs(t - k * self.dt) > 1e-9 * self.dt:
            raise ValueError(f"t = {t!r} is not a step time k·{self.dt:g}, k = 0..{self.n_steps}")
        return k

    def framework_load(self, assemble_load: Callable[[Problem], np.ndarray]
                       ) -> Callable[[float], np.ndarray]:
        """f(t_k) from one framework's load assembly (Problem → its node-major f)."""
        assembled = (np.column_stack([assemble_load(with_load_fields(self.problem, field))
                                      for field in self.basis.T])
                     if self.rank else np.zeros((self.point_loads.shape[0], 0)))

        def load(t: float) -> np.ndarray:
            k = self.step(t)
            return assembled @ self.coefficients[k] + self.point_loads[:, k]

        return load

    def prescribed(self, t: float) -> np.ndarray:
        return self.prescribed_values[self.step(t)]

    def prescribed_rates(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(ū'(t_k), ū''(t_k)); only with ``rates_at``."""
        k = self.step(t)
        velocity, acceleration = self.prescribed_rates_values
        return velocity[k], acceleration[k]
