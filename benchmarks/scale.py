"""Scale benchmark: cantilever3d from 1e4 to 1e6 dofs, FEniCSx on 2 ranks against the oracle.

Each level runs in its own isolated process (``adapters.isolation.run_isolated``, as the
harness runs it): FEniCSx under ``mpirun -n 2`` with CG + GAMG (the mesh built natively
from the case's recipe above NATIVE_MESH_MIN_DOFS dofs), the reference with CG + pyamg
smoothed aggregation, both to the same relative residual ``--rtol``. Printed per level:
dofs, wall time (start-up, imports and JIT included), mesh/assembly/solve times, CG
iterations, peak memory (summed over ranks), strain energy, tip deflection, and the
relative differences between the two codes.

Agreement bound: each code stops at ‖b − Au‖ ≤ rtol‖b‖, so its error e = A⁻¹r has
‖e‖_A ≤ rtol·√κ(A)·‖u*‖_A and its energy ½‖u‖²_A differs from the exact discrete one by
≤ (2η + η²) with η = rtol·√κ. With κ ≲ 1e6 here, η ≲ 1e-5 — in practice CG's error is
far below that worst case; the table shows what is observed.

    .venv/bin/python benchmarks/scale.py                 # 1e4 → 1e6 dofs
    .venv/bin/python benchmarks/scale.py --max-dofs 2e5  # a quick run
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from adapters.isolation import run_isolated  # noqa: E402
from contracts.solution import Solution  # noqa: E402

#: (n0, level) of cantilever3d and its dofs: 3 (5n+1)(n+1)² with n = n0·2^level
LEVELS = ((2, 2), (10, 0), (2, 3), (10, 1), (2, 4), (10, 2))


def cantilever3d_dofs(n0: int, level: int) -> int:
    n = n0 * 2**level
    return 3 * (5 * n + 1) * (n + 1) ** 2


def run_level(n0: int, level: int, rtol: float, timeout: float) -> dict[str, Solution]:
    spec = {"factory": "cases:build", "args": ["cantilever3d", level], "kwargs": {"n0": n0}}
    return {
        "fenicsx": run_isolated("fenicsx", spec, {"solver": "cg+gamg", "rtol": rtol},
                                timeout=timeout, n_ranks=2),
        "reference": run_isolated("reference", spec, {"solver": "cg+pyamg-sa", "rtol": rtol,
                                                      "dirichlet": "elimination"}, timeout=timeout),
    }


def tip_deflection(solution: Solution, n0: int, level: int) -> float:
    """u_z at the tip centre: the grid node (nx, ny/2, nz/2), numbered x fastest."""
    n = n0 * 2**level
    nx, ny, nz = 5 * n, n, n
    node = nx + (nx + 1) * (ny // 2 + (ny + 1) * (nz // 2))
    return float(solution.displacement[node, 2])


def rows_for(n0: int, level: int, solutions: dict[str, Solution]) -> list[dict]:
    rows = []
    for name, s in solutions.items():
        row = {"code": name, "dofs": cantilever3d_dofs(n0, level), "status": s.status}
        if not s.ok:
            row["reason"] = s.reason[-300:]
            rows.append(row)
            continue
        t = s.timings
        row.update(ranks=s.n_ranks, mesh_path=s.extra.get("mesh", "arrays"), wall=t.get("wall"),
                   mesh=t.get("mesh"), assembly=t.get("assembly"), solve=t.get("solve"),
                   iterations=s.solver.iterations, memory_mb=s.peak_memory_mb,
                   energy=s.strain_energy, tip_uz=tip_deflection(s, n0, level))
        rows.append(row)
    fx, ref = solutions["fenicsx"], solutions["reference"]
    if fx.ok and ref.ok:
        scale = np.abs(ref.displacement).max()
        rows[0]["d_u"] = float(np.abs(fx.displacement - ref.displacement).max() / scale)
        rows[0]["d_energy"] = abs(fx.strain_energy / ref.strain_energy - 1.0)
        rows[0]["d_tip"] = abs(rows[0]["tip_uz"] / rows[1]["tip_uz"] - 1.0)
    return rows


def format_row(row: dict) -> str:
    if row["status"] != "ok":
        return f"| {row['code']} | {row['dofs']:,} | {row['status']}: {row.get('reason', '')} |"
    mesh = "–" if row["mesh"] is None else f"{row['mesh']:.1f}"  # the reference has no mesh phase
    cells = [row["code"], f"{row['ranks']} ({row['mesh_path']})", f"{row['dofs']:,}",
             f"{row['wall']:.1f}", mesh, f"{row['assembly']:.1f}", f"{row['solve']:.1f}",
             str(row["iterations"]), f"{row['memory_mb']:.0f}", f"{row['energy']:.10g}",
             f"{row['tip_uz']:.10g}"]
    cells += [f"{row[k]:.1e}" if k in row else "" for k in ("d_u", "d_energy", "d_tip")]
    return "| " + " | ".join(cells) + " |"


HEADER = ("| code | ranks (mesh) | dofs | wall s | mesh s | assembly s | solve s | CG its | "
          "peak MB | strain energy | tip u_z | Δu/max|u| | Δenergy | Δtip |\n"
          "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-dofs", type=float, default=1.1e6, help="largest level to run")
    parser.add_argument("--rtol", type=float, default=1e-8,
                        help="CG relative residual of both codes")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    args = parser.parse_args(argv)
    print(f"cantilever3d, CG to rtol {args.rtol:g}: fenicsx cg+gamg on 2 ranks, reference "
          "cg+pyamg-sa; Δ = |fenicsx − reference| relative to the reference\n")
    print(HEADER, flush=True)
    failed = False
    for n0, level in LEVELS:
        if cantilever3d_dofs(n0, level) > args.max_dofs:
            continue
        for row in rows_for(n0, level, run_level(n0, level, args.rtol, args.timeout)):
            failed |= row["status"] != "ok"
            print(format_row(row), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
