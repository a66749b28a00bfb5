"""femcheck from Python: build a Problem from arrays, run adapters on it, read the results.

    from femcheck import api

    def plate(level: int) -> api.Problem:          # a factory: one Problem per level
        points, cells = my_mesh(level)
        return api.problem("plate", points, cells, level=level,
                           boundaries={"left": left_edges, "right": right_edges},
                           material=api.Material(E=210e3, nu=0.3, plane="stress"),
                           dirichlet=[api.Dirichlet("left", (0, 1))],
                           tractions=[api.Traction("right", lambda x: [1.0 + 0 * x[:, 0], 0])])

    result = api.run(plate, adapters=["reference", "skfem"], levels=[0, 1, 2])
    result.rows          # pandas DataFrame: one row per level × adapter
    result.checks        # pandas DataFrame: one row per check (oracle, analytic, baseline, run)
    result.passed        # no check failed
    result.report        # the report's index.md

    motion = api.dynamics("beam.toml", adapters=["skfem"])   # a case file's [dynamics]
    motion.trajectories  # one row per level × framework, against the oracle's
    motion.passed

A run is isolated like ``femcheck run``: every adapter solves in a child process, which
rebuilds the Problem by importing the factory (``module:function``) and calling it with the
level. So the factory must be importable: a function of a module on the path, or of the
script being run (then the script's folder goes on the children's PYTHONPATH for the run,
and its top-level code must sit under ``if __name__ == "__main__":``, as multiprocessing
asks). A factory must build the same Problem every time it is called with the same level.
docs/api.md has the details.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np
import pandas as pd

from femcheck.contracts.checks import Tolerance
from femcheck.contracts.problem import (
    BodyForce,
    Dirichlet,
    ExactSolution,
    Material,
    Mesh,
    PointLoad,
    Probe,
    Problem,
    Traction,
)

#: a field given to ``problem``: a constant (dim,), nodal values (n_nodes, dim), or a
#: callable of the node coordinates (n_nodes, dim) returning either
FieldValues = np.ndarray | Sequence[float] | Callable[[np.ndarray], np.ndarray]

DEFAULT_ADAPTERS = ("reference", "skfem")


def nodal_values(values: FieldValues, points: np.ndarray, what: str) -> np.ndarray:
    """A field as the P1 nodal values every code receives: a callable is evaluated at the
    nodes (its result may be (n_nodes, dim), or dim rows of n_nodes values)."""
    n_nodes, dim = points.shape
    if callable(values):
        try:
            values = values(points.copy())
        except Exception as error:
            raise ValueError(f"{what}: the callable failed at the nodes: "
                             f"{type(error).__name__}: {error}") from error
        values = np.asarray(np.broadcast_arrays(*values) if isinstance(values, (list, tuple))
                            else values, dtype=float)
        if values.shape == (dim, n_nodes) and n_nodes != dim:
            values = values.T
    values = np.asarray(values, dtype=float)
    if values.shape == (dim,):
        return np.broadcast_to(values, (n_nodes, dim)).copy()
    if values.shape != (n_nodes, dim):
        raise ValueError(f"{what}: a field must be ({dim},), ({n_nodes}, {dim}) or a callable "
                         f"returning one of those; got shape {values.shape}")
    if not np.isfinite(values).all():
        node = int(np.flatnonzero(~np.isfinite(values).all(axis=1))[0])
        raise ValueError(f"{what}: non-finite value at node {node} ({points[node].tolist()})")
    return values


def problem(name: str, points, cells, *, material: Material,
            boundaries: dict[str, np.ndarray] | None = None,
            dirichlet: Iterable[Dirichlet] = (), tractions: Iterable[Traction] = (),
            body_forces: Iterable[BodyForce] = (), point_loads: Iterable[PointLoad] = (),
            probes: dict[str, Probe] | None = None, exact: ExactSolution | None = None,
            level: int = 0, params: dict | None = None, description: str = "",
            compute: tuple[str, ...] = ("displacement", "strain_energy")) -> Problem:
    """A validated Problem from arrays.

    points (n_nodes, dim), cells (n_cells, dim+1) (positively oriented: counter-clockwise,
    right-handed), boundaries: group name -> facets (edges in 2D, triangles in 3D) as node
    indices. The ``values`` of Dirichlet conditions, tractions
    and body forces may be constants, nodal arrays or callables of the coordinates; they
    become P1 nodal fields (FieldValues). Raises ``contracts.validation.ProblemError``
    naming the culprit for a Problem no solver should be given.
    """
    from femcheck.contracts.validation import validate

    points = np.array(points, dtype=float)
    cells = np.array(cells, dtype=np.int64)
    boundaries = {key: np.array(facets, dtype=np.int64).reshape(-1, points.shape[1])
                  for key, facets in (boundaries or {}).items()}
    dirichlet = tuple(
        replace(d, values=None if d.values is None
                else nodal_values(d.values, points, f"dirichlet[{k}] on {d.boundary!r}"))
        for k, d in enumerate(dirichlet))
    tractions = tuple(replace(t, values=nodal_values(t.values, points,
                                                     f"tractions[{k}] on {t.boundary!r}"))
                      for k, t in enumerate(tractions))
    body_forces = tuple(replace(f, values=nodal_values(f.values, points, f"body_forces[{k}]"))
                        for k, f in enumerate(body_forces))
    built = Problem(name=name, level=int(level), mesh=Mesh(points, cells, boundaries),
                    material=material, dirichlet=dirichlet, tractions=tractions,
                    body_forces=body_forces, point_loads=tuple(point_loads), exact=exact,
                    probes=dict(probes or {}), params=dict(params or {}), compute=compute,
                    description=description)
    validate(built)
    return built


@dataclass
class Result:
    """A finished run: its rows, convergence studies and checks as DataFrames, the verdict,
    and the report folder. ``run_result`` is the harness's own record of it."""

    run_result: object  # femcheck.runner.RunResult
    report: Path

    @property
    def rows(self) -> pd.DataFrame:
        """One row per case × level × adapter: status, differences to the oracle, errors,
        energies, ``probe:<name>`` columns, timings."""
        return _frame(self.run_result.rows)

    @property
    def convergence(self) -> pd.DataFrame:
        return _frame(self.run_result.convergence)

    @property
    def checks(self) -> pd.DataFrame:
        """One row per check: name, quantity, source, expected, obtained, tolerance, passed,
        status, message."""
        return _frame(self.run_result.checks)

    @property
    def failures(self) -> list[str]:
        """The messages of the checks that fail the run (obtained, expected, tolerance)."""
        return [check.message or check.name for check in self.run_result.failures]

    @property
    def passed(self) -> bool:
        return not self.run_result.failures


