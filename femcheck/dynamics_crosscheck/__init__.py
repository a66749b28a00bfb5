"""``femcheck dynamics``: every framework's dynamics against the oracle's.

Every framework assembles its own K, M (consistent and lumped), C and f; then

- ``matrix_comparison``: each framework's matrices against the oracle's, max-norm relative
  (identical discretisation, exact integration: round-off only);
- ``integration``: the oracle's Euler loop (``reference.dynamics.simulate_system``) on any
  framework's matrices, so one integrator runs on all of them; ``trajectories`` compares
  the probe and the energies over time on the ``scenes`` (the slides' Report #5 block, a
  2D and a 3D cantilever released from their static deflection);
- ``frequencies``: the lowest ω of K φ = ω² M φ by each framework's own eigen solution
  on a case's levels (``--case``, ``--levels``, ``--param``, ``--modes``), against the
  oracle (within ``frequency_tolerance``, the eigenproblem's round-off), and for the
  slender cantilever the Richardson limit of the levels against Timoshenko beam theory
  (``timoshenko_beam``, κ = 5/6; within ``TIMOSHENKO_BAND``, inconclusive within it
  widened by the finest level's GCI) and Euler–Bernoulli's (the
  slender limit, reported).

With ``--case-file FILE`` (a case file with a ``[dynamics]`` table, docs/case-files.md)
the run is that file's instead: at each of its levels (or ``--levels``), each framework's
matrices against the oracle's, and its trajectory (the file's integrator, mass, damping,
initial state and loads of x and t, each framework assembling the same nodal fields at
every step) against the oracle's, and its lowest ``--modes`` natural frequencies.

Exit status 1 when a trajectory or a frequency disagrees beyond its tolerance.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import pandas as pd

from .frequencies import (
    DISAGREES,
    INCONCLUSIVE,
    TIMOSHENKO_BAND,
    frequency_limits,
    frequency_table,
)
from .matrix_comparison import FRAMEWORKS, available_frameworks, matrix_comparison
from .scenes import SCENES
from .trajectories import trajectory_comparison


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``femcheck dynamics``."""
    parser.add_argument("--case", default="slender_cantilever",
                        help="the case of the frequency table (a built-in case)")
    parser.add_argument("--levels", default=None,
                        help="comma-separated levels of the frequency table (three or more "
                             "give the Richardson limit; default 0,1,2,3), or of --case-file "
                             "(default: all of its levels)")
    parser.add_argument("--adapters", default=None, metavar="A,B",
                        help="comma-separated frameworks besides the oracle (default: every "
                             "available one that assembles its own matrices)")
    parser.add_argument("--case-file", type=Path, metavar="FILE",
                        help="a case file with a [dynamics] table: its motion on every "
                             "framework, in place of the built-in scenes")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="a parameter of the case (repeatable), as for run")
    parser.add_argument("--modes", type=int, default=3, help="the number of modes")
    parser.add_argument("--report-dir", type=Path,
                        help="report folder (default: reports/dynamics-<timestamp>)")


TITLE = "Dynamics cross-checks"


@dataclass(frozen=True)
class DynamicsCheck:
    """One dynamics cross-check: its report page, its tables and its verdict.

    tables: "matrices", "trajectories", "frequencies" (and, for a built-in case,
    "frequency_limits"), written as CSV by file stem; case: the frequency table's case,
    named in the JUnit XML.
    """

    title: str
    sections: list
    tables: dict[str, pd.DataFrame]
    disagreements: int
    case: str

    @property
    def passed(self) -> bool:
        return not self.disagreements


def run(args: argparse.Namespace) -> int:
    """Print the matrix, trajectory and frequency tables and write them as a report.

    Exit status 1 when a trajectory or a frequency disagrees beyond its tolerance.
    """
    from femcheck.usage import parse_levels, parse_params, split_list

    if getattr(args, "case_file", None) is not None:
        return run_case_file(args)
    check = check_case(args.case, None if args.levels is None else parse_levels(args.levels),
                       split_list(args.adapters, "--adapters"), args.modes,
                       parse_params(args.param))
    return _report_status(check, args.report_dir)


def run_case_file(args: argparse.Namespace) -> int:
    """``femcheck dynamics --case-file FILE``: the file's matrices, trajectories and lowest
    ``--modes`` natural frequencies at each of its levels, every framework against the
    oracle; exit status 1 on a disagreement."""
    from femcheck.usage import parse_levels, split_list

    check = check_case_file(args.case_file,
                            None if args.levels is None else parse_levels(args.levels),
                            split_list(args.adapters, "--adapters"), args.modes)
    return _report_status(check, args.report_dir)


