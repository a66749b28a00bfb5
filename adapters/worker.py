"""The isolated child: ``python -m femcheck.adapters.worker <job.json>`` (every MPI rank runs it),
``python -m femcheck.adapters.worker --serve ADAPTER JOBS DONE`` (a warm worker: jobs one JSON
line each from the JOBS FIFO, each answered on DONE; see adapters.worker_pool), or
``python -m femcheck.adapters.worker --describe module:Class [--available]`` (what the harness
needs to know of a user's adapter without importing it itself).

The job names the adapter, the Problem factory ("module:function" + args/kwargs), the
options and the output path, and may name the file of the Problem the harness built
(``"problem_file"``, contracts.problem_file): every rank then maps it instead of
building the Problem again (validating it only when the spec is not marked "validated").
Whatever happens, rank 0 tries to write a Solution: an exception becomes status "failed"
(unavailable framework or missing capability: "skipped") with the reason. Its
``extra["code_manifest"]`` lists the sha256 of every non-installed source file the child
imported, which the result cache re-checks. An exception on another rank aborts the MPI
job, so the parent sees a crash instead of a hang.
Every child ends itself when the process that started it, or the harness, is gone
(``watch_parent``): a killed harness leaves no orphan behind.
"""

from __future__ import annotations

import faulthandler
import json
import os
import sys
import threading
import time
import traceback

from femcheck.contracts.problem import Problem, build_problem
from femcheck.contracts.solution import Solution, failed, save_solution
from femcheck.contracts.sources import imported_sources

from . import get_adapter
from .skips import skip_reason


def run_job(job: dict):
    """The Solution of one job (never raises for adapter failures)."""
    args = job["spec"].get("args", ["?", -1])
    case, level = str(args[0]) if args else "?", int(args[1]) if len(args) > 1 else -1
    try:
        adapter = get_adapter(job["adapter"])
        started = time.perf_counter()
        problem = job_problem(job)
        obtained = {"problem_source": job.get("problem_source",
                                              "file" if job.get("problem_file") else "spec"),
                    "problem_seconds": time.perf_counter() - started}
        skip = skip_reason(adapter, problem)
        if skip is not None:
            return failed(job["adapter"], problem.name, problem.level, skip, status="skipped")
        solution = adapter.solve(problem, job.get("options", {}))
        if not isinstance(solution, Solution):  # it could not even be written: say what it was
            return failed(job["adapter"], case, level, f"{job['adapter']}: solve() returned a "
                          f"{type(solution).__name__}, expected a femcheck Solution")
        solution.extra.update(obtained)  # how this rank got its Problem, and how fast
        return solution
    except Exception as error:
        traceback.print_exc()
        return failed(job["adapter"], case, level, f"{type(error).__name__}: {error}")


def job_problem(job: dict) -> Problem:
    """The job's Problem: mapped from the harness's file when it sent one, else built.

    The harness validated the Problem it wrote; a spec it did not mark "validated" (a case
    file, a user's factory) is validated again here, as a rebuild from it would be.
    """
    if not job.get("problem_file"):
        return build_problem(job["spec"])
    from femcheck.contracts.problem_file import load_problem

    try:
        problem = load_problem(job["problem_file"])
    except Exception as error:  # e.g. a class of the user's script, which a child cannot
        # import by that name: the spec still names the factory, as before the file
        job["problem_source"] = f"spec (the harness's file: {type(error).__name__}: {error})"
        return build_problem(job["spec"])
    if job["spec"].get("validated") is not True:
        from femcheck.contracts.validation import validate

        validate(problem)
    return problem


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


HARNESS_PID = "FEMCHECK_HARNESS_PID"  # set by adapters.isolation.worker_environment
ORPHAN_EXIT_CODE = 70
WATCH_SECONDS = 0.5