def _frame(records) -> pd.DataFrame:
    """Typed rows and records (``as_flat_dict``: the report files' columns) or dicts."""
    return pd.DataFrame([r.as_flat_dict() if hasattr(r, "as_flat_dict") else dict(r)
                         for r in records])


def factory_spec(factory: str | Callable[..., Problem]) -> tuple[str, Path | None]:
    """``module:function`` of a factory, and the folder its module is imported from (its
    top-level package's parent), which children get on their PYTHONPATH for the run."""
    import importlib

    if isinstance(factory, str):
        module_name, _, name = factory.partition(":")
        if not module_name or not name:
            raise ValueError(f"a factory spec is 'module:function', got {factory!r}")
        module = importlib.import_module(module_name)
        if not callable(getattr(module, name, None)):
            raise ValueError(f"factory {factory!r}: module {module_name!r} has no function "
                             f"{name!r}")
    elif callable(factory):
        module_name, name = factory.__module__, factory.__qualname__
        if "<" in name or "." in name:
            raise ValueError(f"factory {name!r} is not a module-level function: a child "
                             f"process must import it by name (define it at the top of a "
                             f"module)")
        module = sys.modules[module_name]
        if module_name == "__main__":  # a function of the script being run
            if getattr(module, "__file__", None) is None:
                raise ValueError(f"factory {name!r} is defined interactively: a child "
                                 f"process cannot import it; put it in a module")
            module_name = Path(module.__file__).stem
    else:
        raise TypeError(f"run() takes a factory (a function of the level returning a "
                        f"Problem, or 'module:function'), got {type(factory).__name__}")
    source = getattr(module, "__file__", None)
    if source is None:
        return f"{module_name}:{name}", None
    depth = module_name.count(".") + (Path(source).name == "__init__.py")
    root = Path(source).resolve().parents[depth]
    return f"{module_name}:{name}", root


@contextlib.contextmanager
def _children_import_from(folders: list[Path]) -> Iterator[None]:
    """For the run, children (and this process) also import from ``folders``, after
    everything they import from already (the project's packages still win)."""
    saved = os.environ.get("PYTHONPATH")
    added = [str(folder) for folder in folders if str(folder) not in sys.path]
    if folders:
        os.environ["PYTHONPATH"] = os.pathsep.join(
            filter(None, [saved, *(str(folder) for folder in folders)]))
    sys.path.extend(added)
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = saved
        for folder in added:
            sys.path.remove(folder)


