"""Warm isolated workers: many solves per process with every guarantee of a fresh one.

The same Problem solved first and after others is bit-identical (no state leaks between
solves); a crash, a hang or a failure retires only that adapter's worker; a worker whose
harness is killed ends itself; and the run slots count an MPI run's ranks.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from femcheck.adapters.isolation import run_isolated
from femcheck.adapters.reference_adapter import ReferenceAdapter
from femcheck.adapters.worker_pool import WorkerPool
from femcheck.backends import RunSlots

HERE = "tests.test_worker_pool"
ISOLATION = "tests.test_adapters_isolation"
REPO = Path(__file__).resolve().parent.parent
PLATE = {"factory": "tests.adapter_problems:build", "args": ["plate", 0],
         "kwargs": {"plane": "strain"}}
BOX = {"factory": "tests.adapter_problems:build", "args": ["box", 0],
       "kwargs": {"n": 3, "prescribed_shift": 0.02, "permute": 5}}
CANTILEVER = {"factory": "femcheck.cases:build", "args": ["cantilever", 1], "kwargs": {}}


def worker_pids(pool: WorkerPool) -> dict[str, list[int]]:
    """The process ids of the pool's idle workers, per adapter."""
    return {adapter: [worker.process.pid for worker in workers]
            for (adapter, _), workers in pool._idle.items()}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return not Path(f"/proc/{pid}/stat").read_text().split(") ")[1].startswith("Z")


def _available(name: str) -> bool:
    from femcheck.adapters import get_adapter

    return get_adapter(name).available()[0]


# every framework but dolfinx (marked apart below, with its own options), each where it is
# installed: a framework that keeps state between solves in one process shows up here
SERIAL_ADAPTERS = [pytest.param(name, marks=pytest.mark.skipif(
    name not in ("reference", "skfem") and not _available(name), reason=f"{name} not installed"))
    for name in ("reference", "skfem", "ngsolve", "felupe", "nutils", "mfem", "getfem", "kratos")]


@pytest.mark.parametrize("adapter", SERIAL_ADAPTERS)
def test_the_same_problem_first_and_after_others_is_bit_identical(adapter):
    with WorkerPool() as pool:
        pool.prepare(adapter)  # started ahead, as the runner does on a cache miss
        [pid] = worker_pids(pool)[adapter]
        first = pool.solve(adapter, PLATE, {"solver": "direct"}, timeout=120)
        # not CG on the slender cantilever: Kratos' CG + Jacobi there takes 447 to 941
        # iterations from one process to the next with 2 OpenMP threads (converged or not;
        # with OMP_NUM_THREADS=1 always 980, not converged), warm or cold alike
        others = [pool.solve(adapter, spec, options, timeout=120)
                  for spec, options in [(BOX, {"solver": "direct"}),
                                        (CANTILEVER, {"solver": "direct"}),
                                        (PLATE, {"solver": "iterative"})]]
        again = pool.solve(adapter, PLATE, {"solver": "direct"}, timeout=120)
        assert worker_pids(pool)[adapter] == [pid], [(s.status, s.reason) for s in others]
    assert all(s.status == "ok" for s in [first, *others, again]), [s.reason for s in others]
    assert [s.extra["worker_job"] for s in [first, *others, again]] == [1, 2, 3, 4, 5]
    assert first.extra["worker_startup"] > 0 and "worker_startup" not in again.extra
    cold = run_isolated(adapter, PLATE, {"solver": "direct"}, timeout=120)
    for solution in (again, cold):
        assert np.array_equal(solution.displacement, first.displacement)
        assert np.array_equal(solution.reactions, first.reactions)
        assert solution.strain_energy == first.strain_energy
    assert not _alive(pid)  # closing the pool ended the worker