def watch_parent() -> None:
    """End this process (os._exit) as soon as its parent or the harness is gone.

    The parent (the harness, or mpirun for a rank) may die by SIGKILL, which no cleanup
    of its own survives; polling from a daemon thread needs nothing from it.
    """
    parent = os.getppid()
    harness = int(os.environ.get(HARNESS_PID, "0") or 0)

    def gone(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False

    def watch() -> None:
        while True:
            time.sleep(WATCH_SECONDS)
            if os.getppid() != parent or (harness > 0 and gone(harness)):
                os._exit(ORPHAN_EXIT_CODE)

    threading.Thread(target=watch, name="femcheck-watch-parent", daemon=True).start()


def serve(adapter: str, jobs_path: str, done_path: str, mpi: bool) -> int:
    """Solve job after job (one JSON line each on ``jobs_path``) until the line "" or EOF.

    Rank 0 reads the jobs and sends them to the other ranks; after each, it writes the
    Solution to the job's "out" and the line ``{"id": ...}`` on ``done_path``. The framework
    is imported once, before the first job. Between jobs the working directory, the environment and
    numpy's floating-point error handling are put back as they were, so that no solve sees
    what an earlier one changed; the code manifest keeps each file's hash from when it was
    first seen (the code that ran), so a file edited since is a cache miss.
    """
    import numpy as np

    comm = None
    if mpi:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    rank = comm.rank if comm is not None else 0
    try:
        get_adapter(adapter).available()  # the framework's import, paid once
    except Exception:
        traceback.print_exc()  # the jobs will say what is wrong
    state = (os.getcwd(), dict(os.environ), np.geterr())
    manifest: dict[str, str] = {}
    seen: set[str] = set()  # modules whose files are in the manifest already
    jobs = open(jobs_path, "rb") if rank == 0 else None
    done = open(done_path, "wb") if rank == 0 else None
    if done is not None:  # ready: the framework is imported (the pool times start-up by it)
        done.write((json.dumps({"ready": time.time()}) + "\n").encode())
        done.flush()
    while True:
        job = None
        if rank == 0:
            line = jobs.readline().strip()
            job = json.loads(line) if line else None
        if comm is not None:
            job = _share(comm, job)
        if job is None:
            return 0
        solution = run_job(job)
        if rank == 0:
            try:
                for path, sha in imported_sources(seen).items():
                    manifest.setdefault(path, sha)
                solution.extra["code_manifest"] = dict(sorted(manifest.items()))
            except Exception:
                traceback.print_exc()
            save_solution(job["out"], solution)
            done.write((json.dumps({"id": job["id"]}) + "\n").encode())
            done.flush()
        _restore(*state)
        if comm is not None and comm.size > 1 and solution.status == "failed":
            comm.Abort(1)  # as in main(): a rank may be stuck; the pool restarts the worker


JOB_TAG = 17
IDLE_POLL_SECONDS = 0.005


def _share(comm, job: dict | None) -> dict | None:
    """Rank 0's job on every rank. Not a bcast: Open MPI's waiting ranks would spin at
    full speed between jobs; here they sleep in between, answering within milliseconds."""
    if comm.rank == 0:
        for rank in range(1, comm.size):
            comm.send(job, dest=rank, tag=JOB_TAG)
        return job
    request = comm.irecv(source=0, tag=JOB_TAG)
    while True:
        arrived, job = request.test()
        if arrived:
            return job
        time.sleep(IDLE_POLL_SECONDS)


def _restore(cwd: str, environ: dict, errors: dict) -> None:
    import numpy as np

    os.chdir(cwd)
    if dict(os.environ) != environ:
        os.environ.clear()
        os.environ.update(environ)
    np.seterr(**errors)


def main(argv: list[str]) -> int:
    watch_parent()
    if argv[0] == "--describe":
        describe(argv[1], call_available="--available" in argv[2:])
        return 0
    if argv[0] == "--serve":
        return serve(argv[1], argv[2], argv[3], mpi="--mpi" in argv[4:])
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
    # a segfault in a framework leaves a Python traceback on stderr: the crashing thread's
    # only, so that the watch_parent thread does not push it out of the reported tail
    faulthandler.enable(all_threads=False)
    sys.exit(main(sys.argv[1:]))
