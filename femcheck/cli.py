"""The femcheck command: list cases and adapters, run a selection, write the report.

Exit status: 0 when every check passes, 1 when a check fails, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import os
import signal
import sys
import time
import warnings
from pathlib import Path

from femcheck.faults import Interrupted, UnusableFolder, interrupts_raised
from femcheck.usage import (
    EXIT_FAIL,
    EXIT_PASS,
    EXIT_USAGE,
    UsageError,
    parse_levels,
    parse_params,
    split_list,
)

DESCRIPTION = """\
femcheck cross-checks finite element frameworks (scikit-fem, FEniCSx) against a
hand-written P1 linear-elasticity oracle, on identical meshes, and writes a report.

Start with:
  femcheck list                         the cases and adapters (and which run here)
  femcheck run                          the default suite: every case, every adapter
  femcheck run --cases cantilever --adapters reference,skfem --levels 2,3,4
  femcheck run --case-file my_case.toml  a problem loaded from a mesh file
  femcheck run --problem plates:plate   a problem built in Python (docs/api.md)

The report goes to reports/<timestamp>/ (index.html, index.md, CSV/JSON, VTU, JUnit).
Exit status: 0 every check passed, 1 a check failed, 2 usage error.
"""


# Further commands, each a module with add_arguments(parser) and run(args) -> exit status.
EXTRA_COMMANDS = {
    "bench": ("femcheck.work_precision",
              "work-precision benchmark: error against run time per adapter and solver"),
    "stress": ("femcheck.stress",
               "numerical-stability stress tests: time steps, locking, conditioning, scaling"),
    "dynamics": ("femcheck.dynamics_crosscheck",
                 "dynamics cross-checks: M, K, C, trajectories and natural frequencies"),
    "init": ("femcheck.starter_case",
             "write a commented case file and its meshes to edit (docs/case-files.md)"),
}


def check_problems_build(case_names: list[str], levels: list[int] | None, params: dict,
                         case_files: list[str]) -> dict:
    """Build each selected case once (at its coarsest level) and each case file, before any
    solve: an invalid case file or parameter is a usage error reported once, not a failure
    of every adapter. Returns the built Problems by ``runner.spec_key``, for the run to use
    instead of building them again.
    """
    from femcheck import cases
    from femcheck.contracts.problem import build_problem
    from femcheck.runner import file_spec, problem_spec, spec_key

    built = {}
    for name in case_names:
        level = min(levels if levels is not None else cases.CASES[name].levels or (0,))
        spec = problem_spec(name, level, params)
        try:
            built[spec_key(spec)] = build_problem(spec)
        except Exception as error:  # a builder handed a wrong parameter type raises anything
            raise UsageError(f"case {name} (level {level}"
                             + (f", --param {_format_params(params)}" if params else "")
                             + f"): {_input_error(error)}") from None
    from femcheck.runner import case_file_levels

    for path in case_files:
        spec = file_spec(path, case_file_levels(path)[0])
        try:
            built[spec_key(spec)] = build_problem(spec)
        except Exception as error:  # a CaseFileError's message starts with its file already
            named = getattr(error, "path", None) is not None
            where = "" if named else f"--case-file {path}: "
            raise UsageError(where + _input_error(error)) from None
    return built


def check_factories_build(factories: list[str], levels: list[int] | None,
                          params: dict) -> dict:
    """Each ``--problem module:function``: the module imports (from the current directory,
    then PYTHONPATH, as the isolated children do), has that function, and it builds a valid
    Problem at the first level; else a usage error naming the module or function. Returns
    the built Problems by ``runner.spec_key``, as ``check_problems_build`` does."""
    import importlib

    from femcheck.contracts.problem import build_problem
    from femcheck.runner import factory_problem_spec, spec_key

    if os.getcwd() not in sys.path and "" not in sys.path:  # the children's PYTHONPATH has it
        sys.path.append(os.getcwd())
    built = {}
    for factory in factories:
        module_name, _, function_name = factory.partition(":")
        if not module_name or not function_name:
            raise UsageError(f"--problem {factory}: expected module:function (a function "
                             "f(level, **params) returning a Problem)")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            if error.name != module_name.partition(".")[0] and error.name != module_name:
                raise UsageError(f"--problem {factory}: importing module {module_name!r} "
                                 f"failed: {_input_error(error)}") from None
            raise UsageError(f"--problem {factory}: no module {module_name!r} (looked up in "
                             "the current directory, then on PYTHONPATH)") from None
        except Exception as error:  # the user's module raising anything at import
            raise UsageError(f"--problem {factory}: importing module {module_name!r} failed: "
                             f"{_input_error(error)}") from None
        if not callable(getattr(module, function_name, None)):
            raise UsageError(f"--problem {factory}: module {module_name!r} has no function "
                             f"{function_name!r}")
        level = min(levels) if levels else 0
        spec = factory_problem_spec(factory, level, params)
        try:
            built[spec_key(spec)] = build_problem(spec)
        except Exception as error:
            raise UsageError(f"--problem {factory} (level {level}): {_input_error(error)}"
                             ) from None
    return built


def _input_error(error: Exception) -> str:
    """An input error's own message; any other exception also names its type."""
    from femcheck.cases import CaseError
    from femcheck.contracts.validation import ProblemError

    if isinstance(error, (CaseError, ProblemError)):
        return str(error)
    return f"{type(error).__name__}: {error}"


