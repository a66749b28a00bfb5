"""The run: build each case, solve it with every capable adapter in isolation, analyse.

Data flow (docs/architecture.md): Selection → for each case × level, a Problem from
``cases.build`` → for each adapter, a Solution from an isolated worker (femcheck.backends)
(or from the result cache) → rows of comparisons against the oracle and the exact
solution → convergence studies over the levels → checks → a RunResult for the reports.
A failure anywhere in one (case, level, adapter) is recorded in its row; it never stops
the rest of the run.
"""

from __future__ import annotations

import json
import re
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from femcheck.admission import admit
from femcheck.cache import ResultCache, norms_key, solve_key
from femcheck.check_records import CheckRecord
from femcheck.contracts.problem import Problem, build_problem
from femcheck.contracts.solution import Solution, failed
from femcheck.measures import NORMS
from femcheck.oracle import ORACLE
from femcheck.result_rows import NormError, OracleDifference, ProbeValue, ResultRow


@dataclass
class Selection:
    """What to run. levels=None takes each case's default levels."""

    cases: list[str]
    adapters: list[str]
    levels: list[int] | None = None
    n_ranks: int = 1
    timeout: float = 600.0
    options: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)  # case parameters, applied to every case
    case_files: list[str] = field(default_factory=list)  # mesh-file case descriptions
    # Problems built in Python: "module:function" factories, called as f(level, **params)
    factories: list[str] = field(default_factory=list)
    jobs: int = 1  # solves side by side (an MPI run counts its ranks); results do not depend on it
    workers: str = "warm"  # "warm": long-lived workers; "fresh": a new process per solve
    scheduler: str | None = None  # a Dask scheduler's address, or "local" (femcheck.backends)

    def __post_init__(self) -> None:
        # the same lists whatever sequence was given; case files as strings (they go into
        # the specs a child process rebuilds its Problem from)
        self.cases, self.adapters = list(self.cases), list(self.adapters)
        self.case_files = [str(path) for path in self.case_files]
        self.factories = list(self.factories)


@dataclass
class CaseLevel:
    """One case at one level, with every adapter's Solution."""

    case: str
    level: int
    problem: Problem | None
    solutions: dict[str, Solution]
    error: str = ""


@dataclass
class RunResult:
    """Everything a report needs."""

    selection: Selection
    runs: list[CaseLevel]
    rows: list[ResultRow]
    convergence: list[dict]
    checks: list[CheckRecord]
    environment: dict
    duration: float
    phases: dict[str, float] = field(default_factory=dict)  # wall seconds per harness phase

    @property
    def failures(self) -> list[CheckRecord]:
        """The checks that fail the run (a missing baseline is reported, not a failure)."""
        return [check for check in self.checks if check.counts_as_failure]


def problem_spec(case: str, level: int, params: dict) -> dict:
    """How a child process rebuilds the identical built-in Problem."""
    return {"factory": "femcheck.cases:build", "args": [case, level], "kwargs": dict(params)}


def child_spec(spec: dict) -> dict:
    """The spec a child gets once the harness has built (and so validated) its Problem.

    A built-in case is a deterministic function of the spec: marked "validated", the child
    (every rank) skips validating it again (contracts.problem.build_problem). A case file
    is read again by the child, which may find it edited since: it validates it anew.
    """
    return {**spec, "validated": True} if spec.get("factory") == "femcheck.cases:build" else spec


def file_spec(path: str, level: int = 0) -> dict:
    """How a child process rebuilds a Problem loaded from a mesh-file description."""
    return {"factory": "femcheck.cases.mesh_file:load_case",
            "args": [str(Path(path).resolve()), level], "kwargs": {}}


def spec_key(spec: dict) -> str:
    """A spec as a dictionary key: equal keys, the identical Problem."""
    return json.dumps(spec, sort_keys=True)


def planned_runs(selection: Selection) -> list[tuple[str, int, dict]]:
    """(case label, level, spec) of every case level the selection asks for."""
    from femcheck import cases

    planned = []
    for case in selection.cases:
        levels = selection.levels if selection.levels is not None else cases.CASES[case].levels
        planned += [(case, level, problem_spec(case, level, selection.params)) for level in levels]
    labels = case_file_labels(selection.case_files)
    for label, path in zip(labels, selection.case_files):
        planned += [(label, level, file_spec(path, level)) for level in case_file_levels(path)
                    if selection.levels is None or level in selection.levels]
    for factory in selection.factories:
        label = factory_label(factory)
        planned += [(label, level, factory_problem_spec(factory, level, selection.params))
                    for level in (selection.levels if selection.levels is not None else [0])]
    return planned