def check_case(case: str = "slender_cantilever", levels: Sequence[int] | None = None,
               adapters: Sequence[str] | None = None, modes: int = 3,
               params: dict | None = None) -> DynamicsCheck:
    """The built-in scenes' matrices and trajectories, and the frequency table of ``case``
    at ``levels`` (default 0, 1, 2, 3; three or more give the Richardson limits).

    adapters: the frameworks besides the oracle (default: every available one that
    assembles its own matrices). Raises UsageError naming a bad case, parameter, framework
    or ``modes``.
    """
    from femcheck.rendering import Section
    from femcheck.usage import UsageError

    levels = (0, 1, 2, 3) if levels is None else tuple(levels)
    params = dict(params or {})
    if modes < 1:
        raise UsageError(f"--modes must be at least 1, got {modes}")
    _check_case(case, levels[0], params)
    frameworks = select_frameworks(adapters)
    missing = _left_out(frameworks)
    matrices = pd.concat([matrix_comparison(scene.problem, scene.damping or (20.0, 0.35),
                                            frameworks[1:])
                          for scene in (factory() for factory in SCENES.values())])
    trajectories = trajectory_comparison(frameworks=frameworks)
    frequencies_ = frequency_table(levels, frameworks, modes, case=case, params=params)
    limits = frequency_limits(frequencies_)
    verdicts = limits.get("timoshenko_verdict", pd.Series(dtype=object))
    disagreements = int((~trajectories["agrees"]).sum() + (~frequencies_["agrees"]).sum()
                        + (verdicts == DISAGREES).sum())
    inconclusive = int((verdicts == INCONCLUSIVE).sum())
    matrix_table = matrices.pivot_table(index=["case", "framework"], columns="matrix",
                                        values="difference", sort=False).reset_index()
    sections = [
        Section("", [_verdict(disagreements)] + missing + (
            [f"{inconclusive} Richardson limits outside the {TIMOSHENKO_BAND:.1%} band "
             "around Timoshenko but within it widened by their finest level's GCI: "
             "inconclusive, not counted as failures (finer --levels decide)"]
            if inconclusive else [])),
        Section("Matrices against the oracle's (max-norm relative difference)", [matrix_table]),
        Section("Trajectories (implicit Euler, consistent mass; max over time)",
                [trajectories.drop(columns=["probe_max", "energy_max"])]),
        Section(f"Natural frequencies of {case} (consistent mass)", [frequencies_]),
        Section("Richardson limits of the frequencies against beam theory (Timoshenko: "
                f"κ = 5/6, within {TIMOSHENKO_BAND:.1%}; Euler–Bernoulli: the slender limit)",
                [limits] if not limits.empty else ["fewer than three levels: no limit"]),
    ]
    tables = {"matrices": matrices, "frequency_limits": limits, "trajectories": trajectories,
              "frequencies": frequencies_}
    return DynamicsCheck(TITLE, sections, tables, disagreements, case)


def check_case_file(path: str | Path, levels: Sequence[int] | None = None,
                    adapters: Sequence[str] | None = None, modes: int = 3) -> DynamicsCheck:
    """A case file with a ``[dynamics]`` table (docs/case-files.md) at ``levels`` (default:
    all of its levels): each framework's matrices, trajectory and lowest ``modes`` natural
    frequencies against the oracle's (``adapters``: as for ``check_case``). Raises
    UsageError naming a bad level, key, framework or dt."""
    from femcheck.cases.mesh_file import case_file_levels
    from femcheck.cases.registry import CaseError
    from femcheck.rendering import Section
    from femcheck.usage import UsageError

    from .scenes import case_file_scene

    path = Path(path)
    try:
        available = case_file_levels(path)
        levels = available if levels is None else tuple(levels)
        unknown = sorted(set(levels) - set(available))
        if unknown:
            raise UsageError(f"--levels {','.join(map(str, levels))}: {unknown} not levels "
                             f"of {path} (its levels: {list(available)})")
        scenes = [case_file_scene(path, level) for level in levels]
    except CaseError as error:
        raise UsageError(str(error)) from None
    if modes < 1:
        raise UsageError(f"--modes must be at least 1, got {modes}")
    frameworks = select_frameworks(adapters)
    missing = _left_out(frameworks)
    matrices = pd.concat([matrix_comparison(_peak_problem(scene), scene.damping or (20.0, 0.35),
                                            frameworks[1:]).assign(case=scene.name)
                          for scene in scenes])
    try:
        trajectories = trajectory_comparison(tuple(scenes), frameworks)
    except FloatingPointError as error:  # the oracle's own integration diverged: the input
        raise UsageError(f"{path}: dynamics.dt: {error}") from None
    frequencies_ = frequency_table(levels, frameworks, modes, case="mesh_file",
                                   params={"path": str(path.resolve()), "time": 0.0})
    disagreements = int((~trajectories["agrees"]).sum() + (~frequencies_["agrees"]).sum())
    first = scenes[0]
    loads = ("its loads vary in time (fields of x and t): every framework assembles the same "
             f"nodal fields at each step, through {first.loads_in_time.rank} load "
             "field(s) (femcheck.dynamics_crosscheck.load_basis)"
             if first.loads_in_time is not None else "its loads are constant in time")
    sections = [
        Section("", [_verdict(disagreements),
                     f"{first.method}, {first.mass} mass, dt = {first.dt:g}, "
                     f"{first.n_steps} steps (t_end = {first.t_end:g}), damping "
                     f"{first.damping or 'none'}; {loads}."]
                + missing),
        Section("Matrices against the oracle's (max-norm relative difference; f at the "
                "step of the largest load)",
                [matrices.pivot_table(index=["case", "level", "framework"], columns="matrix",
                                      values="difference", sort=False).reset_index()]),
        Section(f"Trajectories of probe {first.probe} (max over time)",
                [trajectories.drop(columns=["probe_max", "energy_max"])]),
        Section(f"Natural frequencies of {path.name} (consistent mass, each framework's own "
                "eigen solution)", [frequencies_]),
    ]
    tables = {"matrices": matrices, "trajectories": trajectories, "frequencies": frequencies_}
    return DynamicsCheck(f"{TITLE}: {path.name}", sections, tables, disagreements, first.name)


