"""Where the isolated solves of a run go, and how many run side by side.

Every backend has ``solve(adapter, spec, options, timeout, n_ranks) -> Solution`` with
``adapters.isolation.run_isolated``'s contract (never raises for the adapter's failures)
and ``close()``, which ends whatever it started, running solves included:

- ``warm`` (default): ``adapters.worker_pool.WorkerPool``, long-lived workers per
  adapter and rank count;
- ``fresh``: the same pool with a new process per solve (the cold path, for comparison);
- a Dask cluster (``scheduler="local"`` for a LocalCluster here, or the address of a
  running scheduler, ``tcp://host:8786``): each task is one ``run_isolated`` on a Dask
  worker (under mpirun there for MPI runs) and returns the Solution file's bytes.

``RunSlots`` counts the runs in flight against ``--jobs``: an MPI run holds as many
slots as it has ranks (at most all of them).
"""

from __future__ import annotations

import contextlib
import io
import os
import threading

from femcheck.contracts.solution import Solution, failed
from femcheck.usage import UsageError

WORKER_MODES = ("warm", "fresh")

SCHEDULER_CONNECT_SECONDS = 10.0

# How long past a task's own timeout the harness waits for a Dask task's answer: the task
# kills its child at the timeout and needs a moment to send the file back.
DASK_ANSWER_GRACE_SECONDS = 30.0


def default_jobs() -> int:
    """The number of cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


class RunSlots:
    """``n`` slots; ``held(k)`` waits until k of them are free and holds them."""

    def __init__(self, n: int):
        if n < 1:
            raise ValueError(f"the number of jobs must be at least 1, got {n}")
        self.n, self.free = n, n
        self._changed = threading.Condition()

    @contextlib.contextmanager
    def held(self, k: int):
        k = max(1, min(k, self.n))  # a run with more ranks than jobs runs alone
        with self._changed:
            self._changed.wait_for(lambda: self.free >= k)
            self.free -= k
        try:
            yield
        finally:
            with self._changed:
                self.free += k
                self._changed.notify_all()


class DaskBackend:
    """Each solve one Dask task: ``adapters.isolation.solution_file_isolated`` on a worker.

    A worker needs what a femcheck child needs: this repository importable (at the same
    path, for case files and for cached results to be reusable), the frameworks it is
    asked to run, and mpirun for MPI runs.
    """

    def __init__(self, scheduler: str, jobs: int):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler == "local":
            self.cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout=SCHEDULER_CONNECT_SECONDS)
            except (OSError, ValueError, TypeError) as error:
                raise UsageError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there "
                                 f"({type(error).__name__}: {error})") from None
        self._futures: set = set()
        self._lock = threading.Lock()

    @property
    def n_threads(self) -> int:
        """The task slots of the cluster's workers, as they are now."""
        return max(1, sum(self.client.nthreads().values()))

    def task_resources(self, n_ranks: int) -> dict | None:
        """What a task asks of its worker. When the workers advertise a ``cores`` resource
        (``dask worker --resources cores=C``), every task asks for as many cores as it has
        ranks, so that Dask starts an MPI run only where that many cores are free and never
        beside more tasks than the worker has cores. Without it (or when no worker offers
        that many), nothing: the harness's ``--jobs`` count is then the only bound, exact
        on one machine."""
        offered = [info.get("resources", {}).get("cores", 0)
                   for info in self.client.scheduler_info().get("workers", {}).values()]
        n_cores = max(1, n_ranks)
        if not any(cores >= n_cores for cores in offered):
            return None
        return {"cores": n_cores}

    def solve(self, adapter: str, spec: dict, options: dict | None = None,
              timeout: float = 600.0, n_ranks: int = 1, problem=None) -> Solution:
        """``problem`` is not sent: a task may run on another machine, which builds it
        from the spec (the Dask worker's child, as a fresh process would)."""
        from femcheck.adapters.isolation import solution_file_isolated
        from femcheck.contracts.solution import load_solution

        args = list(spec.get("args", [])) if isinstance(spec, dict) else []
        case = str(args[0]) if args else "?"
        level = int(args[1]) if len(args) > 1 and isinstance(args[1], int) else -1
        try:
            future = self.client.submit(solution_file_isolated, adapter, spec, options or {},
                                        timeout, n_ranks, pure=False,
                                        resources=self.task_resources(n_ranks))
            with self._lock:
                self._futures.add(future)
            try:
                data = future.result(timeout=timeout + DASK_ANSWER_GRACE_SECONDS)
            finally:
                with self._lock:
                    self._futures.discard(future)
            return load_solution(io.BytesIO(data))
        except Exception as error:  # a lost worker, a cancelled task, an unreadable file
            return failed(adapter, case, level,
                          f"Dask task failed: {type(error).__name__}: {error}")

    def close(self, wait: bool = True) -> None:
        """Cancel what is still queued or running, then end the client (and LocalCluster);
        ``wait`` is the pool's (the cluster is always ended before returning)."""
        with self._lock:
            pending = list(self._futures)
        with contextlib.suppress(Exception):
            self.client.cancel(pending, force=True)
        with contextlib.suppress(Exception):
            self.client.close()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()


def open_backend(workers: str = "warm", scheduler: str | None = None, jobs: int = 1):
    """The backend of a run: a Dask cluster when ``scheduler`` is given, else a pool."""
    if scheduler:
        return DaskBackend(scheduler, jobs)
    if workers not in WORKER_MODES:
        raise ValueError(f"workers must be one of {', '.join(WORKER_MODES)}, got {workers!r}")
    from femcheck.adapters.worker_pool import WorkerPool

    return WorkerPool(reuse=workers == "warm")


__all__ = ["DaskBackend", "RunSlots", "WORKER_MODES", "default_jobs", "open_backend"]