def run(problems: str | Callable[..., Problem] | Sequence[str | Callable[..., Problem]] = (),
        *, cases: Sequence[str] = (), adapters: Sequence[str] = DEFAULT_ADAPTERS,
        levels: Sequence[int] | None = None, params: dict | None = None,
        report_dir: str | Path = "femcheck-report", cache_dir: str | Path | None = None,
        baseline_dir: str | Path | None = None, update_baselines: bool = False,
        use_cache: bool = True, timeout: float = 600.0, n_ranks: int = 1,
        options: dict | None = None, fit_levels: int | None = None,
        quiet: bool = True) -> Result:
    """Run factories of Problems (and built-in ``cases``) through ``adapters``, as
    ``femcheck run`` does: isolated, cached, checked, reported.

    problems: a factory (a module-level function ``f(level, **params) -> Problem``), its
        ``module:function`` spec, or a list of them; each is solved at every one of
        ``levels`` (default [0]; a built-in case's own levels when None).
    baseline_dir: where the baselines live (``<label>.json``; the label is the factory's
        function name). Default: ``baselines/`` beside the first factory's module, or the
        project's baselines/ for built-in cases only.
    report_dir: the report folder (replaced whole). The other keywords are ``femcheck
        run``'s options (``options``: adapter name -> its options, e.g. {"solver": "cg"}).
    """
    from femcheck.harness import run_suite
    from femcheck.runner import Selection, check_case_labels

    if isinstance(problems, (str, bytes)) or callable(problems):
        problems = [problems]
    specs = [factory_spec(factory) for factory in problems]
    folders = list(dict.fromkeys(folder for _, folder in specs if folder is not None))
    if levels is None and specs:
        levels = [0]
    selection = Selection(cases=list(cases), adapters=list(adapters),
                          levels=None if levels is None else [int(level) for level in levels],
                          n_ranks=n_ranks, timeout=timeout, options=dict(options or {}),
                          params=dict(params or {}), factories=[spec for spec, _ in specs])
    check_case_labels(selection)
    with _children_import_from(folders):
        if baseline_dir is None and specs:
            baseline_dir = _module_folder(specs[0][0]) / "baselines"
        result, index = run_suite(selection, report_dir=Path(report_dir),
                                  cache_dir=None if cache_dir is None else Path(cache_dir),
                                  baseline_dir=None if baseline_dir is None else Path(baseline_dir),
                                  use_cache=use_cache, update_baselines=update_baselines,
                                  quiet=quiet, fit_levels=fit_levels)
    return Result(result, index)


@dataclass
class DynamicsResult:
    """A finished dynamics cross-check: its tables as DataFrames, the verdict and the report
    folder. ``check`` is femcheck.dynamics_crosscheck's own record of it."""

    check: object  # femcheck.dynamics_crosscheck.DynamicsCheck
    report: Path

    @property
    def matrices(self) -> pd.DataFrame:
        """One row per scene × framework × matrix (K, M, lumped M, C, f): the max-norm
        relative difference to the oracle's."""
        return self.check.tables["matrices"]

    @property
    def trajectories(self) -> pd.DataFrame:
        """One row per scene × level × framework: probe and energy differences over time
        to the oracle's, their tolerance, ``agrees``."""
        return self.check.tables["trajectories"]

    @property
    def frequencies(self) -> pd.DataFrame:
        """One row per level × framework × mode: ω, its difference to the oracle's,
        ``agrees``."""
        return self.check.tables["frequencies"]

    @property
    def limits(self) -> pd.DataFrame:
        """The frequencies' Richardson limits against beam theory (a built-in case with
        three levels or more; empty otherwise)."""
        return self.check.tables.get("frequency_limits", pd.DataFrame())

    @property
    def passed(self) -> bool:
        """No trajectory, frequency or Richardson limit disagrees beyond its tolerance."""
        return self.check.passed


def dynamics(case_file: str | Path | None = None, *, case: str = "slender_cantilever",
             levels: Sequence[int] | None = None, adapters: Sequence[str] | None = None,
             modes: int = 3, params: dict | None = None,
             report_dir: str | Path = "femcheck-dynamics-report") -> DynamicsResult:
    """Cross-check the frameworks' dynamics against the oracle's, as ``femcheck dynamics``.

    Without ``case_file``: every framework's K, M, C and f on the built-in scenes, one
    integrator's trajectories on them, and the natural frequencies of ``case`` (with
    ``params``) at ``levels`` (default 0, 1, 2, 3). With ``case_file`` (a case file with a
    ``[dynamics]`` table): its matrices, trajectory and frequencies at ``levels`` (default
    all of its levels). adapters: the frameworks besides the oracle (default: every
    available one that assembles its own matrices). report_dir: the report folder
    (replaced whole). Raises femcheck.usage.UsageError naming a bad case, level,
    parameter, framework or case-file key.
    """
    from femcheck import dynamics_crosscheck
    from femcheck.run_report.staging import publish_report_folder, stage_report_folder

    folder = Path(report_dir)
    staging = stage_report_folder(folder)  # an unusable folder fails before any solve
    try:
        if case_file is not None:
            check = dynamics_crosscheck.check_case_file(case_file, levels, adapters, modes)
        else:
            check = dynamics_crosscheck.check_case(case, levels, adapters, modes, params)
        dynamics_crosscheck.write_report(check, staging)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    publish_report_folder(staging, folder)
    return DynamicsResult(check, folder / "index.md")


def _module_folder(spec: str) -> Path:
    import importlib

    module = importlib.import_module(spec.partition(":")[0])
    return Path(module.__file__).resolve().parent


__all__ = ["BodyForce", "DEFAULT_ADAPTERS", "Dirichlet", "DynamicsResult", "ExactSolution",
           "Material", "Mesh", "PointLoad", "Probe", "Problem", "Result", "Tolerance", "Traction",
           "dynamics", "factory_spec", "nodal_values", "problem", "run"]