def _verdict(disagreements: int):
    """The report's first line: PASS, or FAIL with the number of comparisons that failed."""
    from femcheck.rendering import Verdict

    return Verdict("PASS: every framework agrees with the oracle" if not disagreements
                   else f"FAIL: {disagreements} comparisons beyond their tolerance",
                   failed=bool(disagreements))


def write_report(check: DynamicsCheck, folder: Path) -> Path:
    """Write the page (index.md, index.html), its CSV tables by file stem and junit.xml
    into ``folder``; the path of index.html."""
    from femcheck.rendering import write_page

    write_page(folder, check.title, check.sections)
    for stem, table in check.tables.items():
        table.to_csv(folder / f"{stem}.csv", index=False)
    write_dynamics_junit(check.tables["trajectories"], check.tables["frequencies"],
                         folder / "junit.xml", case=check.case)
    return folder / "index.html"


def _report_status(check: DynamicsCheck, report_dir: Path | None) -> int:
    """The command's end: print the page, write the report; 1 on a disagreement."""
    from femcheck.rendering import render_markdown
    from femcheck.usage import EXIT_FAIL, EXIT_PASS

    print(render_markdown(check.title, check.sections))
    folder = report_dir or Path("reports") / time.strftime("dynamics-%Y%m%d-%H%M%S")
    print(f"\nreport: {write_report(check, folder)}")
    return EXIT_PASS if check.passed else EXIT_FAIL


def select_frameworks(chosen: Sequence[str] | None) -> tuple[str, ...]:
    """The oracle and the available frameworks (those ``chosen``, if given); UsageError
    naming a framework that assembles no matrices here."""
    from femcheck.usage import UsageError

    if chosen is not None:
        unknown = sorted(set(chosen) - set(FRAMEWORKS))
        if unknown:
            raise UsageError(f"--adapters: {', '.join(unknown)} assemble no matrices here; "
                             f"valid: {', '.join(FRAMEWORKS)}")
    available = available_frameworks()
    return tuple(name for name in available
                 if name == FRAMEWORKS[0] or chosen is None or name in chosen)


def _left_out(frameworks: tuple[str, ...]) -> list[str]:
    """The report's lines on the frameworks not run: not available here, or not chosen."""
    available = available_frameworks()
    absent = sorted(set(FRAMEWORKS) - set(available))
    unchosen = sorted(set(available) - set(frameworks))
    return ([f"Not available here (left out): {', '.join(absent)}"] if absent else []) + (
        [f"Not chosen (--adapters): {', '.join(unchosen)}"] if unchosen else [])


def _peak_problem(scene):
    """The scene's Problem with its loads at the step where they are largest."""
    if scene.loads_in_time is None:
        return scene.problem
    return scene.loads_at(scene.loads_in_time.peak_step * scene.dt)


def write_dynamics_junit(trajectories: pd.DataFrame, frequencies_: pd.DataFrame,
                         path: Path, case: str = "slender_cantilever") -> Path:
    """junit.xml: a test case per trajectory (scene/level/framework) and per frequency
    (case/level/framework/mode, ``case`` that of the frequency table), a failure where it
    disagrees."""
    from femcheck.junit_xml import table_cases, write_junit_file

    named = frequencies_.assign(case=case, level=frequencies_["level"].map(
        "L{}".format), mode=frequencies_["mode"].map("mode {}".format))
    cases = (table_cases(trajectories.assign(level=trajectories["level"].map("L{}".format)),
                         "dynamics/trajectories", ["case", "level", "framework"], "agrees",
                         "seconds")
             + table_cases(named, "dynamics/frequencies", ["case", "level", "framework", "mode"],
                           "agrees"))
    return write_junit_file(cases, path, "femcheck dynamics")


def _check_case(case: str, level: int, params: dict) -> None:
    """The case builds at the coarsest level with these parameters, else a usage error."""
    from femcheck import cases
    from femcheck.usage import UsageError

    try:
        cases.build(case, level, **params)
    except Exception as error:  # a builder handed a wrong parameter raises anything
        raise UsageError(f"--case {case} (level {level}): {error}") from None


__all__ = ["DynamicsCheck", "add_arguments", "check_case", "check_case_file", "run",
           "run_case_file", "select_frameworks", "write_dynamics_junit", "write_report"]
