"""The oracle's CG + pyamg solve phase under alternative pyamg settings, side by side.

Run (from the repository):
    .venv/bin/python benchmarks/amg_settings.py [--n0 10] [--level 1] [--variants a,b] [--repeats 1]

One process builds cantilever3d once (default n0 = 10, level 1: 133,623 dofs; level 2:
1,013,643), assembles the eliminated system CG solves (``reference.solve.static_system``),
then solves it with each variant of ``VARIANTS`` in turn (``repeats`` rounds, interleaved),
to rtol 1e-8 as ``femcheck bench --scale`` does. "current" is the oracle's own
``amg_hierarchy`` and ``v_cycle`` ("current-pyamg-cycle": pyamg's own cycle,
``aspreconditioner``, on that hierarchy); "block-gs" is pyamg's block Gauss-Seidel on the
BSR levels (the oracle's smoother before RELAXATION_3D); a variant with a relaxation
relaxes every level on CSR; the others use pyamg's cycle.
Printed per variant (medians): the BSR conversion, the hierarchy's setup (with the CSR
levels and smoothers), the CG iterations' time, their sum (the oracle's solve phase less
its residual check) and its CPU time (less disturbed by other processes on a shared
machine than wall time), the iterations, the levels and the operator complexity, and the
true relative residual. Measure with nothing else running.
"""

from __future__ import annotations

import argparse
import inspect
import statistics
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from femcheck import cases  # noqa: E402
from femcheck.contracts.rigid_modes import rigid_body_modes  # noqa: E402
from femcheck.reference.linear_solvers import (  # noqa: E402
    AMG_SETTINGS_3D,
    amg_hierarchy,
    relative_residual,
    v_cycle,
)
from femcheck.reference.solve import static_system  # noqa: E402

RTOL = 1e-8
_JACOBI = ("jacobi", {"omega": 4.0 / 3.0})
_FILTERED = ("jacobi", {"omega": 4.0 / 3.0, "filter_entries": True, "weighting": "local"})
_POINT_GS = ("gauss_seidel", {"sweep": "symmetric"})


class Variant(NamedTuple):
    """How to build and apply one hierarchy. relaxation: None for pyamg's own smoothers on
    the levels as built; else (pre, post) smoothers on every level converted to CSR."""

    matrix_format: str
    settings: dict
    accelerator: str = "scipy-cg"
    relaxation: tuple | None = None
    single_precision: bool = False
    oracle_cycle: bool = False  # reference.linear_solvers.v_cycle, not aspreconditioner


