"""Run one adapter on one Problem in its own process, with a timeout, and never raise.

The child (``python -m femcheck.adapters.worker``, under ``mpirun -n N`` for N > 1) maps the
Problem the harness built from a file in the child's temporary folder
(``contracts.problem_file``, removed with the folder) or, when the harness passes none,
rebuilds it from the spec ``{"factory": "module:function", "args": [...], "kwargs": {...}}``;
it solves it and writes the Solution to a temporary .npz. A crash, a signal, a timeout, a
failed import or a missing framework comes back as a Solution with status "failed",
"timeout" or "skipped" and the reason (with the tail of the child's stderr), so one bad
adapter never costs the results of the others.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from femcheck.contracts.solution import Solution, failed, load_solution

from .base import WORKER_FLAG, Adapter

HARNESS_PID = "FEMCHECK_HARNESS_PID"  # read by adapters.worker.watch_parent

REPO_ROOT = Path(__file__).resolve().parents[1]
STDERR_TAIL_CHARS = 2000
KILL_GRACE_SECONDS = 2.0


def run_isolated(adapter: str, spec: dict, options: dict | None = None, timeout: float = 600.0,
                 n_ranks: int = 1, problem=None) -> Solution:
    """The Solution of ``adapter`` (a registered name or "module:Class") on ``spec``'s Problem.

    ``timings["wall"]`` is the child's wall time as seen from here (start-up, imports and
    JIT included). ``n_ranks`` > 1 runs the child under ``mpirun -n n_ranks``. ``problem``:
    the Problem built from ``spec`` here, handed to the child as a file instead of the
    child building it again.
    """
    args = list(spec.get("args", [])) if isinstance(spec, dict) else []
    case = str(args[0]) if args else "?"
    level = int(args[1]) if len(args) > 1 and isinstance(args[1], int) else -1
    try:
        with tempfile.TemporaryDirectory(prefix="femcheck-") as folder:
            return _run_child(adapter, spec, options or {}, timeout, n_ranks, Path(folder), case,
                              level, problem)
    except Exception as error:  # a bad spec, an unwritable temp dir, a missing mpirun ...
        return failed(adapter, case, level, f"isolation error: {type(error).__name__}: {error}")


# Variables an MPI launcher sets in the processes it starts. When the harness itself runs
# inside an MPI job (``mpirun femcheck ...``), a child ``mpirun`` or worker inheriting them
# believes it is a rank of that job and orte_init fails ("getting local rank failed").
MPI_RUNTIME_PREFIXES = ("OMPI_", "PMIX_", "ORTE_", "OPAL_", "HYDRA_", "PMI_")


def child_environment(parent: os._Environ | dict) -> dict:
    """The parent's environment without any MPI runtime state (user MCA settings kept)."""
    return {key: value for key, value in parent.items()
            if not key.startswith(MPI_RUNTIME_PREFIXES) or key.startswith("OMPI_MCA_")
            and not key.startswith(("OMPI_MCA_ess", "OMPI_MCA_orte_ess", "OMPI_MCA_pmix"))}


def worker_environment() -> dict:
    """The environment of an isolated child.

    PYTHONPATH: the harness's current directory (so ``--adapters mine:MyFem`` finds
    ``./mine.py``, as ``python -m`` would), then the user's PYTHONPATH, then the repository
    root (femcheck itself, for a checkout run without an install). femcheck's own modules
    all live under ``femcheck.``, so a user's ``cases.py`` or ``reference/`` is the user's.
    """
    env = child_environment(os.environ)
    env[WORKER_FLAG] = "1"
    env[HARNESS_PID] = str(os.getpid())  # the child ends itself when this process is gone
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(filter(None, [
        os.getcwd(), env.get("PYTHONPATH"), str(REPO_ROOT)])))
    return env


def solution_file_isolated(adapter: str, spec: dict, options: dict | None = None,
                           timeout: float = 600.0, n_ranks: int = 1) -> bytes:
    """run_isolated's Solution as the bytes of its file (what a cluster task sends back)."""
    from femcheck.contracts.solution import save_solution

    solution = run_isolated(adapter, spec, options, timeout, n_ranks)
    with tempfile.TemporaryDirectory(prefix="femcheck-") as folder:
        save_solution(Path(folder) / "solution.npz", solution)
        return (Path(folder) / "solution.npz").read_bytes()


