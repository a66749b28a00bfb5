"""The isolated child: ``python -m adapters.worker <job.json>`` (every MPI rank runs it).

The job names the adapter, the Problem factory ("module:function" + args/kwargs), the
options and the output path. Whatever happens, rank 0 tries to write a Solution: an
exception becomes status "failed" (unavailable framework or missing capability:
"skipped") with the reason. An exception on another rank aborts the MPI job, so the parent
sees a crash instead of a hang.
"""

from __future__ import annotations

import faulthandler
import json
import sys
import traceback

from femcheck.problem import build_problem
from femcheck.solution import Solution, failed, save_solution

from . import get_adapter


def run_job(job: dict):
    """The Solution of one job (never raises for adapter failures)."""
    args = job["spec"].get("args", ["?", -1])
    case, level = str(args[0]) if args else "?", int(args[1]) if len(args) > 1 else -1
    try:
        adapter = get_adapter(job["adapter"])
        ok, reason = adapter.available()
        if not ok:
            return failed(job["adapter"], case, level, reason, status="skipped")
        problem = build_problem(job["spec"])
        ok, reason = adapter.can_solve(problem)
        if not ok:
            return failed(adapter.name, problem.name, problem.level, reason, status="skipped")
        solution = adapter.solve(problem, job.get("options", {}))
        if not isinstance(solution, Solution):  # it could not even be written: say what it was
            return failed(job["adapter"], case, level, f"{job['adapter']}: solve() returned a "
                          f"{type(solution).__name__}, expected a femcheck Solution")
        return solution
    except Exception as error:
        traceback.print_exc()
        return failed(job["adapter"], case, level, f"{type(error).__name__}: {error}")


def main(argv: list[str]) -> int:
    job = json.loads(open(argv[0]).read())
    mpi = job.get("mpi", False)
    comm = None
    if mpi:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    rank = comm.rank if comm is not None else 0
    solution = run_job(job)
    if rank == 0:
        save_solution(job["out"], solution)
    if comm is not None and comm.size > 1 and solution.status == "failed":
        comm.Abort(1)  # the other ranks may be waiting in a collective call for ever
    return 0


if __name__ == "__main__":
    faulthandler.enable()  # a segfault in a framework leaves a Python traceback on stderr
    sys.exit(main(sys.argv[1:]))