#: name -> Variant (the earlier ones as tuples: matrix format, smoothed_aggregation_solver
#: keywords, accelerator; they use pyamg's block Gauss-Seidel unless they say otherwise)
VARIANTS = {
    "current": Variant("oracle", {}, oracle_cycle=True),
    "current-pyamg-cycle": Variant("oracle", {}),
    "block-gs": Variant("bsr", dict(AMG_SETTINGS_3D)),
    "csr-point-gs": Variant("bsr", dict(AMG_SETTINGS_3D), "scipy-cg", (_POINT_GS, _POINT_GS)),
    "csr-gs-forward-backward": Variant("bsr", dict(AMG_SETTINGS_3D), "scipy-cg",
                                       (("gauss_seidel", {"sweep": "forward"}),
                                        ("gauss_seidel", {"sweep": "backward"}))),
    "csr-jacobi-2": Variant("bsr", dict(AMG_SETTINGS_3D), "scipy-cg",
                            (("jacobi", {"omega": 4.0 / 3.0, "iterations": 2}),) * 2),
    "csr-chebyshev": Variant("bsr", dict(AMG_SETTINGS_3D), "scipy-cg",
                             (("chebyshev", {}),) * 2),
    "csr-sor-1.2": Variant("bsr", dict(AMG_SETTINGS_3D), "scipy-cg",
                           (("sor", {"omega": 1.2, "sweep": "symmetric"}),) * 2),
    "csr-point-gs-local-P": Variant("bsr", {**AMG_SETTINGS_3D, "smooth": (
        "jacobi", {"omega": 4.0 / 3.0, "weighting": "local"})}, "scipy-cg",
        (_POINT_GS, _POINT_GS)),
    "csr-point-gs-float32": Variant("bsr", dict(AMG_SETTINGS_3D), "scipy-cg",
                                    (_POINT_GS, _POINT_GS), True),
    "csr": ("csr", dict(AMG_SETTINGS_3D), "scipy-cg"),
    "pyamg-cg": ("bsr", dict(AMG_SETTINGS_3D), "pyamg-cg"),
    "theta0.05": ("bsr", {**AMG_SETTINGS_3D, "strength": ("symmetric", {"theta": 0.05})},
                  "scipy-cg"),
    "theta0.03": ("bsr", {**AMG_SETTINGS_3D, "strength": ("symmetric", {"theta": 0.03})},
                  "scipy-cg"),
    "theta0.04": ("bsr", {**AMG_SETTINGS_3D, "strength": ("symmetric", {"theta": 0.04})},
                  "scipy-cg"),
    "theta0.05-mc1000": ("bsr", {**AMG_SETTINGS_3D, "max_coarse": 1000,
                                 "strength": ("symmetric", {"theta": 0.05})}, "scipy-cg"),
    "theta0.08": ("bsr", {**AMG_SETTINGS_3D, "strength": ("symmetric", {"theta": 0.08})},
                  "scipy-cg"),
    "theta0.05-csr": ("csr", {**AMG_SETTINGS_3D, "strength": ("symmetric", {"theta": 0.05})},
                      "scipy-cg"),
    "max_coarse1000": ("bsr", {**AMG_SETTINGS_3D, "max_coarse": 1000}, "scipy-cg"),
    "filtered-P": ("bsr", {**AMG_SETTINGS_3D, "smooth": _FILTERED}, "scipy-cg"),
    "jacobi-P-1": ("bsr", {**AMG_SETTINGS_3D, "smooth": ("jacobi", {"omega": 4.0 / 3.0,
                                                                     "degree": 1})}, "scipy-cg"),
    "no-P-smooth": ("bsr", {**AMG_SETTINGS_3D, "smooth": None}, "scipy-cg"),
    "jacobi-relax": ("bsr", {**AMG_SETTINGS_3D,
                             "presmoother": ("block_jacobi", {"omega": 0.5, "iterations": 2}),
                             "postsmoother": ("block_jacobi", {"omega": 0.5, "iterations": 2})},
                     "scipy-cg"),
    "sgs-2": ("bsr", {**AMG_SETTINGS_3D,
                      "presmoother": ("block_gauss_seidel", {"sweep": "symmetric",
                                                             "iterations": 2}),
                      "postsmoother": ("block_gauss_seidel", {"sweep": "symmetric",
                                                              "iterations": 2})}, "scipy-cg"),
    "gs-forward-backward": ("bsr", {**AMG_SETTINGS_3D,
                                    "presmoother": ("block_gauss_seidel", {"sweep": "forward"}),
                                    "postsmoother": ("block_gauss_seidel", {"sweep": "backward"})},
                            "scipy-cg"),
    "pyamg-defaults": ("bsr", {}, "scipy-cg"),
}
VARIANTS = {name: Variant(*variant) for name, variant in VARIANTS.items()}


def build_hierarchy(A: sp.csr_matrix, B: np.ndarray, variant: Variant):
    """The variant's hierarchy of A (after any conversion: see solve_with)."""
    import pyamg
    from pyamg.relaxation.smoothing import change_smoothers

    if variant.matrix_format == "oracle":
        return amg_hierarchy(A, B, blocksize=3)
    hierarchy = pyamg.smoothed_aggregation_solver(A, B=B, symmetry="hermitian",
                                                  **variant.settings)
    if variant.relaxation is not None:
        for level in hierarchy.levels:
            level.A = level.A.tocsr()
        change_smoothers(hierarchy, *variant.relaxation)
    return hierarchy


