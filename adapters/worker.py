"""The isolated child: ``python -m adapters.worker <job.json>`` (every MPI rank runs it),
or ``python -m adapters.worker --describe module:Class [--available]`` (what the harness
needs to know of a user's adapter without importing it itself).

The job names the adapter, the Problem factory ("module:function" + args/kwargs), the
options and the output path. Whatever happens, rank 0 tries to write a Solution: an
exception becomes status "failed" (unavailable framework or missing capability:
"skipped") with the reason. Its ``extra["code_manifest"]`` lists the sha256 of every
non-installed source file the child imported, which the result cache re-checks. An
exception on another rank aborts the MPI job, so the parent sees a crash instead of a hang.
"""

from __future__ import annotations

import faulthandler
import json
import sys
import traceback

from contracts.problem import build_problem
from contracts.solution import Solution, failed, save_solution
from contracts.sources import imported_sources

from . import get_adapter
from .skips import skip_reason


def run_job(job: dict):
    """The Solution of one job (never raises for adapter failures)."""
    args = job["spec"].get("args", ["?", -1])
    case, level = str(args[0]) if args else "?", int(args[1]) if len(args) > 1 else -1
    try:
        adapter = get_adapter(job["adapter"])
        problem = build_problem(job["spec"])
        skip = skip_reason(adapter, problem)
        if skip is not None:
            return failed(job["adapter"], problem.name, problem.level, skip, status="skipped")
        solution = adapter.solve(problem, job.get("options", {}))
        if not isinstance(solution, Solution):  # it could not even be written: say what it was
            return failed(job["adapter"], case, level, f"{job['adapter']}: solve() returned a "
                          f"{type(solution).__name__}, expected a femcheck Solution")
        return solution
    except Exception as error:
        traceback.print_exc()
        return failed(job["adapter"], case, level, f"{type(error).__name__}: {error}")


def describe(name: str, call_available: bool) -> None:
    """Print what the harness needs to know of adapter ``name``, as JSON lines.

    First the import (its class's name, capabilities and whether it has its own
    can_solve), then, when asked, available()'s answer: a parent whose timeout strikes
    inside available() still knows that the import worked.
    """
    from .base import Adapter

    try:
        adapter = get_adapter(name)
    except (Exception, SystemExit) as error:  # user code: a SyntaxError or sys.exit() too
        _say({"imported": False, "error": f"{type(error).__name__}: {error}"})
        return
    module = sys.modules[type(adapter).__module__]
    _say({"imported": True, "name": str(adapter.name or name),
          "capabilities": sorted(adapter.capabilities),
          "own_can_solve": type(adapter).can_solve is not Adapter.can_solve,
          "framework_versions": dict(adapter.framework_versions()),  # part of the cache key
          "module_file": str(getattr(module, "__file__", None) or "")})
    if call_available:
        try:
            ok, why = adapter.available()
            _say({"available": [bool(ok), str(why)]})
        except (Exception, SystemExit) as error:
            _say({"available_error": f"{type(error).__name__}: {error}"})


DESCRIBE_MARK = "femcheck-describe:"  # user code may print to stdout too


def _say(record: dict) -> None:
    print(DESCRIBE_MARK + json.dumps(record), flush=True)


def main(argv: list[str]) -> int:
    if argv[0] == "--describe":
        describe(argv[1], call_available="--available" in argv[2:])
        return 0
    job = json.loads(open(argv[0]).read())
    mpi = job.get("mpi", False)
    comm = None
    if mpi:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    rank = comm.rank if comm is not None else 0
    solution = run_job(job)
    if rank == 0:
        # after solving, so every module the solve imported lazily is listed (femcheck.cache)
        try:
            solution.extra["code_manifest"] = imported_sources()
        except Exception:  # no manifest: the result is used but never cached
            traceback.print_exc()
        save_solution(job["out"], solution)
    if comm is not None and comm.size > 1 and solution.status == "failed":
        comm.Abort(1)  # the other ranks may be waiting in a collective call for ever
    return 0


if __name__ == "__main__":
    faulthandler.enable()  # a segfault in a framework leaves a Python traceback on stderr
    sys.exit(main(sys.argv[1:]))