def check_case_labels(selection: Selection) -> None:
    """Raise ValueError naming a case file or factory whose case label is another run's, or
    a built-in case's name: rows, checks, baselines and nodal output are keyed by the label,
    so two problems under one label would be judged together (a built-in case's declared
    checks and baselines applied to another problem)."""
    from femcheck import cases

    owners = {name: f"the built-in case {name}" for name in selection.cases}
    others = [(label, f"case file {path}") for label, path in
              zip(case_file_labels(selection.case_files), selection.case_files)]
    others += [(factory_label(factory), f"factory {factory}") for factory in selection.factories]
    for label, what in others:
        owner = owners.get(label, f"the built-in case {label}" if label in cases.CASES else None)
        if owner is not None:
            raise ValueError(f"{what} would have the case label {label!r}, as {owner}: their "
                             "rows, checks and baselines would be mixed; rename it")
        owners[label] = what


def factory_problem_spec(factory: str, level: int, params: dict) -> dict:
    """How a child process rebuilds the Problem of a Python factory (``module:function``)."""
    return {"factory": factory, "args": [level], "kwargs": dict(params)}


def factory_label(factory: str) -> str:
    """A Python factory's case label: its function name (``plates:plate`` → ``plate``)."""
    return file_name_safe(factory.partition(":")[2] or factory)


def case_file_levels(path: str) -> tuple[int, ...]:
    """A case file's levels (a mesh family's), or (0,) when it cannot be read: building
    it then fails and is recorded like any bad case."""
    from femcheck.cases.mesh_file import CaseFileError
    from femcheck.cases.mesh_file import case_file_levels as levels_of

    try:
        return levels_of(path)
    except CaseFileError:
        return (0,)


def case_file_labels(paths: list[str]) -> list[str]:
    """One label per case file: its stem, prefixed by as many parent folder names as it takes
    to tell files of the same name apart (``a-plate``, ``b-plate``), so that no two case
    files share nodal output or baselines. Characters unfit for a file name become ``_``.
    """
    resolved = [Path(path).resolve() for path in paths]
    for depth in range(max((len(path.parts) for path in resolved), default=1)):
        labels = [file_name_safe("-".join([*path.parent.parts[len(path.parent.parts) - depth:],
                                           path.stem]))
                  for path in resolved]
        if len(set(labels)) == len(labels):
            return labels
    raise ValueError(f"case files given twice: {[str(path) for path in resolved]}")


