"""``femcheck stress``: numerical-stability stress tests, written as a report.

Eight studies (``--studies``, default all), each a core function in its own module that
returns tables, judged as findings in ``studies`` and written by ``study_page``:

- ``critical_step`` (femcheck.stress.critical_step): explicit Euler's critical step by
  bisection against the ω_max bound and the damped spectrum; implicit Euler at 100×;
- ``locking`` (femcheck.stress.locking): displacement fraction of the exact solution as
  ν → 0.5 in plane strain, one-diagonal and crossed meshes;
- ``conditioning`` (femcheck.stress.conditioning): κ₂(K_ff) and CG+AMG iterations
  against h, ν and the element aspect ratio;
- ``scaling`` (femcheck.stress.scale_invariance): dimensionless results over E ∈ [1e-3, 1e12] and
  lengths ∈ [1e-6, 1e6], and whether validation and baseline tolerances survive the scale;
- ``quality`` (femcheck.stress.quality): radius ratio and angles of perturbed, stretched
  and cap meshes against the L2/H1 errors;
- ``rotation`` (femcheck.stress.rigid_rotation): a bar turned rigidly by 10°–180° through
  its Dirichlet data, through every capable adapter: the linear model's energy against
  2(λ+μ)(1 − cos θ)²V, StVK's and Neo-Hookean's against round-off;
- ``compression`` (femcheck.stress.strong_compression): a block in uniaxial strain squeezed
  to s = 0.2 through every capable adapter: StVK's force peaks at s = 1/√3 (found and
  named), Neo-Hookean's grows without bound;
- ``small_load`` (femcheck.stress.small_load): every nonlinear code's difference to its own
  linear solution falls as the load squared (fitted slope, 2 ± 0.1).

Each finding is "ok" (as theory predicts), "warn" (a limitation a user must know about:
locking, a tolerance that stops working at some scale) or "fail" (femcheck, the oracle or
the theory disagree: exit status 1). The folder (default reports/stress-<timestamp>)
holds index.md, a self-contained index.html, one CSV per table, results.json and PNG plots.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from femcheck.rendering import markdown_table
from femcheck.usage import EXIT_FAIL, EXIT_PASS, UsageError, split_list

from .studies import SIZES, STUDIES
from .study_page import display, write_report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``femcheck stress``."""
    parser.add_argument("--studies",
                        help=f"comma-separated studies (default: all): {', '.join(STUDIES)}")
    parser.add_argument("--size", choices=tuple(SIZES), default="default",
                        help="problem sizes: 'tiny' runs in seconds (for tests), "
                             "'default' in about a minute")
    parser.add_argument("--report-dir", type=Path,
                        help="report folder (default: reports/stress-<timestamp>)")
    parser.add_argument("--quiet", action="store_true",
                        help="print only the verdict, not the tables")


def run(args: argparse.Namespace) -> int:
    """``femcheck stress``: run the studies, print their findings, write the report."""
    names = split_list(args.studies, "--studies") or list(STUDIES)
    unknown = [name for name in names if name not in STUDIES]
    if unknown:
        raise UsageError(f"unknown stud(y/ies) {', '.join(unknown)}; valid: {', '.join(STUDIES)}")
    folder = args.report_dir or Path("reports") / f"stress-{time.strftime('%Y%m%d-%H%M%S')}"
    command = "femcheck stress " + " ".join(
        ([f"--studies {args.studies}"] if args.studies else []) + [f"--size {args.size}"])
    results = []
    for name in names:
        started = time.perf_counter()
        result = STUDIES[name](dict(SIZES[args.size][name]), folder)
        result.seconds = time.perf_counter() - started
        results.append(result)
        if not args.quiet:
            print(f"\n== {result.title} ({result.seconds:.1f} s)")
            for status, text in result.findings:
                print(f"  {status.upper():4s} {text}")
            for table_name, table in result.tables.items():
                print(f"\n{table_name}:\n{markdown_table(display(table))}")
    index = write_report(results, folder, command)
    write_stress_junit(results, folder / "junit.xml")
    failed = [r.name for r in results if r.failed]
    print(f"\nfemcheck stress: {'FAIL (' + ', '.join(failed) + ')' if failed else 'PASS'}; "
          f"report: {index.parent / 'index.html'}")
    return EXIT_FAIL if failed else EXIT_PASS


def write_stress_junit(results: list, path: Path) -> Path:
    """junit.xml: a test case per finding (study/finding n), a failure where it is "fail";
    a "warn" passes (a limitation, not a disagreement) and says so in its output."""
    from femcheck.junit_xml import JunitCase, write_junit_file

    cases = []
    for result in results:
        for number, (status, text) in enumerate(result.findings, start=1):
            name = f"{result.name}/finding {number}"
            seconds = result.seconds / max(len(result.findings), 1)
            if status == "fail":
                cases.append(JunitCase(f"stress/{result.name}", name, "failure", seconds, text,
                                       text))
            else:
                cases.append(JunitCase(f"stress/{result.name}", name, "passed", seconds,
                                       output=f"{status.upper()} {text}"))
    return write_junit_file(cases, path, "femcheck stress")


__all__ = ["add_arguments", "run", "write_stress_junit"]
