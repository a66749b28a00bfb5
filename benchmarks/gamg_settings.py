"""CG + AMG settings for FEniCSx, side by side on one assembled system (under mpirun).

Run (from the repository; each setting is one KSP set-up and solve):

    mpirun -n 2 .venv/bin/python benchmarks/gamg_settings.py --n0 10 --level 2 \\
        gamg threshold-0.05 square-graph-1 boomeramg-0.5

cantilever3d (n0 = 2, level 2: 9,963 dofs; n0 = 10, level 1: 133,623; level 2: 1,013,643)
is built, meshed and assembled once as the adapter does (``FenicsxRun``), then solved
with CG to ``--rtol`` under each named setting in turn (the adapter's GAMG_OPTIONS plus
the setting's PETSc options): iterations, the solve's wall time and its KSP set-up, the
true relative residual and ½uᵀb (identical settings give identical iterates). Counts of
one setting differ between processes (the 2-rank partition), never within one: compare
the rows of one run. Measure with nothing else running.
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI

from femcheck.adapters import get_adapter
from femcheck.adapters.fenicsx import compat
from femcheck.adapters.fenicsx.adapter import FenicsxRun
from femcheck.contracts.problem import build_problem

BOOMERAMG = {"pc_type": "hypre", "pc_hypre_type": "boomeramg",
             "pc_hypre_boomeramg_nodal_coarsen": 6, "pc_hypre_boomeramg_vec_interp_variant": 3,
             "pc_hypre_boomeramg_coarsen_type": "HMIS", "pc_hypre_boomeramg_interp_type": "ext+i",
             "pc_hypre_boomeramg_P_max": 4, "pc_hypre_boomeramg_agg_nl": 1}

#: name -> PETSc options over the adapter's own (under its KSP prefix)
SETTINGS = {
    "gamg": {},
    "threshold-0": {"pc_gamg_threshold": 0.0},
    "threshold-0.01": {"pc_gamg_threshold": 0.01},
    "threshold-0.02": {"pc_gamg_threshold": 0.02},
    "threshold-0.05": {"pc_gamg_threshold": 0.05},
    "threshold-0.08": {"pc_gamg_threshold": 0.08},
    "threshold-0.1": {"pc_gamg_threshold": 0.1},
    "square-graph-1": {"pc_gamg_square_graph": 1},
    "unsmoothed": {"pc_gamg_agg_nsmooths": 0},
    "chebyshev-1": {"mg_levels_ksp_max_it": 1},
    "chebyshev-3": {"mg_levels_ksp_max_it": 3},
    "coarse-2000": {"pc_gamg_coarse_eq_limit": 2000},
    "boomeramg-0.5": {**BOOMERAMG, "pc_hypre_boomeramg_strong_threshold": 0.5},
    "boomeramg-0.7": {**BOOMERAMG, "pc_hypre_boomeramg_strong_threshold": 0.7},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n0", type=int, default=2)
    parser.add_argument("--level", type=int, default=2)
    parser.add_argument("--rtol", type=float, default=1e-8)
    parser.add_argument("settings", nargs="*", default=["gamg", "threshold-0.05", "gamg"],
                        choices=sorted(SETTINGS), metavar="setting")
    arguments = parser.parse_args()
    comm = MPI.COMM_WORLD
    problem = build_problem({"factory": "femcheck.cases:build",
                             "args": ["cantilever3d", arguments.level],
                             "kwargs": {"n0": arguments.n0}, "validated": True})
    options = {"solver": "cg+gamg", "rtol": arguments.rtol}
    run = FenicsxRun(problem, options, comm, get_adapter("fenicsx"))
    run.timed("mesh", run.build_mesh)
    run.timed("assembly", run.assemble)
    say = print if comm.rank == 0 else (lambda *args, **kwargs: None)
    say(f"{problem.n_dofs:,} dofs on {comm.size} rank(s): mesh {run.timings['mesh']:.2f} s, "
        f"assembly {run.timings['assembly']:.2f} s")
    say("| setting | CG its | solve s | KSP set-up s | residual | ½uᵀb |")
    say("|---|---|---|---|---|---|")
    for name in arguments.settings:
        run.options = {**options, "petsc_options": SETTINGS[name]}
        comm.barrier()
        started = time.perf_counter()
        info = run.solve_system()
        seconds = comm.allreduce(time.perf_counter() - started, op=MPI.MAX)
        energy = 0.5 * compat.petsc_vector(run.uh).dot(run.b)
        say(f"| {name} | {info.iterations} | {seconds:.2f} | {run.ksp_setup_seconds:.2f} | "
            f"{info.residual:.2e} | {energy:.12e} |", flush=True)


if __name__ == "__main__":
    main()