def _format_params(params: dict) -> str:
    return " ".join(f"{key}={value}" for key, value in params.items())


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Adds "(default: …)" to an option's help only when it has a real default and its help
    does not already say what the default is (argparse's own formatter printed
    "(default: every case) (default: None)")."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ("default" in text or action.default in (None, False, [], argparse.SUPPRESS)
                or action.option_strings == []):
            return text
        return f"{text} (default: %(default)s)"


class VersionAction(argparse.Action):
    """``--version``: femcheck's version and git commit (asked of git only when wanted)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from femcheck.environment import femcheck_version

        print(femcheck_version())
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; given the ``command`` being run, the other commands'
    modules are not imported (``femcheck.work_precision`` alone takes a second): they are
    listed by name and summary only."""
    parser = argparse.ArgumentParser(prog="femcheck", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action=VersionAction,
                        help="femcheck's version and git commit, then exit")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    commands.add_parser("list", help="list the cases and the adapters (capabilities, availability)")

    run = commands.add_parser("run", help="run a selection and write the report",
                              formatter_class=DefaultsHelpFormatter)
    run.add_argument("--cases", help="comma-separated case names (default: every built-in case)")
    run.add_argument("--case-file", action="append", default=[], metavar="FILE",
                     help="a case loaded from a mesh file description, TOML or JSON "
                     "(repeatable; see docs/case-files.md)")
    run.add_argument("--problem", action="append", default=[], metavar="MODULE:FUNCTION",
                     help="a Problem built in Python: f(level, **params) returning a "
                     "femcheck.api Problem, imported from the current directory or PYTHONPATH "
                     "(repeatable; see docs/api.md)")
    run.add_argument("--adapters", help="comma-separated adapter names, or 'module:Class' of your "
                     "own, imported from the current directory, then PYTHONPATH (default: every "
                     "adapter)")
    run.add_argument("--levels",
                     help="comma-separated refinement levels (default: each case's own)")
    run.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                     help="a case parameter applied to every selected case (repeatable)")
    run.add_argument("--solver", help="solver for every adapter: direct, iterative (CG + AMG) or "
                     "auto (by problem size)")
    run.add_argument("--ranks", type=int, default=1,
                     help="MPI ranks for adapters that run under mpirun")
    run.add_argument("--timeout", type=float, default=600.0,
                     help="seconds before one adapter run is killed")
    run.add_argument("--jobs", type=int, metavar="N",
                     help="solves side by side, an MPI run counting its ranks (default: the "
                     "number of cores; with --scheduler, give the cluster's worker threads)")
    run.add_argument("--workers", choices=("warm", "fresh"), default="warm",
                     help="warm: one long-lived isolated worker per adapter (and rank count); "
                     "fresh: a new process per solve")
    run.add_argument("--scheduler", metavar="ADDRESS",
                     help="solve on a Dask cluster: 'local' (a LocalCluster of --jobs workers "
                     "here) or a scheduler address such as tcp://host:8786 (docs/cluster.md)")
    run.add_argument("--fit-levels", type=int, metavar="N",
                     help="fit observed convergence orders on the finest N levels (default: the "
                     "levels in the asymptotic range, whose level-to-level rates settled)")
    run.add_argument("--report-dir", type=Path,
                     help="report folder (default: reports/<timestamp>)")
    run.add_argument("--baseline-dir", type=Path,
                     help="where baselines are stored (default: baselines/)")
    run.add_argument("--cache-dir", type=Path, help="where solved results (and, in plots/, report "
                     "plots) are cached (default: .cache/results/)")
    run.add_argument("--no-cache", action="store_true",
                     help="solve again even when an unchanged result is cached")
    run.add_argument("--update-baselines", action="store_true",
                     help="rewrite the stored baselines from this run instead of checking against "
                     "them")
    run.add_argument("--quiet", action="store_true", help="no progress output")

    for name, (module, summary) in EXTRA_COMMANDS.items():
        if command is not None and command != name:
            commands.add_parser(name, help=summary)  # parsed only when it is the command
            continue
        try:
            extra = importlib.import_module(module)
        except ModuleNotFoundError as error:
            if error.name != module:
                raise
            continue  # not built yet: not offered
        extra.add_arguments(commands.add_parser(name, help=summary,
                                                  formatter_class=DefaultsHelpFormatter))
    return parser


