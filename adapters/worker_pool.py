"""Warm isolated workers: one long-lived child per adapter and rank count, many solves each.

A fresh process per solve pays the interpreter, the framework's import and its JIT caches
every time (most of a small run's wall time). A ``WarmWorker`` is the child of
``adapters.isolation`` kept alive: ``python -m femcheck.adapters.worker --serve`` (under ``mpirun
-n N`` for N ranks) reads one job per line from a FIFO, solves it, writes the Solution
file and answers on a second FIFO. Every guarantee of ``run_isolated`` stays:

- a crash, a signal, a hang past the timeout (its process group killed) or a failed
  solve retires that worker only; the run's Solution says why, the next solve of that
  adapter starts a fresh worker;
- the worker ends with the harness: ``WorkerPool.close`` kills every process group
  (Ctrl-C, SIGTERM), and a worker whose harness died by SIGKILL ends itself
  (``adapters.worker.watch_parent``);
- nothing leaks between solves: the worker restores its working directory, environment
  and numpy error state after each job, and a worker whose imported sources changed on
  disk is retired, so no result comes from code that is no longer there.

A run's ``timings["wall"]`` is measured here, from handing the job over to its answer,
and includes the worker's start-up when the job had to start one, or the rest of it when
the worker (started ahead by ``WorkerPool.prepare``) was not ready yet.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from femcheck.contracts.solution import Solution, failed, load_solution

from .isolation import (
    REPO_ROOT,
    child_command,
    describe_exit,
    kill_group,
    problem_file_for_child,
    stderr_tail,
)

POLL_SECONDS = 0.05  # how often a waiting harness looks whether its worker is still alive
QUIT_GRACE_SECONDS = 5.0  # for an idle worker to exit on the end-of-jobs line (≤ 1.1 s measured)


class WorkerGone(Exception):
    """The worker cannot take a job (it died, or the pool is closed)."""


class WarmWorker:
    """One long-lived child solving jobs of one adapter on ``n_ranks`` ranks, in turn."""

    def __init__(self, adapter: str, n_ranks: int = 1):
        self.adapter, self.n_ranks = adapter, n_ranks
        self.folder = Path(tempfile.mkdtemp(prefix="femcheck-worker-"))
        jobs, done = self.folder / "jobs", self.folder / "done"
        os.mkfifo(jobs)
        os.mkfifo(done)
        # read-write ends: opening never blocks, and the harness never reads a false EOF;
        # a dead worker is seen by polling the process instead
        self._jobs = os.open(jobs, os.O_RDWR)
        self._done = os.open(done, os.O_RDWR | os.O_NONBLOCK)
        self._answer = b""
        self.jobs_done = 0
        self.manifest: dict[str, str] = {}
        self.stderr_path = self.folder / "stderr.txt"
        arguments = ["--serve", adapter, str(jobs), str(done)] + (["--mpi"] if n_ranks > 1 else [])
        command, env = child_command(arguments, n_ranks)
        self.spawned, self.startup_seconds = time.time(), None  # wall clock: the child's too
        self.ready_at: float | None = None  # perf_counter when the framework was imported
        with open(self.folder / "stdout.txt", "wb") as stdout, \
                open(self.stderr_path, "wb") as stderr:
            self.process = subprocess.Popen(command, cwd=REPO_ROOT, env=env, stdout=stdout,
                                            stderr=stderr, start_new_session=True)

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def solve(self, spec: dict, options: dict, timeout: float, case: str, level: int,
              started: float | None = None, problem=None) -> Solution:
        """The Solution of one job; never raises for the adapter's failures.

        ``started`` (perf_counter) is when the harness began on this run (before starting
        this worker, if it had to): the wall time and the timeout count from there.
        ``problem``: the Problem built from ``spec``, handed over as a file in the
        worker's folder (removed once answered) instead of the worker building it again.
        """
        started = time.perf_counter() if started is None else started
        self.jobs_done += 1
        out = self.folder / f"solution-{self.jobs_done}.npz"
        problem_path = self.folder / f"problem-{self.jobs_done}.bin"
        offset = self.stderr_path.stat().st_size
        job = {"id": self.jobs_done, "adapter": self.adapter, "spec": spec, "options": options,
               "out": str(out), "mpi": self.n_ranks > 1,
               "problem_file": problem_file_for_child(problem, problem_path)}
        try:
            os.write(self._jobs, (json.dumps(job) + "\n").encode())
            answered = self._wait_answer(started, timeout)
        except BaseException:  # Ctrl-C or SIGTERM of the harness: the worker goes with it
            self.close()
            raise
        finally:
            problem_path.unlink(missing_ok=True)
        wall = time.perf_counter() - started
        if answered is None:
            kill_group(self.process)  # before reading its stderr: nothing more comes
            starting = "" if self.ready_at is not None else " (the worker had not started yet)"
            solution = failed(self.adapter, case, level, f"timed out after {timeout:g} s{starting}"
                              + stderr_tail(self.stderr_path, offset), status="timeout")
            self.close()
        elif answered is False or not out.exists():
            returncode = self.process.poll()
            what = "answered" if returncode is None else describe_exit(returncode)
            solution = failed(self.adapter, case, level, f"worker {what} without a result"
                              + stderr_tail(self.stderr_path, offset))
            self.close()
        else:
            try:
                solution = load_solution(out)
            except Exception as error:  # an object array, say: not read back (no pickles)
                solution = failed(self.adapter, case, level,
                                  f"{self.adapter} returned a result that cannot be read back: "
                                  f"{type(error).__name__}: {error}")
            out.unlink(missing_ok=True)
            self.manifest = solution.extra.get("code_manifest") or self.manifest
        # which job of its worker this was, and (first job) how long the worker took to start
        solution.extra["worker_job"] = self.jobs_done
        if self.jobs_done == 1 and self.startup_seconds is not None:
            solution.extra["worker_startup"] = self.startup_seconds
        solution.timings["wall"] = wall
        solution.n_ranks = self.n_ranks if solution.n_ranks == 1 else solution.n_ranks
        return solution

    def _wait_answer(self, started: float, timeout: float) -> bool | None:
        """True when the job was answered, False when the worker died, None at the deadline.

        The worker's first line says when it was ready (its framework imported): kept as
        ``startup_seconds``, from spawning it. The timeout is the solve's: it counts from
        when both the job and the worker were there, and the start-up has a bound of its
        own, the same timeout from ``started``.
        """
        def deadline() -> float:
            return (started if self.ready_at is None else max(started, self.ready_at)) + timeout

        while True:
            while b"\n" in self._answer:
                line, _, self._answer = self._answer.partition(b"\n")
                message = json.loads(line)
                if "ready" in message:
                    self.startup_seconds = message["ready"] - self.spawned
                    self.ready_at = time.perf_counter() - max(0.0, time.time() - message["ready"])
                    continue
                return message.get("id") == self.jobs_done
            remaining = deadline() - time.perf_counter()
            if remaining <= 0:
                return None
            readable, _, _ = select.select([self._done], [], [], min(remaining, POLL_SECONDS))
            if readable:
                try:
                    self._answer += os.read(self._done, 4096)
                except BlockingIOError:
                    pass
            elif not self.alive:
                return False

    def close(self) -> None:
        """Kill the worker's process group (mpirun and its ranks) and remove its folder."""
        self._reap(gracefully=False)

    def quit(self) -> None:
        """End an idle worker without waiting: the end-of-jobs line, which it answers by
        exiting (mpirun with its ranks: 0.25 s, or 1.1 s after a 1e6-dof job, freeing its
        memory), then a thread of its own reaps it (killing its group if it has not
        exited within QUIT_GRACE_SECONDS) and removes its folder."""
        try:
            os.write(self._jobs, b"\n")
        except OSError:  # gone already: nothing to wait for
            self.close()
            return
        threading.Thread(target=self._reap, args=(True,), name="femcheck-worker-reaper").start()

    def _reap(self, gracefully: bool) -> None:
        if gracefully:
            try:
                self.process.wait(timeout=QUIT_GRACE_SECONDS)
            except subprocess.TimeoutExpired:
                pass
        kill_group(self.process)  # returns at once when the group has exited
        for descriptor in (self._jobs, self._done):
            try:
                os.close(descriptor)
            except OSError:
                pass
        self._jobs = self._done = -1
        shutil.rmtree(self.folder, ignore_errors=True)