@pytest.mark.fenicsx
def test_fenicsx_warm_first_and_after_others_is_bit_identical():
    with WorkerPool() as pool:
        first = pool.solve("fenicsx", BOX, {"solver": "direct"}, timeout=120)
        pool.solve("fenicsx", PLATE, {"solver": "cg+gamg", "rtol": 1e-8}, timeout=120)
        pool.solve("fenicsx", CANTILEVER, {"solver": "direct"}, timeout=120)
        again = pool.solve("fenicsx", BOX, {"solver": "direct"}, timeout=120)
        assert len(worker_pids(pool)["fenicsx"]) == 1
    assert first.status == again.status == "ok", (first.reason, again.reason)
    assert np.array_equal(again.displacement, first.displacement)
    assert again.strain_energy == first.strain_energy


class StateRecordingAdapter(ReferenceAdapter):
    """Records the process state it finds, then changes it (a careless adapter)."""

    name = "state-recording"

    def solve(self, problem, options):
        solution = super().solve(problem, options)
        solution.extra["seen"] = [os.getcwd(), os.environ.get("FEMCHECK_LEAK", ""),
                                  np.geterr()["divide"]]
        os.chdir("/")
        os.environ["FEMCHECK_LEAK"] = "leaked"
        np.seterr(divide="raise")
        return solution


def test_working_directory_environment_and_fp_errors_do_not_leak_between_solves():
    with WorkerPool() as pool:
        seen = [pool.solve(f"{HERE}:StateRecordingAdapter", PLATE, {}, timeout=60).extra["seen"]
                for _ in range(3)]
        assert len(worker_pids(pool)[f"{HERE}:StateRecordingAdapter"]) == 1
    assert seen[0][1:] == ["", "warn"]
    assert seen[1] == seen[2] == seen[0]  # each solve found the state the first one did


TALKATIVE = """\
import sys, time
from femcheck.adapters.reference_adapter import ReferenceAdapter

class Talkative(ReferenceAdapter):
    def solve(self, problem, options):
        print("assembling the plate, then waiting for ever", file=sys.stderr, flush=True)
        time.sleep(600)
"""


def test_a_timed_out_solve_keeps_what_it_said_on_stderr(tmp_path, monkeypatch):
    (tmp_path / "talkative.py").write_text(TALKATIVE)  # a light module: it starts in time
    monkeypatch.chdir(tmp_path)
    with WorkerPool() as pool:
        hung = pool.solve("talkative:Talkative", PLATE, {}, timeout=8)
    assert hung.status == "timeout"
    assert hung.reason.endswith("stderr tail: …assembling the plate, then waiting for ever")


def test_a_crash_a_hang_and_a_failure_retire_only_that_worker():
    with WorkerPool() as pool:
        good = pool.solve("reference", PLATE, {}, timeout=60)
        [reference_pid] = worker_pids(pool)["reference"]
        crashed = pool.solve(f"{ISOLATION}:CrashingAdapter", PLATE, {}, timeout=60)
        started = time.perf_counter()
        hung = pool.solve(f"{ISOLATION}:HangingAdapter", PLATE, {}, timeout=3)
        hang_wall = time.perf_counter() - started
        raised = pool.solve(f"{ISOLATION}:RaisingAdapter", PLATE, {}, timeout=60)
        skipped = pool.solve(f"{ISOLATION}:MissingFrameworkAdapter", PLATE, {}, timeout=60)
        idle = worker_pids(pool)
        after = pool.solve("reference", PLATE, {}, timeout=60)
        assert worker_pids(pool)["reference"] == [reference_pid]  # untouched by the others
        crashed_again = pool.solve(f"{ISOLATION}:CrashingAdapter", PLATE, {}, timeout=60)
    assert crashed.status == "failed" and "killed by SIGSEGV" in crashed.reason
    assert "Fatal Python error" in crashed.reason  # this job's stderr tail
    assert hung.status == "timeout" and "timed out after 3 s" in hung.reason
    # killed promptly: 3 s after the worker was ready (its start-up has a bound of its own),
    # or 3 s after the job was given when the worker was not ready by then (a loaded machine)
    assert 3 <= hang_wall - hung.extra.get("worker_startup", 0.0) < 3 + 5
    assert raised.status == "failed"
    assert raised.reason == "RuntimeError: matrix is not positive definite at node 7"
    assert skipped.status == "skipped" and "No module named 'frameworkx'" in skipped.reason
    # the failed ones were retired; a skip keeps its worker (nothing ran)
    assert set(idle) == {"reference", f"{ISOLATION}:MissingFrameworkAdapter"}
    assert crashed_again.status == "failed" and "killed by SIGSEGV" in crashed_again.reason
    assert "Fatal Python error" in crashed_again.reason
    assert np.array_equal(after.displacement, good.displacement)