def file_name_safe(text: str) -> str:
    """``text`` as a report or baseline file name: characters outside [A-Za-z0-9_.-] become
    ``_``, and it starts with a letter or digit (contracts.checks.CASE_NAME)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", text).lstrip("._-") or "case"


def solve_all(
    selection: Selection,
    cache: ResultCache,
    progress: Callable[[str], None] = lambda message: None,
    built: Mapping[str, Problem] | None = None,
    on_solved: Callable[[CaseLevel], None] | None = None,
    backend=None,
) -> list[CaseLevel]:
    """Solve every (case, level, adapter) of the selection; never raises for one of them.

    Here, one after another: each Problem is built, and each run's skip and cache lookup
    is answered. What the cache cannot answer is solved by ``selection.jobs`` threads
    side by side on the backend of ``femcheck.backends`` (warm workers, fresh processes
    or a Dask cluster), which is told of each adapter as soon as it is needed, so that a
    warm worker starts while the runs before it are solved. The runs come back in the
    planned order whatever order they finish in: the result does not depend on the jobs.
    ``built`` holds Problems built already (by ``spec_key``: the CLI validates the coarsest
    levels and case files before the run), which are not built again. ``on_solved(run)`` is
    called here, once per case level, as soon as every adapter's Solution of it is in (so
    the harness can analyse it while later levels are solved). ``backend``: one opened
    already (``prewarmed_backend``); like its own, it is closed here.
    """
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    from femcheck.adapters.isolation import guarded_adapters
    from femcheck.backends import RunSlots, open_backend

    get_adapter = guarded_adapters(selection.timeout)  # a user's adapter is only met in children
    if backend is None:
        backend = open_backend(selection.workers, selection.scheduler, selection.jobs)
    slots = RunSlots(selection.jobs)

    def isolated(name, spec, options, timeout, n_ranks, problem=None):
        with slots.held(n_ranks):
            return backend.solve(name, spec, options, timeout=timeout, n_ranks=n_ranks,
                                 problem=problem)

    def report(label: str, name: str, solution: Solution) -> None:
        cached = " (cached)" if solution.extra.get("cached") else ""
        progress(f"{label} · {name}: {solution.status}{cached} {solution.reason[:100]}".rstrip())

    runs: list[CaseLevel] = []
    # each adapter's framework versions, part of every cache key: read once per run (a
    # getfem or sfepy lookup is one dpkg-query per Debian package), a run being one
    # snapshot of what is installed
    versions: dict[str, dict[str, str]] = {}
    pending: set = set()
    executor = ThreadPoolExecutor(max_workers=selection.jobs, thread_name_prefix="femcheck-solve")

    announced = 0  # the runs before this one have been passed to on_solved

    def collect(timeout: float | None) -> None:
        nonlocal pending, announced
        finished, pending = wait(pending, timeout=timeout, return_when=FIRST_COMPLETED)
        for future in finished:
            report(*future.result())
        if on_solved is None:
            return
        for run in runs[announced:]:  # in planned order: a level waits for the ones before
            if any(solution is None for solution in run.solutions.values()):
                break
            on_solved(run)
            announced += 1

    finished = False
    try:
        probe_availability(selection.adapters, selection.jobs)()
        for case, level, spec in planned_runs(selection):
            label = f"{case} level {level}"
            try:
                problem = (built or {}).get(spec_key(spec))
                if problem is None:
                    problem = build_problem(spec)
            except Exception as error:  # a bad case is a recorded failure of every adapter
                reason = f"building the problem failed: {type(error).__name__}: {error}"
                failures = {a: failed(a, case, level, reason) for a in selection.adapters}
                runs.append(CaseLevel(case, level, None, failures, reason))
                for name in selection.adapters:
                    progress(f"{label} · {name}: failed ({reason})")
                continue
            run = CaseLevel(case, level, problem, {name: None for name in selection.adapters})
            runs.append(run)
            for name in selection.adapters:
                found = _look_up(name, problem, selection, cache, get_adapter, versions)
                if isinstance(found, Solution):
                    run.solutions[name] = found
                    report(label, name, found)
                    continue
                getattr(backend, "prepare", lambda name, n_ranks: None)(name, found.n_ranks)

                def solve(run=run, name=name, spec=spec, label=label, miss=found):
                    run.solutions[name] = _solve_fresh(name, run.problem, spec, miss, selection,
                                                       cache, isolated)
                    return label, name, run.solutions[name]
                pending.add(executor.submit(solve))
            collect(timeout=0)
        while pending:
            collect(timeout=None)
        collect(timeout=0)  # the last levels, when nothing was left to wait for
        finished = True
    finally:
        # ends every worker, running ones included (Ctrl-C, SIGTERM); after a finished
        # run the idle ones exit while the report is written (1.1 s at 1e6 dofs)
        backend.close(wait=not finished)
        executor.shutdown(wait=True, cancel_futures=True)
    return runs


def prewarmed_backend(selection: Selection, use_cache: bool):
    """The warm worker pool with the first solve's worker already starting, when every run
    will solve (no cache) on warm workers here; else None (``solve_all`` opens its own).

    Started before the CLI builds and validates the Problems, the worker imports its
    framework meanwhile instead of after (about a second at 1e6 dofs on 2 ranks). With
    the cache on, the first run may be a hit, and the worker would be started for nothing.
    """
    from femcheck.adapters import ADAPTERS
    from femcheck.backends import open_backend

    first = selection.adapters[0] if selection.adapters else ""
    if use_cache or selection.scheduler or selection.workers != "warm" or first not in ADAPTERS:
        return None
    backend = open_backend(selection.workers, None, selection.jobs)
    backend.prepare(first, ADAPTERS[first]().ranks(selection.n_ranks))
    return backend


def probe_availability(names: list[str], jobs: int) -> Callable[[], None]:
    """Ask each built-in adapter's ``available()`` now, ``jobs`` at a time, in daemon
    threads; returns the function that waits for their answers.

    An answer may be an import in a child process (FEniCSx: dolfinx, petsc4py and mpi4py,
    ~3 s), remembered for the run (adapters.base.module_available): asked while the
    Problems are validated (the CLI), it is ready when the run asks (``solve_all`` probes
    and waits here too: an answer already given is not asked again). Nothing is solved
    before the validation: these only import. Daemon threads: a usage error exits without
    waiting for them.
    """
    import threading

    from femcheck.adapters import ADAPTERS, get_adapter

    slots = threading.Semaphore(max(1, jobs))

    def probe(name: str) -> None:
        with slots:
            try:
                get_adapter(name).available()
            except Exception:  # asked again, and reported, where the run needs the answer
                pass

    threads = [threading.Thread(target=probe, args=(name,), daemon=True,
                                name=f"femcheck-probe-{name}")
               for name in dict.fromkeys(names) if name in ADAPTERS]
    for thread in threads:
        thread.start()

    def answered() -> None:
        for thread in threads:
            thread.join()
    return answered


@dataclass
class _Miss:
    """A run the result cache cannot answer: what solving it needs."""

    key: str
    options: dict
    n_ranks: int


def _look_up(name, problem, selection, cache, get_adapter, versions: dict
             ) -> Solution | _Miss:
    """A skip, a failure to ask the adapter, or the cached Solution; else a _Miss.
    ``versions``: the run's framework versions per adapter, filled on first use."""
    from femcheck.adapters.isolation import AdapterCallFailed
    from femcheck.adapters.skips import skip_reason

    case, level = problem.name, problem.level
    try:
        adapter = get_adapter(name)
        skip = skip_reason(adapter, problem)
        if skip is not None:
            return failed(name, case, level, skip, status="skipped")
        n_ranks = adapter.ranks(selection.n_ranks)
        options = selection.options.get(name, {})
        if name not in versions:
            versions[name] = adapter.framework_versions()
        key = solve_key(name, problem, options, n_ranks, versions[name])
        hit = cache.get(key, problem)
        # an entry that fails admission is a miss
        if hit is not None and admit(hit, problem, name).ok:
            hit.extra.update(cached=True, cache_key=key)
            return hit
        return _Miss(key, options, n_ranks)
    except AdapterCallFailed as error:  # a user's adapter that hung or raised outside solve()
        return failed(name, case, level, str(error), status=error.status)
    except Exception as error:  # the harness must outlive any one adapter
        return _harness_error(name, case, level, error)


