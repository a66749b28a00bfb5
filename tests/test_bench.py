"""femcheck bench: the work-precision arithmetic on synthetic data, and one tiny real run.

No timing is asserted (these machines are noisy): the synthetic tests check the exponent
fit and the "fastest to target" logic on exact power laws, the real run checks that the
benchmark measures every configuration, computes the errors correctly and writes its files.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from femcheck import cases
from femcheck.adapters.reference_adapter import ReferenceAdapter
from femcheck.cli import EXIT_FAIL, EXIT_PASS, EXIT_USAGE, main
from femcheck.reference import solve
from femcheck.reference.errors import error_norms
from femcheck.work_precision.cost_fits import cost_to_reach, fastest_to_target, scaling_exponent
from femcheck.work_precision.tables import fastest_table, scaling_table

# exact power laws fitted by least squares in log-log: only round-off in the logarithms
EXACT_FIT = 1e-12
DOFS = np.array([1e3, 4e3, 1.6e4, 6.4e4, 2.56e5])


# ---------------------------------------------------------------- scaling exponents


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0, 0.8])
def test_exponent_of_an_exact_power_law(p):
    assert scaling_exponent(DOFS, 3e-6 * DOFS**p) == pytest.approx(p, abs=EXACT_FIT)


def test_exponent_on_the_largest_levels_ignores_a_constant_overhead():
    # t = n² on the three largest sizes, a flat start-up cost below: only the tail is n².
    times = np.array([0.5, 0.5, *(1e-9 * DOFS[2:] ** 2)])
    assert scaling_exponent(DOFS, times, largest=3) == pytest.approx(2.0, abs=EXACT_FIT)
    # negative: fitted over every level, the overhead drags the exponent well below 2
    assert scaling_exponent(DOFS, times) < 1.5


def test_times_below_the_timer_floor_are_left_out_and_too_few_give_nan():
    times = np.array([1e-5, 2e-5, *(1e-6 * DOFS[2:])])  # 0.016, 0.064, 0.256 s above the 1 ms floor
    assert scaling_exponent(DOFS, times) == pytest.approx(1.0, abs=EXACT_FIT)
    assert math.isnan(scaling_exponent(DOFS, np.full(5, 1e-5)))


def test_exponent_rejects_bad_input_naming_the_entry():
    with pytest.raises(ValueError, match=r"n\[1\]"):
        scaling_exponent([10, -1, 100], [1, 2, 3])
    with pytest.raises(ValueError, match=r"t\[2\]"):
        scaling_exponent([10, 100, 1000], [1, 2, math.nan])
    with pytest.raises(ValueError, match="largest"):
        scaling_exponent(DOFS, DOFS, largest=1)


def test_scaling_table_fits_each_phase_of_each_series():
    rows = pd.DataFrame([{"case": "c", "adapter": "a", "solver": "direct", "level": k, "n_dofs": n,
                          "time_mesh": 1e-7 * n, "time_assembly": 1e-6 * n,
                          "time_solve": 1e-9 * n**2,
                          "time_postprocess": 2e-7 * n, "time_compute": 1e-6 * n + 1e-9 * n**2,
                          "time_wall": 1.0 + 1e-6 * n} for k, n in enumerate(DOFS)])
    table = scaling_table(rows, fit_levels=3)
    assert table.loc[0, "p_assembly"] == pytest.approx(1.0, abs=EXACT_FIT)
    assert table.loc[0, "p_solve"] == pytest.approx(2.0, abs=EXACT_FIT)
    assert table.loc[0, "levels"] == "2-4"


# ---------------------------------------------------------------- fastest to a target

# Two synthetic series with e = C·n^(-1): "cheap" costs 1e-4·n, "steep" costs 1e-7·n² + nothing.
# error 1e-2 at n = 1e2 ... 1e-4 at n = 1e4.
N = np.array([1e2, 1e3, 1e4])
ERROR = 1.0 / N
CHEAP, STEEP = 1e-4 * N, 1e-7 * N**2 + 1e-3


def test_cost_to_reach_interpolates_a_power_law_exactly():
    # between levels log cost is linear in log error for power laws: exact at n = 10^2.5
    reach = cost_to_reach(CHEAP, ERROR, 10**-2.5)
    assert reach.cost == pytest.approx(1e-4 * 10**2.5, rel=1e-12)  # round-off of exp/log
    assert reach.level == 1 and not reach.upper_bound


def test_cost_to_reach_at_the_coarsest_level_is_an_upper_bound_and_beyond_the_finest_none():
    reach = cost_to_reach(CHEAP, ERROR, 0.5)
    assert reach.cost == CHEAP[0] and reach.upper_bound
    assert cost_to_reach(CHEAP, ERROR, 1e-5) is None


def test_cost_to_reach_skips_a_failed_level():
    cost = np.array([CHEAP[0], math.nan, CHEAP[2]])
    reach = cost_to_reach(cost, ERROR, 1e-3)  # interpolated between levels 0 and 2: still the law
    assert reach.cost == pytest.approx(1e-4 * 1e3, rel=1e-12) and reach.level == 2


def test_fastest_to_target_picks_the_cheapest_and_says_when_no_one_reaches():
    answers = fastest_to_target({"cheap": (CHEAP, ERROR), "steep": (STEEP, ERROR)},
                                [1e-2, 1e-4, 1e-6])
    coarse, fine, unreachable = answers
    # at n = 100: cheap 1e-2 s, steep 1e-3 + 1e-3 = 2e-3 s → steep is faster
    assert coarse["fastest"] == "steep" and coarse["cost"] == pytest.approx(2e-3, rel=1e-12)
    # at n = 1e4: cheap 1 s, steep 10 s → cheap is faster (the curves cross)
    assert fine["fastest"] == "cheap" and fine["cost"] == pytest.approx(1.0, rel=1e-12)
    assert fine["costs"]["steep"].cost == pytest.approx(10.001, rel=1e-12)
    assert unreachable["fastest"] is None and math.isnan(unreachable["cost"])
    assert unreachable["costs"] == {"cheap": None, "steep": None}


def test_fastest_table_reports_an_unreached_target_with_the_smallest_error():
    rows = pd.DataFrame([{"case": "c", "adapter": adapter, "solver": "direct", "level": k,
                          "n_dofs": n, "time_wall": cost[k], "time_compute": cost[k],
                          "l2_relative_error": ERROR[k]}
                         for adapter, cost in (("cheap", CHEAP), ("steep", STEEP))
                         for k, n in enumerate(N)])
    table = fastest_table(rows, [1e-4, 1e-6])
    wall = table[table["cost"] == "wall"].set_index("target l2")
    assert wall.loc["0.0001", "fastest"] == "cheap/direct"
    assert wall.loc["1e-06", "fastest"].startswith("not reached by any (smallest: 1.00e-04")
    assert wall.loc["1e-06", "steep/direct"] == "not reached"


def test_cost_to_reach_rejects_a_non_positive_target():
    with pytest.raises(ValueError, match="target"):
        cost_to_reach(CHEAP, ERROR, 0.0)


# ---------------------------------------------------------------- the command


@pytest.mark.parametrize("argv", [
    ["bench", "--cases", "square"],  # no exact solution: nothing to measure the error against
    ["bench", "--cases", "no-such-case"],
    ["bench", "--solvers", "gauss-seidel"],
    ["bench", "--repeats", "0"],
    ["bench", "--targets", "0.01,-1"],
    ["bench", "--levels", "one"],
    ["bench", "--fit-levels", "1"],
])
def test_bench_usage_errors_exit_2(argv, capsys):
    assert main(argv) == EXIT_USAGE
    assert "error:" in capsys.readouterr().err


def test_a_tiny_real_bench_writes_its_files_and_measures_the_right_errors(tmp_path, capsys):
    folder = tmp_path / "bench"
    argv = ["bench", "--cases", "manufactured2d", "--levels", "0,1",
            "--adapters", "reference,skfem", "--repeats", "1", "--report-dir", str(folder),
            "--quiet"]
    assert main(argv) == EXIT_PASS
    printed = capsys.readouterr().out
    assert "Fastest to a target error" in printed and "Scaling exponents" in printed
    for name in ("index.md", "index.html", "results.csv", "runs.csv", "scaling.csv", "fastest.csv",
                 "time_per_dof.csv", "bench.json", "phases.png",
                 "work_precision_manufactured2d.png", "scaling_manufactured2d.png"):
        assert (folder / name).is_file(), name
    assert "data:image/png;base64," in (folder / "index.html").read_text()
    # the bench measures one solve from scratch: it says so (not femcheck run's warm workers)
    assert "a fresh isolated process per run" in (folder / "index.md").read_text()
    isolation = json.loads((folder / "environment.json").read_text())["isolation"]
    assert isolation.startswith("a fresh isolated process per run")
    results = pd.read_csv(folder / "results.csv")
    # levels × adapters × solvers
    assert len(results) == 2 * 2 * 2 and set(results["status"]) == {"ok"}
    assert set(results["solver_name"]) == {"superlu", "cg+pyamg-sa"}
    assert (results["time_wall"] > 0).all() and (results["time_compute"] > 0).all()
    # the errors are those of the oracle's own solution, computed independently here
    for level in (0, 1):
        problem = cases.build("manufactured2d", level)
        norms = error_norms(problem, solve(problem, solver="superlu").displacement)
        measured = results[results["level"] == level]["l2_relative_error"].to_numpy()
        # identical discretisation; direct solves agree to round-off, CG to its rtol 1e-10
        np.testing.assert_allclose(measured, norms["l2"] / norms["l2_exact"], rtol=1e-8)
    bench = json.loads((folder / "bench.json").read_text())
    assert set(bench) == {"results", "time_per_dof", "scaling", "fastest"}
    assert len(bench["scaling"]) == 4  # one per adapter × solver


def test_a_solver_an_adapter_lacks_is_skipped_not_failed(tmp_path):
    folder = tmp_path / "bench"
    argv = ["bench", "--cases", "manufactured2d", "--levels", "0", "--adapters", "reference",
            "--solvers", "mumps", "--repeats", "1", "--report-dir", str(folder), "--quiet"]
    # mumps belongs to fenicsx only; with the reference alone it is no known solver
    assert main(argv) == EXIT_USAGE
    argv[argv.index("reference")] = "reference,fenicsx"
    assert main(argv) == EXIT_PASS  # a skip is not a failure (fenicsx: ok, or skipped if absent)
    results = pd.read_csv(folder / "results.csv").set_index("adapter")
    assert results.loc["reference", "status"] == "skipped"
    assert "no solver 'mumps'" in results.loc["reference", "reason"]


class CrashingAdapter(ReferenceAdapter):
    """The oracle wired up wrongly: every solve raises (a broken framework installation)."""

    name = "crashing"

    def solve(self, problem, options):
        raise RuntimeError("deliberate crash for the benchmark's negative test")


def test_a_failed_run_fails_the_bench_and_a_wrong_adapter_shows_its_own_error(tmp_path, capsys):
    folder = tmp_path / "bench"
    wrong = "tests.fault_adapters:WrongPlaneModeAdapter"
    argv = ["bench", "--cases", "manufactured2d", "--levels", "1", "--adapters",
            f"reference,tests.test_bench:CrashingAdapter,{wrong}", "--solvers", "direct",
            "--repeats", "1", "--report-dir", str(folder), "--quiet"]
    assert main(argv) == EXIT_FAIL
    assert "deliberate crash" in capsys.readouterr().err
    results = pd.read_csv(folder / "results.csv").set_index("adapter")
    assert results.loc["tests.test_bench:CrashingAdapter", "status"] == "failed"
    # the other plane mode solves another problem: its error against the exact solution must
    # differ from the oracle's by far more than round-off (it is each run's own displacement)
    errors = results["l2_relative_error"]
    oracle, other = errors.loc["reference"], errors.loc[wrong]
    assert abs(other - oracle) > 0.01 * oracle