def test_a_worker_that_never_starts_is_killed_after_the_timeout(tmp_path, monkeypatch):
    (tmp_path / "slowstart.py").write_text("import time\ntime.sleep(600)\n")
    monkeypatch.chdir(tmp_path)  # workers import from the harness's current directory too
    with WorkerPool() as pool:
        started = time.perf_counter()
        solution = pool.solve("slowstart:MyFem", PLATE, {}, timeout=3)
        wall = time.perf_counter() - started
        assert worker_pids(pool) == {}
    assert solution.status == "timeout"
    assert solution.reason.startswith("timed out after 3 s (the worker had not started yet)")
    assert 3 <= wall < 3 + 5


class MemoryBlowUpAdapter(ReferenceAdapter):
    """With option blow_up: caps its own address space, then asks for 80 GB (a runaway
    allocation); the cap would stay with the process after the solve."""

    name = "memory-blow-up"

    def solve(self, problem, options):
        if options.get("blow_up"):
            import resource

            resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, resource.RLIM_INFINITY))
            np.ones(10**10)
        return super().solve(problem, {})


def test_a_memory_blow_up_fails_that_run_and_the_next_gets_a_fresh_worker():
    name = f"{HERE}:MemoryBlowUpAdapter"
    with WorkerPool() as pool:
        before = pool.solve(name, PLATE, {}, timeout=60)
        [pid] = worker_pids(pool)[name]
        blown = pool.solve(name, PLATE, {"blow_up": True}, timeout=60)
        assert worker_pids(pool).get(name, []) == []  # retired with its capped address space
        after = pool.solve(name, PLATE, {}, timeout=60)
        assert worker_pids(pool)[name] != [pid]
    assert blown.status == "failed" and blown.reason.startswith("MemoryError")
    assert before.status == after.status == "ok"
    assert np.array_equal(after.displacement, before.displacement)


def test_a_result_that_cannot_be_read_back_is_a_failure_and_the_worker_goes_on():
    with WorkerPool() as pool:
        bad = pool.solve("tests.fault_adapters:ObjectDisplacementAdapter", PLATE, {}, timeout=60)
    assert bad.status == "failed" and "cannot be read back" in bad.reason


def test_a_worker_whose_harness_is_killed_ends_itself(tmp_path):
    script = (
        "import sys, time\n"
        "from adapters.worker_pool import WorkerPool\n"
        f"pool = WorkerPool()\n"
        f"solution = pool.solve('reference', {PLATE!r}, {{}}, timeout=60)\n"
        "[[worker]] = pool._idle.values()\n"
        "print(solution.status, worker.process.pid, flush=True)\n"
        "time.sleep(600)\n")
    harness = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, stdout=subprocess.PIPE,
                               text=True)
    try:
        status, pid = harness.stdout.readline().split()
        assert status == "ok" and _alive(int(pid))
        harness.send_signal(signal.SIGKILL)  # no cleanup of its own runs
        harness.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(int(pid)) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(int(pid))
    finally:
        harness.kill()