def single_precision_preconditioner(hierarchy, n: int, scale: float) -> spla.LinearOperator:
    """One float32 V-cycle of the hierarchy of A/scale, applied to a float64 residual:
    ≈ A⁻¹r in float64."""
    vcycle = hierarchy.aspreconditioner(cycle="V")
    return spla.LinearOperator((n, n), dtype=np.float64, matvec=lambda r: vcycle.matvec(
        r.astype(np.float32)).astype(np.float64) / scale)


def solve_with(A: sp.csr_matrix, b: np.ndarray, B: np.ndarray, variant: str) -> dict:
    """One solve with ``variant``: its phases' times, iterations and hierarchy."""
    chosen = VARIANTS[variant]
    start, start_cpu = time.perf_counter(), time.process_time()
    M, near_null = A, B
    if chosen.single_precision:  # scaled to unit diagonal mean: float32's range is 1e±38
        scale = float(A.diagonal().mean())
        M, near_null = (A * (1.0 / scale)).astype(np.float32), B.astype(np.float32)
    if chosen.matrix_format == "bsr":
        M = sp.bsr_matrix(M, blocksize=(3, 3))
    converted = time.perf_counter()
    hierarchy = build_hierarchy(M, near_null, chosen)
    built = time.perf_counter()
    preconditioner = (v_cycle(hierarchy) if chosen.oracle_cycle
                      else hierarchy.aspreconditioner(cycle="V"))
    if chosen.single_precision:
        preconditioner = single_precision_preconditioner(hierarchy, A.shape[0], scale)
    iterations = 0

    def count(_):
        nonlocal iterations
        iterations += 1

    if chosen.accelerator == "pyamg-cg":
        residuals: list[float] = []
        x = hierarchy.solve(b, tol=RTOL, accel="cg", maxiter=2000, residuals=residuals)
        iterations = len(residuals) - 1
    else:
        tolerance = "rtol" if "rtol" in inspect.signature(spla.cg).parameters else "tol"
        x, _ = spla.cg(A, b, M=preconditioner, maxiter=2000,
                       callback=count, atol=0.0, **{tolerance: RTOL})
    solved, solved_cpu = time.perf_counter(), time.process_time()
    return {"convert s": converted - start, "setup s": built - converted,
            "cg s": solved - built, "total s": solved - start,
            "total cpu s": solved_cpu - start_cpu, "its": iterations,
            "levels": len(hierarchy.levels),
            "op. complexity": hierarchy.operator_complexity(),
            "residual": relative_residual(A, x, b)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n0", type=int, default=10, help="cantilever3d's n0 parameter")
    parser.add_argument("--level", type=int, default=1)
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help=f"comma-separated, of: {', '.join(VARIANTS)}")
    parser.add_argument("--repeats", type=int, default=1, help="interleaved rounds")
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    unknown = [name for name in variants if name not in VARIANTS]
    if unknown:
        parser.error(f"unknown variant {unknown[0]!r}; valid: {', '.join(VARIANTS)}")

    problem = cases.build("cantilever3d", args.level, n0=args.n0)
    system = static_system(problem, "elimination")
    A, b = sp.csr_matrix(system.A), system.b
    B = rigid_body_modes(problem.mesh.points)
    print(f"cantilever3d n0={args.n0} level {args.level}: {problem.n_dofs:,} dofs, "
          f"CG to rtol {RTOL:g}", flush=True)
    runs: dict[str, list[dict]] = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name in variants:
            runs[name].append(solve_with(A, b, B, name))
            print(f"  {name}: {runs[name][-1]}", file=sys.stderr, flush=True)
    columns = list(next(iter(runs.values()))[0])
    print("| variant | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for name, results in runs.items():
        medians = [statistics.median(result[column] for result in results) for column in columns]
        print(f"| {name} | " + " | ".join(f"{value:.3g}" for value in medians) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