def _solve_fresh(name, problem, spec, miss: _Miss, selection, cache, isolated) -> Solution:
    """The admitted Solution of one isolated solve, cached when it may be."""
    try:
        started = time.perf_counter()
        # the child maps this Problem (the one the cache key was made of) from a file
        fresh = isolated(name, child_spec(spec), miss.options, timeout=selection.timeout,
                         n_ranks=miss.n_ranks, problem=problem)
        solution = admit(fresh, problem, name)
        solution.timings.setdefault("wall", time.perf_counter() - started)
        cache.put(miss.key, solution, problem)
        solution.extra["cache_key"] = miss.key
        return solution
    except Exception as error:  # the harness must outlive any one adapter
        return _harness_error(name, problem.name, problem.level, error)


def _harness_error(name: str, case: str, level: int, error: Exception) -> Solution:
    return failed(name, case, level, f"harness error: {type(error).__name__}: {error}\n"
                                     f"{traceback.format_exc(limit=3)}")


def analyse_run(run: CaseLevel, cache: ResultCache | None = None) -> list[ResultRow]:
    """One row per adapter: status, differences to the oracle, errors to the exact solution.

    Error norms are read from the cache when stored under the same ``norms_key`` (the
    solution key, the displacement, the oracle's, the exact solution and the norm code) and intact.
    """
    from femcheck.compare import compare_solutions
    from femcheck.probe_values import exact_probe_value, probe_value

    problem = run.problem
    oracle = run.solutions.get(ORACLE)
    rows = []
    # made on the first cache miss, shared by every adapter: the exact solution at the
    # quadrature points, and the oracle's error moments (a framework's norms from its
    # difference to the oracle)
    shared: dict = {}
    for name, solution in run.solutions.items():
        row = _base_row(run, name, solution)
        rows.append(row)
        if problem is None or not solution.ok or solution.displacement is None:
            continue
        u = solution.displacement
        row.max_displacement = float(np.linalg.norm(u, axis=1).max())
        if oracle is not None and oracle.ok and name != ORACLE:
            try:
                difference = compare_solutions(problem, solution, oracle)
            except ValueError as error:  # wrong shape or non-finite field: a failed comparison
                row.status, row.reason = "failed", f"not comparable to the oracle: {error}"
                continue
            row.oracle = OracleDifference(
                max_relative=difference["max_rel_displacement"],
                rms_relative=difference["rms_rel_displacement"],
                worst_node=difference["worst_node"],
                energy_relative=difference.get("rel_strain_energy"))
            if problem.nonlinear:  # every load step, within Newton's tolerance
                from femcheck.nonlinear_steps import step_comparison

                try:
                    row.steps = step_comparison(problem, solution, oracle)
                except ValueError as error:
                    row.status, row.reason = "failed", f"not comparable step by step: {error}"
                    continue
        if solution.reactions is not None:
            row.equilibrium = equilibrium_residual(problem, solution.reactions)
        if problem.exact is not None:
            row.errors = _error_norms(problem, u, solution, cache, oracle, shared,
                                      name == ORACLE)
        for probe_name, probe in problem.probes.items():  # u, ε or σ at nodes or points
            row.probes[probe_name] = ProbeValue(probe_value(problem, probe, u),
                                                exact_probe_value(problem, probe))
    return rows