def test_a_closed_pool_refuses_new_solves():
    pool = WorkerPool()
    pool.close()
    solution = pool.solve("reference", PLATE, {}, timeout=60)
    assert solution.status == "failed" and "closed" in solution.reason


def test_fresh_mode_starts_a_process_per_solve():
    with WorkerPool(reuse=False) as pool:
        first = pool.solve("reference", PLATE, {}, timeout=60)
        assert worker_pids(pool) == {}
        second = pool.solve("reference", PLATE, {}, timeout=60)
    assert np.array_equal(first.displacement, second.displacement)


@pytest.mark.fenicsx
@pytest.mark.mpi
def test_a_warm_mpi_worker_matches_the_cold_run_and_is_retired_after_a_hang():
    cold = run_isolated("fenicsx", BOX, {"solver": "direct"}, timeout=120, n_ranks=2)
    with WorkerPool() as pool:
        warm = [pool.solve("fenicsx", spec, {"solver": "direct"}, timeout=120, n_ranks=2)
                for spec in (BOX, PLATE, BOX)]
        assert len(worker_pids(pool)["fenicsx"]) == 1
        hung = pool.solve(f"{ISOLATION}:HangingAdapter", PLATE, {}, timeout=3, n_ranks=2)
    assert all(s.status == "ok" and s.n_ranks == 2 for s in warm), [s.reason for s in warm]
    for solution in (warm[0], warm[2]):
        difference = np.abs(solution.displacement - cold.displacement).max()
        assert difference <= MPI_RUN_TO_RUN * np.abs(cold.displacement).max()
    assert hung.status == "timeout"


# dolfinx + MUMPS on two ranks is not bit-reproducible from one run to the next: two cold
# runs of the box differed by 4.2e-15 relative (three in a row: 0, 0, 4.2e-15), so under
# MPI the warm worker is held to a few hundred ε instead of bit-identity.
MPI_RUN_TO_RUN = 1e-13


def test_a_run_holds_as_many_slots_as_ranks():
    slots = RunSlots(2)
    order = []

    def one_rank_run():
        with slots.held(1):
            order.append("1")

    with slots.held(2):
        waiting = threading.Thread(target=one_rank_run)
        waiting.start()
        time.sleep(0.3)
        order.append("2 released")
    waiting.join(timeout=5)
    assert order == ["2 released", "1"]  # the one-rank run waited for the two-rank run
    with slots.held(8):  # more ranks than jobs: the run takes them all, and does not wait for ever
        assert slots.free == 0
    with pytest.raises(ValueError, match="at least 1"):
        RunSlots(0)


@pytest.mark.parametrize("n_ranks", [1, pytest.param(2, marks=pytest.mark.fenicsx)])
def test_an_idle_worker_ends_by_itself_when_the_run_is_over(n_ranks):
    """At the end of a run the pool is closed without waiting (``wait=False``): its idle
    workers are told that no job follows and exit on their own (code 0: not killed),
    their folders removed; ``close()`` (an interrupted run) ends them at once."""
    adapter = "fenicsx" if n_ranks > 1 else "reference"
    pool = WorkerPool()
    solution = pool.solve(adapter, PLATE, {"solver": "direct"}, timeout=120, n_ranks=n_ranks)
    assert solution.status == "ok", solution.reason
    [worker] = [w for group in pool._idle.values() for w in group]
    pool.close(wait=False)
    deadline = time.monotonic() + 30
    while worker.process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert worker.process.returncode == 0  # exited on the end-of-jobs line, not killed
    deadline = time.monotonic() + 10  # the reaper thread removes the folder after the exit
    while worker.folder.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not worker.folder.exists()

    with WorkerPool() as interrupted:  # __exit__ is close(): the worker is gone on return
        interrupted.solve(adapter, PLATE, {"solver": "direct"}, timeout=120, n_ranks=n_ranks)
        [worker] = [w for group in interrupted._idle.values() for w in group]
    assert worker.process.poll() is not None and not worker.folder.exists()