def command_list() -> int:
    from femcheck import cases
    from femcheck.adapters import ADAPTERS, get_adapter

    print("Cases:")
    for name, info in cases.CASES.items():
        exact = "exact solution" if info.has_exact else "no exact solution"
        levels = (f"default levels {','.join(map(str, info.levels))}" if info.levels
                  else "not in the default suite")
        dims = f"{info.dims}D" if info.dims else "2D or 3D, as the file says"  # mesh_file: 0
        print(f"  {name:16s} {info.description}\n{'':18s}[{dims}; {levels}; {exact}]")
    print("\nAdapters:")
    for name in ADAPTERS:
        adapter = get_adapter(name)
        available, why = adapter.available()
        state = "available" if available else f"NOT available: {why}"
        capabilities = ", ".join(sorted(adapter.capabilities))
        print(f"  {name:10s} {state}\n             capabilities: {capabilities}")
    return EXIT_PASS


@interrupts_raised()  # SIGTERM unwinds the run from the first child started (the import check) on
def command_run(args: argparse.Namespace) -> int:
    started = time.perf_counter()  # the run's wall time counts building and validating too
    from femcheck import cases
    from femcheck.adapters import ADAPTERS
    from femcheck.harness import run_suite
    from femcheck.runner import (
        Selection,
        check_case_labels,
        prewarmed_backend,
        probe_availability,
    )

    try:
        case_names = split_list(args.cases, "--cases")
    except UsageError as error:
        raise UsageError(f"{error}; valid: {', '.join(cases.CASES)}") from None
    if case_names is None:
        case_names = ([] if args.case_file or args.problem
                      else [name for name, info in cases.CASES.items() if info.levels])
    unknown = [c for c in case_names if c not in cases.CASES]
    if unknown:
        raise UsageError(f"unknown case(s) {', '.join(unknown)}; valid: {', '.join(cases.CASES)}")
    from_file = [c for c in case_names if cases.CASES[c].required]
    if from_file:
        needs = "; ".join(f"{c} needs {', '.join(cases.CASES[c].required)}" for c in from_file)
        hint = " (give the file with --case-file FILE)" if "mesh_file" in from_file else ""
        raise UsageError(f"case(s) {', '.join(from_file)} cannot run from --cases alone: "
                         f"{needs}{hint}")
    for path in args.case_file:
        if not Path(path).is_file():
            raise UsageError(f"--case-file {path}: no such file")
    if len({Path(path).resolve() for path in args.case_file}) < len(args.case_file):
        raise UsageError(f"--case-file: a file is given twice in {args.case_file}")
    adapter_names = split_list(args.adapters, "--adapters") or list(ADAPTERS)
    unknown = [a for a in adapter_names if a not in ADAPTERS and ":" not in a]
    if unknown:
        raise UsageError(f"unknown adapter(s) {', '.join(unknown)}; valid: {', '.join(ADAPTERS)} "
                         "or a 'module:Class' import string of your own adapter")
    if "reference" not in adapter_names:
        print("femcheck: note: without the reference adapter there is no oracle to compare with",
              file=sys.stderr)
    levels = parse_levels(args.levels)
    if args.fit_levels is not None and args.fit_levels < 2:
        raise UsageError("--fit-levels needs at least 2 levels to fit a slope")
    if args.ranks < 1:
        raise UsageError("--ranks must be at least 1")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f"--timeout must be a finite number of seconds > 0, got {args.timeout!r}")
    if args.solver not in (None, "direct", "iterative", "auto"):
        raise UsageError(f"--solver must be direct, iterative or auto, got {args.solver!r}")
    options = {name: {"solver": args.solver} for name in adapter_names} if args.solver else {}
    jobs = check_jobs(args.jobs, args.scheduler)
    params = parse_params(args.param)
    selection = Selection(cases=case_names, adapters=adapter_names, levels=levels,
                          n_ranks=args.ranks, timeout=args.timeout, options=options, params=params,
                          case_files=args.case_file, factories=args.problem, jobs=jobs,
                          workers=args.workers,
                          scheduler=args.scheduler)
    try:
        check_case_labels(selection)
    except ValueError as error:
        raise UsageError(str(error)) from None
    # while the Problems are built and validated
    probes_answered = probe_availability(adapter_names, jobs)
    backend = prewarmed_backend(selection, use_cache=not args.no_cache)
    try:
        built = check_problems_build(case_names, levels, params, args.case_file)
        built |= check_factories_build(args.problem, levels, params)
        check_user_adapters_import(adapter_names, args.timeout)
        probes_answered()
        report_dir = args.report_dir or Path("reports") / time.strftime("%Y%m%d-%H%M%S")
        result, index = run_suite(selection, report_dir=report_dir, cache_dir=args.cache_dir,
                                  baseline_dir=args.baseline_dir, use_cache=not args.no_cache,
                                  update_baselines=args.update_baselines, quiet=args.quiet,
                                  fit_levels=args.fit_levels, built=built, started_at=started,
                                  backend=backend)
    finally:  # a usage error before the run: the prewarmed worker goes (closing twice is a no-op)
        if backend is not None:
            backend.close()
    from femcheck.run_report import verdict_line

    failed = result.failures
    print(f"\nfemcheck: {verdict_line(result)}\nreport: {index.parent / 'index.html'}")
    for check in failed:
        print(f"  {check.name}: {check.message}")
    return EXIT_PASS if not failed else EXIT_FAIL