def _error_norms(problem: Problem, u: np.ndarray, solution: Solution,
                 cache: ResultCache | None, oracle: Solution | None, shared: dict,
                 is_oracle: bool = False) -> dict[str, NormError]:
    """The displacement's error in each norm, cached by ``norms_key`` (which also holds the
    oracle's displacement: a framework's norms may come from its difference to it). On a
    miss: the oracle's own norms and a framework's from ``femcheck.norms_by_difference``
    when that is accurate, else ``reference.errors``' quadrature; ``shared`` holds the
    Problem's ``ExactSamples`` and the oracle's ``DifferenceNorms`` for every adapter."""
    from femcheck.norms_by_difference import DifferenceNorms
    from femcheck.reference.errors import ExactSamples, error_norms

    oracle_u = oracle.displacement if oracle is not None and oracle.ok else None
    cached = cache is not None and cache.enabled
    key = (norms_key(solution.extra.get("cache_key", ""), problem, u, oracle_u)
           if cached else "")
    norms = cache.get_derived(key, "error_norms") if cached else None
    if norms is None:
        if "samples" not in shared:
            shared["samples"] = ExactSamples(problem)
        if "nearby" not in shared:
            shared["nearby"] = (None if oracle_u is None else
                                DifferenceNorms(problem, oracle_u, shared["samples"]))
        nearby = shared["nearby"]
        if nearby is not None:
            norms = nearby.oracle_norms() if is_oracle else nearby.error_norms(u)
        if norms is None:
            norms = error_norms(problem, u, samples=shared["samples"])
        if cached:
            cache.put_derived(key, "error_norms", {k: float(v) for k, v in norms.items()})
    errors = {}
    for norm in NORMS:
        exact_norm = norms.get(f"{norm}_exact")
        errors[norm] = NormError(norms[norm], norms[norm] / exact_norm if exact_norm else np.nan)
    return errors


def equilibrium_residual(problem: Problem, reactions: np.ndarray) -> float:
    """‖Σ reactions + Σ applied loads‖ relative to the larger of the two totals' sizes.

    The applied loads are the Problem's own (integrated by the oracle's load routine:
    loads are data, identical for every solver). Zero for a body in equilibrium.
    """
    from femcheck.reference import nodal_loads

    loads = nodal_loads(problem)
    scale = max(np.abs(loads).sum(), np.abs(reactions).sum())
    if scale == 0.0:
        return 0.0
    return float(np.linalg.norm(reactions.sum(axis=0) + loads.sum(axis=0)) / scale)


def _base_row(run: CaseLevel, name: str, solution: Solution) -> ResultRow:
    problem = run.problem
    solver = solution.solver
    return ResultRow(
        case=run.case,
        level=run.level,
        adapter=name,
        status=solution.status,
        reason=solution.reason,
        cached=bool(solution.extra.get("cached", False)),
        n_nodes=problem.mesh.n_nodes if problem else None,
        n_cells=problem.mesh.n_cells if problem else None,
        n_dofs=problem.n_dofs if problem else None,
        h=problem.h if problem else None,
        strain_energy=solution.strain_energy,
        external_work=solution.external_work,
        solver=solver.name if solver else None,
        iterations=solver.iterations if solver else None,
        residual=solver.residual if solver else None,
        converged=solver.converged if solver else None,
        rtol=solver.rtol if solver else None,
        n_ranks=solution.n_ranks,
        peak_memory_mb=solution.peak_memory_mb,
        versions=", ".join(f"{k} {v}" for k, v in sorted(solution.versions.items())),
        timings=dict(solution.timings),
    )