class WorkerPool:
    """Warm workers, reused per (adapter, ranks); ``solve`` has ``run_isolated``'s contract.

    Thread-safe: runs solved side by side each take an idle worker or start one. A worker
    is kept for the next job only when it answered and its solve did not fail (a failed
    solve may leave a framework in any state) and its imported sources are unchanged.
    With ``reuse=False`` every solve gets a fresh worker (the cold path, for comparison).
    """

    def __init__(self, reuse: bool = True) -> None:
        self.reuse = reuse  # False: a fresh process per solve (the cold path, for comparison)
        self._idle: dict[tuple[str, int], list[WarmWorker]] = {}
        self._busy: set[WarmWorker] = set()
        self._lock = threading.Lock()
        self.closed = False

    def solve(self, adapter: str, spec: dict, options: dict | None = None,
              timeout: float = 600.0, n_ranks: int = 1, problem=None) -> Solution:
        """The Solution of ``adapter`` on ``spec``'s Problem (``problem``, when the harness
        built it: handed over as a file), from a warm worker."""
        args = list(spec.get("args", [])) if isinstance(spec, dict) else []
        case = str(args[0]) if args else "?"
        level = int(args[1]) if len(args) > 1 and isinstance(args[1], int) else -1
        started = time.perf_counter()
        try:
            worker = self._take(adapter, n_ranks)
        except WorkerGone as error:
            return failed(adapter, case, level, f"isolation error: {error}")
        except Exception as error:  # no FIFO, no mpirun ...
            return failed(adapter, case, level,
                          f"isolation error: {type(error).__name__}: {error}")
        try:
            solution = worker.solve(spec, options or {}, timeout, case, level, started, problem)
        finally:
            with self._lock:
                self._busy.discard(worker)
        self._give_back(worker, solution)
        return solution

    def prepare(self, adapter: str, n_ranks: int = 1) -> None:
        """Start a worker for ``adapter`` in the background unless one is there already:
        it imports its framework while the runs before it are solved."""
        key = (adapter, n_ranks)
        with self._lock:
            if (not self.reuse or self.closed or self._idle.get(key)
                    or any((w.adapter, w.n_ranks) == key for w in self._busy)):
                return
        try:
            worker = WarmWorker(adapter, n_ranks)
        except Exception:  # no FIFO, no mpirun ...: the solve itself will say why
            return
        with self._lock:
            if not self.closed:
                self._idle.setdefault(key, []).append(worker)
                return
        worker.close()

    def _take(self, adapter: str, n_ranks: int) -> WarmWorker:
        with self._lock:
            if self.closed:
                raise WorkerGone("the worker pool is closed (the run was interrupted)")
            idle = self._idle.get((adapter, n_ranks), [])
            while idle:
                worker = idle.pop()
                if worker.alive:
                    self._busy.add(worker)
                    return worker
                worker.close()
        worker = WarmWorker(adapter, n_ranks)
        with self._lock:
            if self.closed:
                worker.close()
                raise WorkerGone("the worker pool is closed (the run was interrupted)")
            self._busy.add(worker)
        return worker

    def _give_back(self, worker: WarmWorker, solution: Solution) -> None:
        from femcheck.contracts.sources import file_sha256

        keep = (self.reuse and worker.alive and solution.status in ("ok", "skipped")
                and all(file_sha256(path) == sha for path, sha in worker.manifest.items()))
        with self._lock:
            if keep and not self.closed:
                self._idle.setdefault((worker.adapter, worker.n_ranks), []).append(worker)
                return
        worker.close()

    def close(self, wait: bool = True) -> None:
        """End every worker at once, busy ones included (their waiting runs see them die:
        Ctrl-C, SIGTERM); with ``wait=False`` (the end of a finished run) the idle ones
        are told that no job follows and exit while the caller goes on to its report."""
        with self._lock:
            self.closed = True
            idle = [w for group in self._idle.values() for w in group]
            busy = list(self._busy)
            self._idle.clear()
        for worker in busy:  # first: a run waiting on one sees it die at once
            worker.close()
        for worker in idle:
            if wait:
                worker.close()
            else:
                worker.quit()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["WarmWorker", "WorkerPool", "WorkerGone"]