def check_jobs(jobs: int | None, scheduler: str | None) -> int:
    """--jobs (default: the cores here), and --scheduler's engine installed."""
    from femcheck.backends import default_jobs

    if jobs is not None and jobs < 1:
        raise UsageError(f"--jobs must be at least 1, got {jobs}")
    if scheduler is not None:
        if not scheduler.strip():
            raise UsageError("--scheduler: expected 'local' or an address such as "
                             "tcp://host:8786, got an empty value")
        if importlib.util.find_spec("distributed") is None:
            raise UsageError("--scheduler needs Dask distributed, which is not installed here "
                             "(bash scripts/setup installs it)")
    return jobs if jobs is not None else default_jobs()


def check_user_adapters_import(adapter_names: list[str], timeout: float) -> None:
    """Every "module:Class" adapter imports and is an Adapter, else a usage error naming
    the ImportError. The import runs user code, so it is tried in a child process."""
    from femcheck.adapters.isolation import describe_adapter

    for name in adapter_names:
        if ":" not in name:
            continue
        found = describe_adapter(name, timeout, call_available=False)
        if not found.imported:
            raise UsageError(f"--adapters {name}: cannot import it: {found.error} (modules are "
                             "looked up in the current directory, then on PYTHONPATH)")


# Debian's python3-matplotlib (beside dolfinx) leaves its mpl_toolkits on the path of the
# venv's matplotlib, which then warns that it cannot import Axes3D; no plot here is 3D.
MATPLOTLIB_3D_WARNING = "Unable to import Axes3D"


def main(argv: list[str] | None = None) -> int:
    warnings.filterwarnings("ignore", message=MATPLOTLIB_3D_WARNING, category=UserWarning)
    words = sys.argv[1:] if argv is None else argv
    named = next((word for word in words if not word.startswith("-")), None)
    before = words[:words.index(named)] if named is not None else words
    whole = named is None or "-h" in before or "--help" in before  # the help lists all
    parser = build_parser(None if whole else named)
    args = parser.parse_args(argv)  # argparse itself exits 2 on a usage error
    try:
        if args.command == "list":
            return command_list()
        if args.command == "run":
            return command_run(args)
        if args.command in EXTRA_COMMANDS:
            return importlib.import_module(EXTRA_COMMANDS[args.command][0]).run(args)
        parser.print_help()
        return EXIT_USAGE
    except UsageError as error:
        print(f"femcheck: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except UnusableFolder as error:  # found by run_suite before anything was solved
        print(f"femcheck: error: --{error.kind}-dir: {error}", file=sys.stderr)
        return EXIT_USAGE
    except (KeyboardInterrupt, Interrupted) as interruption:
        # the running child was killed with its process group, temporary folders removed
        signum = getattr(interruption, "signum", signal.SIGINT)
        print(f"\nfemcheck: interrupted by {signal.Signals(signum).name}; no report written",
              file=sys.stderr)
        return 128 + signum


if __name__ == "__main__":
    sys.exit(main())
