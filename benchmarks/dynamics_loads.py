"""The oracle's dynamics under a load schedule f·s(t) and under a load field of x and t,
side by side.

Run (from the repository):
    .venv/bin/python benchmarks/dynamics_loads.py [--levels 0,2,4] [--steps 200] [--repeats 5]

examples/forced_cantilever/beam.toml (its tip load P(y)·s(t), s(t) = sin ωt (1 − e^(−5ωt)),
here on all five levels of the Timoshenko beam's meshes) is integrated by
``reference.dynamics.simulate`` (implicit Euler, its damping) at each level three ways,
interleaved over ``repeats`` rounds: "schedule", the load field at t = 0.3 times
s(t)/s(0.3) (the built-in scenes' path: one vector scaled per step); "loads_at", the case
file's expression of t evaluated at the nodes and integrated at every step
(``DynamicCase.problem_at``); and "framework path", the oracle's matrices under the SVD
load basis every framework gets (``load_basis.LoadsInTime``, sampling included). Printed:
the median seconds and ms per step, and each path's ratio to "schedule".
Measure with nothing else running.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from femcheck.cases.case_dynamics import load_dynamic_case  # noqa: E402
from femcheck.dynamics_crosscheck.integration import simulate_matrices  # noqa: E402
from femcheck.dynamics_crosscheck.load_basis import LoadsInTime  # noqa: E402
from femcheck.reference.dynamics import dynamic_system, simulate  # noqa: E402
from femcheck.reference.loads import external_force  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXAMPLE = EXAMPLES / "forced_cantilever" / "beam.toml"
OMEGA = 20.0  # the example's constant w


def schedule(t: float) -> float:
    return np.sin(OMEGA * t) * (1.0 - np.exp(-5.0 * OMEGA * t))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", default="0,2,4")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="dynamics-loads-"))
    meshes = EXAMPLES / "timoshenko_cantilever" / "beam_{level}.msh"
    text = EXAMPLE.read_text().replace('mesh = "../timoshenko_cantilever/beam_{level}.msh"',
                                       f'mesh = "{meshes}"')
    case_file = folder / "beam.toml"
    case_file.write_text(text.replace("levels = [0, 1]", "levels = [0, 1, 2, 3, 4]"))
    print("| level | dofs | steps | path | seconds | ms/step | / schedule |")
    print("|---|---|---|---|---|---|---|")
    for level in (int(item) for item in args.levels.split(",")):
        case = load_dynamic_case(case_file, level)
        dt, steps = case.dt, args.steps
        reference_time = 0.3
        field = case.problem_at(reference_time)
        scale = schedule(reference_time)

        def by_schedule():
            simulate(field, t_end=steps * dt, dt=dt, damping=case.damping,
                     load_schedule=lambda t: schedule(t) / scale)

        def by_loads_at():
            simulate(case.problem, t_end=steps * dt, dt=dt, damping=case.damping,
                     loads_at=case.problem_at)

        def by_framework_path():
            loads = LoadsInTime(case.problem_at, dt, steps)
            simulate_matrices(dynamic_system(case.problem, damping=case.damping),
                              t_end=steps * dt, dt=dt, load=loads.framework_load(external_force),
                              prescribed=loads.prescribed)

        paths = {"schedule": by_schedule, "loads_at": by_loads_at,
                 "framework path": by_framework_path}
        seconds: dict[str, list[float]] = {name: [] for name in paths}
        for _ in range(args.repeats):
            for name, run in paths.items():
                start = time.perf_counter()
                run()
                seconds[name].append(time.perf_counter() - start)
        base = statistics.median(seconds["schedule"])
        for name in paths:
            median = statistics.median(seconds[name])
            print(f"| {level} | {case.problem.n_dofs} | {steps} | {name} | {median:.3f} | "
                  f"{1e3 * median / steps:.2f} | {median / base:.2f} |")


if __name__ == "__main__":
    main()
