"""Volumetric locking of P1 triangles as ν → 0.5 in plane strain.

P1 displacements cannot represent enough divergence-free fields: as λ/μ grows, the
discrete solution is pushed towards the few (on a one-diagonal mesh: hardly any) nearly
incompressible P1 fields and comes out far too small. The study measures the computed
displacement as a fraction of the exact one on two problems, at two mesh levels, on the
one-diagonal ("right") and the criss-cross ("crossed") meshes:

- the Timoshenko cantilever (cases "cantilever", plane="strain"; its exact solution
  switches to plane strain with it): the tip deflection over the exact one;
- ``stream_problem``: a divergence-free field u = curl ψ, ψ = x²(1−x)²y²(1−y)², on the
  unit square with u = 0 on the boundary. With div u = 0 the body force f = −μΔu does not
  depend on λ, so the exact solution is the same for every ν: only the discretisation
  locks. Reported: u_x at (1/2, 1/4) over its exact value, and the L2 relative error.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from femcheck.contracts.problem import BodyForce, Dirichlet, ExactSolution, Material, Probe, Problem

POISSON_RATIOS = (0.3, 0.4, 0.45, 0.49, 0.499, 0.4999)
STREAM_PROBE = (0.5, 0.25)


def _bubble(t: np.ndarray, order: int) -> np.ndarray:
    """The order-th derivative of p(t) = t²(1−t)² = t² − 2t³ + t⁴."""
    return [t**2 - 2 * t**3 + t**4, 2 * t - 6 * t**2 + 4 * t**3, 2 - 12 * t + 12 * t**2,
            -12 + 24 * t][order]


def stream_displacement(x: np.ndarray) -> np.ndarray:
    """u = (∂ψ/∂y, −∂ψ/∂x) for ψ = p(x)p(y): divergence-free, zero on the boundary."""
    X, Y = x[:, 0], x[:, 1]
    return np.stack([_bubble(X, 0) * _bubble(Y, 1), -_bubble(X, 1) * _bubble(Y, 0)], axis=1)


def stream_gradient(x: np.ndarray) -> np.ndarray:
    """∂u_i/∂x_j (n, 2, 2) of ``stream_displacement``."""
    X, Y = x[:, 0], x[:, 1]
    p = [_bubble(X, k) for k in range(3)]
    q = [_bubble(Y, k) for k in range(3)]
    return np.stack([np.stack([p[1] * q[1], p[0] * q[2]], axis=1),
                     np.stack([-p[2] * q[0], -p[1] * q[1]], axis=1)], axis=1)


def stream_body_force(x: np.ndarray, mu: float) -> np.ndarray:
    """f = −div σ(u) = −μΔu (div u = 0, so λ drops out)."""
    X, Y = x[:, 0], x[:, 1]
    p = [_bubble(X, k) for k in range(4)]
    q = [_bubble(Y, k) for k in range(4)]
    laplacian = np.stack([p[2] * q[1] + p[0] * q[3], -(p[3] * q[0] + p[1] * q[2])], axis=1)
    return -mu * laplacian


def stream_problem(n: int, nu: float, E: float = 1.0, diagonal: str = "right") -> Problem:
    """The divergence-free problem on n × n cells (n a multiple of 4: the probe is a node)."""
    from femcheck.cases.elasticity import lame
    from femcheck.cases.meshes import node_at, rectangle, with_groups

    if n % 4:
        raise ValueError(f"stream_problem: n = {n} must be a multiple of 4 "
                         f"(a node at {STREAM_PROBE})")
    mesh = with_groups(rectangle(n, n, diagonal=diagonal), boundary="boundary")
    _, mu = lame(E, nu, "strain")
    return Problem(
        name="stream", level=0, mesh=mesh, material=Material(E=E, nu=nu, plane="strain"),
        dirichlet=(Dirichlet("boundary", (0, 1)),),
        body_forces=(BodyForce(stream_body_force(mesh.points, mu)),),
        exact=ExactSolution(stream_displacement, stream_gradient),
        probes={"ux": Probe(node_at(mesh.points, STREAM_PROBE), 0)},
        description=f"divergence-free u = curl ψ on {n}×{n} cells ({diagonal}), "
                    f"plane strain ν={nu}")


def displacement_fraction(problem: Problem, probe: str) -> dict[str, float]:
    """The oracle's probe value over the exact one, and the L2 relative error."""
    from femcheck import reference

    solution = reference.solve(problem)
    node, component = problem.probes[probe].node, problem.probes[probe].component
    exact = problem.exact.displacement(problem.mesh.points[[node]])[0, component]
    norms = reference.error_norms(problem, solution.displacement)
    return {"fraction": float(solution.displacement[node, component] / exact),
            "l2_rel_error": norms["l2"] / norms["l2_exact"]}


def locking_study(nus=POISSON_RATIOS, cantilever_levels=(1, 2), stream_sizes=(8, 16),
                  diagonals=("right", "crossed")) -> pd.DataFrame:
    """One row per problem × mesh × ν: the displacement fraction and the L2 error."""
    from femcheck import cases

    rows = []
    for diagonal in diagonals:
        for level in cantilever_levels:
            for nu in nus:
                problem = cases.build("cantilever", level, plane="strain", nu=nu, diagonal=diagonal)
                rows.append({"problem": "cantilever tip u_y", "diagonal": diagonal,
                             "n_cells": problem.mesh.n_cells, "nu": nu,
                             **displacement_fraction(problem, "tip_uy")})
        for n in stream_sizes:
            for nu in nus:
                problem = stream_problem(n, nu, diagonal=diagonal)
                rows.append({"problem": "stream u_x(1/2,1/4)", "diagonal": diagonal,
                             "n_cells": problem.mesh.n_cells, "nu": nu,
                             **displacement_fraction(problem, "ux")})
    return pd.DataFrame(rows)

