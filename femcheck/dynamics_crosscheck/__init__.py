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
from pathlib import Path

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


def run(args: argparse.Namespace) -> int:
    """Print the matrix, trajectory and frequency tables and write them as a report.

    Exit status 1 when a trajectory or a frequency disagrees beyond its tolerance.
    """
    from femcheck.rendering import Section
    from femcheck.usage import UsageError, parse_levels, parse_params

    if getattr(args, "case_file", None) is not None:
        return run_case_file(args)
    levels = tuple(parse_levels("0,1,2,3" if args.levels is None else args.levels))
    params = parse_params(args.param)
    if args.modes < 1:
        raise UsageError(f"--modes must be at least 1, got {args.modes}")
    _check_case(args.case, levels[0], params)
    frameworks = _frameworks(args)
    missing = _left_out(frameworks)
    matrices = pd.concat([matrix_comparison(scene.problem, scene.damping or (20.0, 0.35),
                                            frameworks[1:])
                          for scene in (factory() for factory in SCENES.values())])
    trajectories = trajectory_comparison(frameworks=frameworks)
    frequencies_ = frequency_table(levels, frameworks, args.modes, case=args.case,
                                   params=params)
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
        Section(f"Natural frequencies of {args.case} (consistent mass)", [frequencies_]),
        Section("Richardson limits of the frequencies against beam theory (Timoshenko: "
                f"κ = 5/6, within {TIMOSHENKO_BAND:.1%}; Euler–Bernoulli: the slender limit)",
                [limits] if not limits.empty else ["fewer than three levels: no limit"]),
    ]
    tables = {"matrices": matrices, "frequency_limits": limits}
    return _write_report(args, TITLE, sections, tables, trajectories, frequencies_, args.case,
                         disagreements)


def run_case_file(args: argparse.Namespace) -> int:
    """``femcheck dynamics --case-file FILE``: the file's matrices, trajectories and lowest
    ``--modes`` natural frequencies at each of its levels, every framework against the
    oracle; exit status 1 on a disagreement."""
    from femcheck.cases.mesh_file import case_file_levels
    from femcheck.cases.registry import CaseError
    from femcheck.rendering import Section
    from femcheck.usage import UsageError, parse_levels

    from .scenes import case_file_scene

    path = args.case_file
    try:
        available = case_file_levels(path)
        levels = available if args.levels is None else tuple(parse_levels(args.levels))
        unknown = sorted(set(levels) - set(available))
        if unknown:
            raise UsageError(f"--levels {args.levels}: {unknown} not levels of {path} (its "
                             f"levels: {list(available)})")
        scenes = [case_file_scene(path, level) for level in levels]
    except CaseError as error:
        raise UsageError(str(error)) from None
    if args.modes < 1:
        raise UsageError(f"--modes must be at least 1, got {args.modes}")
    frameworks = _frameworks(args)
    missing = _left_out(frameworks)
    matrices = pd.concat([matrix_comparison(_peak_problem(scene), scene.damping or (20.0, 0.35),
                                            frameworks[1:]).assign(case=scene.name)
                          for scene in scenes])
    try:
        trajectories = trajectory_comparison(tuple(scenes), frameworks)
    except FloatingPointError as error:  # the oracle's own integration diverged: the input
        raise UsageError(f"{path}: dynamics.dt: {error}") from None
    frequencies_ = frequency_table(levels, frameworks, args.modes, case="mesh_file",
                                   params={"path": str(path.resolve()), "time": 0.0})
    disagreements = int((~trajectories["agrees"]).sum() + (~frequencies_["agrees"]).sum())
    first = scenes[0]
    loads = ("its loads vary in time (fields of x and t): every framework assembles the same "
             f"nodal fields at each step, through {first.loads_in_time.rank} load "
             "field(s) (femcheck.dynamics_crosscheck.load_basis)"
             if first.loads_in_time is not None else "its loads are constant in time")
    title = f"{TITLE}: {path.name}"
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
    return _write_report(args, title, sections, {"matrices": matrices}, trajectories,
                         frequencies_, first.name, disagreements)


def _verdict(disagreements: int):
    """The report's first line: PASS, or FAIL with the number of comparisons that failed."""
    from femcheck.rendering import Verdict

    return Verdict("PASS: every framework agrees with the oracle" if not disagreements
                   else f"FAIL: {disagreements} comparisons beyond their tolerance",
                   failed=bool(disagreements))


def _write_report(args: argparse.Namespace, title: str, sections: list,
                  tables: dict[str, pd.DataFrame], trajectories: pd.DataFrame,
                  frequencies_: pd.DataFrame, case: str, disagreements: int) -> int:
    """Print the page, write it with its CSV tables (``tables`` beside the trajectories and
    frequencies, by file stem) and junit.xml; the exit status (1 on a disagreement)."""
    from femcheck.rendering import render_markdown, write_page
    from femcheck.usage import EXIT_FAIL, EXIT_PASS

    print(render_markdown(title, sections))
    folder = args.report_dir or Path("reports") / time.strftime("dynamics-%Y%m%d-%H%M%S")
    write_page(folder, title, sections)
    tables = {**tables, "trajectories": trajectories, "frequencies": frequencies_}
    for stem, table in tables.items():
        table.to_csv(folder / f"{stem}.csv", index=False)
    write_dynamics_junit(trajectories, frequencies_, folder / "junit.xml", case=case)
    print(f"\nreport: {folder / 'index.html'}")
    return EXIT_FAIL if disagreements else EXIT_PASS


def _frameworks(args: argparse.Namespace) -> tuple[str, ...]:
    """The oracle and the available frameworks (those of --adapters, if given)."""
    from femcheck.usage import UsageError, split_list

    chosen = split_list(getattr(args, "adapters", None), "--adapters")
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


__all__ = ["add_arguments", "run", "run_case_file", "write_dynamics_junit"]