def child_command(arguments: list[str], n_ranks: int) -> tuple[list[str], dict]:
    """The command line and environment of a child running ``adapters.worker arguments``
    (under ``mpirun -n n_ranks`` when n_ranks > 1)."""
    command = [sys.executable, "-P", "-m", "femcheck.adapters.worker", *arguments]
    env = worker_environment()
    if n_ranks > 1:
        command = ["mpirun", "-n", str(n_ranks), "--oversubscribe"] + command
        env.update(OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
                   OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return command, env


def problem_file_for_child(problem, path: Path) -> str | None:
    """Write ``problem`` to ``path`` for a child to map (contracts.problem_file); None when
    there is none, or it cannot be written (the child then builds it from the spec)."""
    if problem is None:
        return None
    from femcheck.contracts.problem_file import save_problem

    try:
        save_problem(path, problem)
    except Exception:  # an unpicklable user parameter, a full disk: the spec still works
        path.unlink(missing_ok=True)
        return None
    return str(path)


def _run_child(adapter, spec, options, timeout, n_ranks, folder: Path, case, level,
               problem=None) -> Solution:
    out = folder / "solution.npz"
    job = folder / "job.json"
    job.write_text(json.dumps({"adapter": adapter, "spec": spec, "options": options,
                               "out": str(out), "mpi": n_ranks > 1,
                               "problem_file": problem_file_for_child(
                                   problem, folder / "problem.bin")}))
    command, env = child_command([str(job)], n_ranks)
    stderr_path = folder / "stderr.txt"
    start = time.perf_counter()
    with open(folder / "stdout.txt", "wb") as stdout, open(stderr_path, "wb") as stderr:
        child = subprocess.Popen(command, cwd=REPO_ROOT, env=env, stdout=stdout, stderr=stderr,
                                 start_new_session=True)  # its own process group, to kill it whole
        try:
            returncode = child.wait(timeout=timeout)
        except BaseException as interruption:  # the timeout, or Ctrl-C / SIGTERM of the harness
            kill_group(child)  # before the temporary folder goes: the child would recreate it
            if not isinstance(interruption, subprocess.TimeoutExpired):
                raise
            wall = time.perf_counter() - start
            reason = f"timed out after {timeout:g} s" + stderr_tail(stderr_path)
            solution = failed(adapter, case, level, reason, status="timeout")
            solution.timings["wall"] = wall
            return solution
    wall = time.perf_counter() - start
    if out.exists():
        try:
            solution = load_solution(out)
        except Exception as error:  # e.g. an object array, which is not read back (no pickles)
            return failed(adapter, case, level,
                          f"{adapter} returned a result that cannot be read back: "
                          f"{type(error).__name__}: {error}")
        if returncode != 0 and solution.ok:
            solution.extra["exit_code"] = returncode
    else:
        solution = failed(adapter, case, level,
                          f"child {describe_exit(returncode)} without a result"
                          + stderr_tail(stderr_path))
    solution.timings["wall"] = wall
    solution.n_ranks = n_ranks if solution.n_ranks == 1 else solution.n_ranks
    return solution


def kill_group(child: subprocess.Popen) -> None:
    """SIGTERM the child's process group (mpirun and its ranks), then SIGKILL what is left."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(child.pid, sig)
        except ProcessLookupError:
            return
        try:
            child.wait(timeout=KILL_GRACE_SECONDS)
            if sig == signal.SIGTERM:
                os.killpg(child.pid, signal.SIGKILL)  # ranks may outlive mpirun
            return
        except subprocess.TimeoutExpired:
            continue
        except ProcessLookupError:
            return


def describe_exit(returncode: int) -> str:
    if returncode < 0:
        return f"killed by {signal.Signals(-returncode).name}"
    return f"exited with code {returncode}"


def stderr_tail(path: Path, offset: int = 0) -> str:
    """"; stderr tail: …" and the end of ``path`` from byte ``offset`` on ("" when empty)."""
    if not path.exists():
        return ""
    with open(path, "rb") as stream:
        stream.seek(max(offset, path.stat().st_size - 4 * STDERR_TAIL_CHARS))
        text = stream.read().decode(errors="replace").strip()
    return f"; stderr tail: …{text[-STDERR_TAIL_CHARS:]}" if text else ""


# ---------------------------------------------------------------- a user's adapter, from outside


class AdapterCallFailed(Exception):
    """A call into a user's adapter (import, available()) that timed out or raised."""

    def __init__(self, message: str, status: str = "failed"):
        super().__init__(message)
        self.status = status


@dataclass
class AdapterDescription:
    """What a child process found out about a "module:Class" adapter."""

    imported: bool
    error: str = ""
    name: str = ""
    capabilities: frozenset[str] = frozenset()
    own_can_solve: bool = False
    module_file: str = ""  # where the class's module was found (for the cache's code hash)
    framework_versions: dict[str, str] | None = None  # what the adapter reports (cache key)
    available: tuple[bool, str] | None = None  # None: not asked, or no answer in time
    available_error: str = ""


def describe_adapter(adapter: str, timeout: float,
                     call_available: bool = True) -> AdapterDescription:
    """Import ``adapter`` ("module:Class") in a child process and report what it is.

    Importing a user's module runs user code: a hang, a crash or an import error there
    must not become the harness's own, so it happens in a child, killed (with its process
    group) after ``timeout`` seconds.
    """
    from .worker import DESCRIBE_MARK

    command = [sys.executable, "-P", "-m", "femcheck.adapters.worker", "--describe", adapter]
    command += ["--available"] if call_available else []
    child = subprocess.Popen(command, cwd=REPO_ROOT, env=worker_environment(),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    timed_out = False
    try:
        stdout, stderr = child.communicate(timeout=timeout)
    except BaseException as interruption:
        kill_group(child)
        if not isinstance(interruption, subprocess.TimeoutExpired):
            raise
        stdout, stderr = child.communicate()
        timed_out = True
    records = {}
    for line in stdout.splitlines():
        if line.startswith(DESCRIBE_MARK):
            records |= json.loads(line.removeprefix(DESCRIBE_MARK))
    if not records.get("imported"):
        if records.get("error"):
            error = records["error"]
        elif timed_out:
            error = f"importing it took more than {timeout:g} s"
        else:
            error = f"the import child {describe_exit(child.returncode)}" + _tail_text(stderr)
        return AdapterDescription(imported=False, error=error)
    available = records.get("available")
    return AdapterDescription(
        imported=True, name=records["name"], capabilities=frozenset(records["capabilities"]),
        own_can_solve=records["own_can_solve"], module_file=records.get("module_file", ""),
        framework_versions=records.get("framework_versions") or {},
        available=tuple(available) if available else None,
        available_error=records.get("available_error", ""))


class DescribedAdapter(Adapter):
    """A user's "module:Class" adapter as the harness sees it, without importing it.

    Capabilities and available() come from ``describe_adapter`` (a child bounded by the
    timeout); an adapter with its own can_solve() has it called in the isolated worker
    (bounded by the run's timeout) instead of here. It is solved through run_isolated only.
    """

    def __init__(self, adapter: str, timeout: float):
        self.import_string, self.timeout = adapter, timeout
        self.description = describe_adapter(adapter, timeout)
        if not self.description.imported:
            raise AdapterCallFailed(f"{adapter}: cannot be imported: {self.description.error}")
        self.name = self.description.name
        self.capabilities = self.description.capabilities

    def available(self) -> tuple[bool, str]:
        if self.description.available_error:
            raise AdapterCallFailed(f"{self.import_string}: available() raised "
                                    f"{self.description.available_error}")
        if self.description.available is None:
            raise AdapterCallFailed(f"{self.import_string}: available() did not return within "
                                    f"{self.timeout:g} s", status="timeout")
        return self.description.available

    def framework_versions(self) -> dict[str, str]:
        """The versions the user's adapter reported in the describing child."""
        return dict(self.description.framework_versions or {})

    def can_solve(self, problem) -> tuple[bool, str]:
        if self.description.own_can_solve:
            return True, ""  # asked in the isolated child, under the timeout
        return super().can_solve(problem)

    def solve(self, problem, options):
        raise NotImplementedError(f"{self.import_string} is solved through run_isolated only")


def guarded_adapters(timeout: float):
    """get_adapter for the harness: registered adapters as they are (the project's own
    code), "module:Class" ones as DescribedAdapter, each described once per run."""
    import threading

    from . import ADAPTERS, get_adapter

    described: dict[str, Adapter | AdapterCallFailed] = {}  # a failure too: not retried per case
    describing = threading.Lock()  # runs solved side by side (--jobs) describe it once

    def get(name: str) -> Adapter:
        if name in ADAPTERS:
            return get_adapter(name)
        with describing:
            if name not in described:
                try:
                    described[name] = DescribedAdapter(name, timeout)
                except AdapterCallFailed as error:
                    described[name] = error
        if isinstance(described[name], AdapterCallFailed):
            raise described[name]
        return described[name]

    return get


def _tail_text(text: str) -> str:
    text = text.strip()
    return f"; stderr tail: …{text[-STDERR_TAIL_CHARS:]}" if text else ""
