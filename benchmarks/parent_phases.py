"""The harness's own size-dependent work in `femcheck run`, without any solve.

Run (from the repository):  .venv/bin/python benchmarks/parent_phases.py [--n0 10] [--level 2]

cantilever3d (default n0 = 10, level 2: 1,013,643 dofs) is built without validation (as a
child builds it), validated (as the harness does once), and its nodal report files
(``femcheck.run_report.nodal``: NPZ and VTU with strains and stresses) written for one
adapter's smooth displacement field. Prints one table row: dofs, the three times and the
files' size. To compare two commits, run it from each tree one after the other, with
nothing else running.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from femcheck.contracts.problem import build_problem  # noqa: E402
from femcheck.contracts.solution import Solution  # noqa: E402
from femcheck.contracts.validation import validate  # noqa: E402
from femcheck.run_report.nodal import write_nodal_results  # noqa: E402
from femcheck.runner import CaseLevel, RunResult, child_spec, problem_spec  # noqa: E402


def smooth_displacement(points: np.ndarray) -> np.ndarray:
    """A bending-like field: its strains and stresses vary from element to element."""
    x, y, z = points.T
    return np.stack([1e-3 * x**2 * np.sin(y + 0.3), 2e-3 * x**2 + 1e-4 * z, -1e-3 * x * y],
                    axis=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n0", type=int, default=10, help="cantilever3d's n0 parameter")
    parser.add_argument("--level", type=int, default=2)
    args = parser.parse_args(argv)
    spec = problem_spec("cantilever3d", args.level, {"n0": args.n0})

    start = time.perf_counter()
    problem = build_problem(child_spec(spec))  # marked validated: the build alone
    built = time.perf_counter()
    validate(problem)
    validated = time.perf_counter()
    solution = Solution(adapter="fenicsx", case="cantilever3d", level=args.level,
                        displacement=smooth_displacement(problem.mesh.points), strain_energy=1.0)
    result = RunResult(selection=None, rows=[], convergence=[], checks=[], environment={},
                       duration=0.0,
                       runs=[CaseLevel("cantilever3d", args.level, problem, {"fenicsx": solution})])
    with tempfile.TemporaryDirectory() as folder:
        written = time.perf_counter()
        write_nodal_results(result, Path(folder))
        written = time.perf_counter() - written
        size = sum(path.stat().st_size for path in Path(folder).iterdir()) / 1e6
    print("| dofs | build s (no validation) | validate s | nodal files s | nodal MB |")
    print("|---|---|---|---|---|")
    print(f"| {problem.n_dofs:,} | {built - start:.2f} | {validated - built:.2f} | "
          f"{written:.2f} | {size:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
