"""The harness's own size-dependent work in `femcheck run`, without any solve.

Run (from the repository):  .venv/bin/python benchmarks/parent_phases.py [--n0 10] [--level 2]
Side by side:  .venv/bin/python benchmarks/parent_phases.py --compare /work/main/.venv/bin/python
               .venv/bin/python [--repeat 3]

cantilever3d (default n0 = 10, level 2: 1,013,643 dofs) is built without validation (as a
child builds it), validated (as the harness does once), hashed into its cache key, and one
adapter's Solution (a smooth bending-like displacement, read back from a Solution file as
the harness reads a child's) admitted, analysed into its row (``runner.analyse_run``) and
written as the level's nodal report files (``run_report.write_nodal_level``: NPZ and VTU
with strains and stresses). Prints one table row: dofs, seconds per phase, the files' size
and the process's peak memory. ``--compare`` runs the measurement once per Python given
(each a tree's own .venv, which imports that tree's femcheck), interleaved ``--repeat``
times, and prints each tree's medians: old and new on one machine state.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

PHASES = ("build", "validate", "cache key", "admit", "analysis", "nodal files")


def smooth_displacement(points: np.ndarray) -> np.ndarray:
    """A bending-like field: its strains and stresses vary from element to element."""
    x, y, z = points.T
    return np.stack([1e-3 * x**2 * np.sin(y + 0.3), 2e-3 * x**2 + 1e-4 * z, -1e-3 * x * y],
                    axis=1)


def measure(n0: int, level: int) -> dict:
    """Seconds per phase, the nodal files' MB and the peak RSS of this process."""
    from femcheck.admission import admit
    from femcheck.cache import solve_key
    from femcheck.contracts.problem import build_problem
    from femcheck.contracts.solution import Solution, SolverInfo, load_solution, save_solution
    from femcheck.contracts.validation import validate
    from femcheck.run_report import write_nodal_level
    from femcheck.runner import CaseLevel, analyse_run, child_spec, problem_spec

    seconds, mark = {}, time.perf_counter()

    def phase(name: str) -> None:
        nonlocal mark
        seconds[name] = time.perf_counter() - mark
        mark = time.perf_counter()

    problem = build_problem(child_spec(problem_spec("cantilever3d", level, {"n0": n0})))
    phase("build")  # marked validated: the build alone
    validate(problem)
    phase("validate")
    solve_key("fenicsx", problem, {"solver": "iterative"}, 2, {"dolfinx": "0.5.2"})
    phase("cache key")
    u = smooth_displacement(problem.mesh.points)
    solution = Solution(adapter="fenicsx", case="cantilever3d", level=level, displacement=u,
                        reactions=np.zeros_like(u), strain_energy=1.0, external_work=2.0,
                        solver=SolverInfo("cg+gamg", 40, 1e-9, True, 1e-8), n_ranks=2)
    with tempfile.TemporaryDirectory() as folder:
        save_solution(Path(folder) / "solution.npz", solution)
        mark = time.perf_counter()
        solution = admit(load_solution(Path(folder) / "solution.npz"), problem, "fenicsx")
        phase("admit")
        run = CaseLevel("cantilever3d", level, problem, {"fenicsx": solution})
        analyse_run(run)
        phase("analysis")
        nodal = Path(folder) / "nodal"
        nodal.mkdir()
        write_nodal_level(run, nodal)
        phase("nodal files")
        size = sum(path.stat().st_size for path in nodal.iterdir()) / 1e6
    return {"dofs": problem.n_dofs, "seconds": seconds, "nodal MB": size,
            "peak MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}


def table(rows: dict[str, list[dict]]) -> str:
    """Medians per phase, one line per tree (or one line without --compare)."""
    lines = ["| tree | dofs | " + " | ".join(f"{p} s" for p in PHASES)
             + " | total s | nodal MB | peak MB |",
             "|---|---|" + "---|" * (len(PHASES) + 3)]
    for name, runs in rows.items():
        median = {p: statistics.median(run["seconds"][p] for run in runs) for p in PHASES}
        lines.append(f"| {name} | {runs[0]['dofs']:,} | "
                     + " | ".join(f"{median[p]:.2f}" for p in PHASES)
                     + f" | {sum(median.values()):.2f} | {runs[0]['nodal MB']:.0f} | "
                     f"{max(run['peak MB'] for run in runs):.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n0", type=int, default=10, help="cantilever3d's n0 parameter")
    parser.add_argument("--level", type=int, default=2)
    parser.add_argument("--compare", nargs="+", metavar="PYTHON",
                        help="measure with each of these Pythons, each <tree>/.venv/bin/python "
                        "(it imports that tree's femcheck), side by side")
    parser.add_argument("--repeat", type=int, default=1, help="runs per tree with --compare")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # one child's run
    args = parser.parse_args(argv)
    if args.json:
        print(json.dumps(measure(args.n0, args.level)))
        return 0
    if not args.compare:
        print(table({"this": [measure(args.n0, args.level)]}))
        return 0
    rows: dict[str, list[dict]] = {}
    for _ in range(args.repeat):  # interleaved: a change of the machine's load hits every tree
        for python in args.compare:
            python = str(Path(python).absolute())  # not resolved: a venv's python is a link
            tree = Path(python).parents[2]  # <tree>/.venv/bin/python
            commit = subprocess.run(["git", "-C", str(tree), "describe", "--always", "--dirty"],
                                    capture_output=True, text=True).stdout.strip()
            child = subprocess.run([python, __file__, "--json", "--n0", str(args.n0),
                                    "--level", str(args.level)], cwd=tree,
                                   capture_output=True, text=True, check=True)
            rows.setdefault(f"{tree} ({commit})", []).append(json.loads(child.stdout))
    print(f"median of {args.repeat} run(s) per tree, interleaved")
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
