"""Time-dependent loads: a case file's [dynamics] table, loads of x and t, and
``femcheck dynamics --case-file``.

Tolerances: 1e-12 relative where the two sides are the same discrete system evaluated in a
different order (a load written as an expression of t against the same field times a
schedule; the oracle's own integration against its integrator on assembled matrices):
round-off of a few hundred steps, each a direct sparse solve of a well-conditioned
M + h²K. A wrong sign or a shifted time must miss by orders of magnitude more.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mesh_files import write_gmsh_rectangle

from femcheck import cases
from femcheck.cases.case_dynamics import load_dynamic_case
from femcheck.cases.meshes import rectangle
from femcheck.cases.registry import CaseError
from femcheck.cli import main
from femcheck.contracts.problem import BodyForce, Material, Mesh, Probe, Problem
from femcheck.dynamics_crosscheck.integration import simulate_matrices
from femcheck.dynamics_crosscheck.load_basis import LoadsInTime
from femcheck.dynamics_crosscheck.scenes import case_file_scene
from femcheck.dynamics_crosscheck.trajectories import compare_trajectories, trajectory_comparison
from femcheck.reference.dynamics import dynamic_system, simulate
from femcheck.reference.loads import external_force

ROUND_OFF = 1e-12  # see the module docstring
EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "forced_cantilever" / "beam.toml"


# --- the oracle: a load field of x and t ------------------------------------------------------

def free_plate(rho: float) -> Problem:
    """A 3 × 1 plate with no Dirichlet condition (free-free; built directly, not validated:
    a static solve would be singular, the motion is not)."""
    grid = rectangle(6, 2, 0.0, 3.0, 0.0, 1.0, diagonal="alternating")
    mesh = Mesh(grid.points, grid.cells, {}, grid.diagonal)
    return Problem(name="free_plate", level=0, mesh=mesh,
                   material=Material(E=100.0, nu=0.3, plane="strain", rho=rho),
                   probes={"corner": Probe(0, 0)})


def body_force(t: float) -> float:
    return np.sin(3.0 * t) + 0.5 * t


@pytest.mark.parametrize("method", ["implicit_euler", "explicit_euler"])
@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_a_uniform_body_force_moves_a_free_body_rigidly(method, mass):
    """b(t) uniform on a free body: K·(a translation) = 0 and the P1 load is (M/ρ)·b, so each
    node follows the scheme's scalar recurrence for ü = b(t)/ρ exactly (to round-off):
    implicit Euler v_n = v_{n−1} + h b(t_n)/ρ, u_n = u_{n−1} + h v_n; explicit Euler the
    same with b(t_{n−1}) and v_{n−1}. Explicit Euler is unstable for any undamped
    deformation (|1 + ihω| > 1): round-off in the stiffest mode (hω ≈ 0.5 here) grows by
    about 1.1 per step, so it runs 30 steps (a factor 30), implicit Euler 150."""
    rho, h = 2.5, 0.01
    n = 150 if method == "implicit_euler" else 30
    problem = free_plate(rho)

    def loads_at(t):
        return Problem(**{**problem.__dict__, "body_forces": (BodyForce(np.array(
            [body_force(t), -2.0 * body_force(t)])),)})

    motion = simulate(problem, t_end=n * h, dt=h, method=method, mass=mass, loads_at=loads_at,
                      record="all", alpha=0.0)
    u = v = 0.0
    expected = [0.0]
    for k in range(1, n + 1):
        if method == "implicit_euler":
            v += h * body_force(k * h) / rho
            u += h * v
        else:
            u, v = u + h * v, v + h * body_force((k - 1) * h) / rho
        expected.append(u)
    expected = np.array(expected)
    scale = np.abs(expected).max()
    x, y = motion.displacement[:, :, 0], motion.displacement[:, :, 1]
    assert np.abs(x - expected[:, None]).max() <= ROUND_OFF * scale
    assert np.abs(y + 2.0 * expected[:, None]).max() <= ROUND_OFF * scale
    # the energy account stays exact with a load of t (W = ∫ f(t)ᵀv dt, as for a schedule)
    assert np.abs(motion.balance - motion.balance[0]).max() <= ROUND_OFF * motion.energy.max()


def test_a_shifted_time_or_a_wrong_sign_misses_the_recurrence():
    """The negative test of the one above: the same comparison fails by far when the load
    is taken one step late or with the wrong sign."""
    rho, h, n = 2.5, 0.01, 150
    problem = free_plate(rho)
    u = v = 0.0
    expected = [0.0]
    for k in range(1, n + 1):
        v += h * body_force(k * h) / rho
        u += h * v
        expected.append(u)
    scale = np.abs(expected).max()
    for wrong in (lambda t: body_force(t - h), lambda t: -body_force(t)):
        def loads_at(t, wrong=wrong):
            return Problem(**{**problem.__dict__,
                              "body_forces": (BodyForce(np.array([wrong(t), 0.0])),)})

        motion = simulate(problem, t_end=n * h, dt=h, loads_at=loads_at, record="all")
        miss = np.abs(motion.displacement[:, :, 0] - np.array(expected)[:, None]).max()
        assert miss > 1e-3 * scale


# --- case files with [dynamics] --------------------------------------------------------------

def write_case(folder: Path, traction: list, dynamics: dict | None = None, **extra) -> Path:
    write_gmsh_rectangle(folder / "plate.msh")
    description = {
        "mesh": "plate.msh", "E": 200.0, "nu": 0.25, "plane": "stress",
        "constants": {"q": 0.3, "w": 2.0},
        "dirichlet": [{"boundary": "left"}],
        "tractions": [{"boundary": "right", "value": traction}],
        "probes": {"tip": {"point": [3.0, 1.0], "component": 1}},
        **extra,
    }
    if dynamics is not None:
        description["dynamics"] = dynamics
    path = folder / f"case{len(list(folder.glob('*.json')))}.json"
    path.write_text(json.dumps(description))
    return path


DYNAMICS = {"dt": 0.02, "steps": 250, "rho": 1.5}


def test_an_expression_of_t_follows_the_schedule_path_to_round_off(tmp_path):
    """q·sin(ωt) written in the case file against the static field q times the schedule
    sin(ωt) (the built-in scenes' f·s(t)): the same trajectory and energies to 1e-12."""
    timed = load_dynamic_case(write_case(tmp_path, ["0.1*q*sin(w*t)", "-q*sin(w*t)"],
                                         DYNAMICS))
    static = load_dynamic_case(write_case(tmp_path, ["0.1*q", "-q"], DYNAMICS))
    assert timed.time_dependent and not static.time_dependent
    common = {"t_end": timed.t_end, "dt": timed.dt}
    mine = simulate(timed.problem, loads_at=timed.problem_at, **common)
    theirs = simulate(static.problem, load_schedule=lambda t: np.sin(2.0 * t), **common)
    differences = compare_trajectories(mine, theirs, "tip")
    assert differences["probe_difference"] <= ROUND_OFF, differences
    assert differences["energy_difference"] <= ROUND_OFF, differences
    # the negative: a wrong sign, or the load one step late, is far off
    for wrong in (["-0.1*q*sin(w*t)", "q*sin(w*t)"],
                  ["0.1*q*sin(w*(t - 0.02))", "-q*sin(w*(t - 0.02))"]):
        case = load_dynamic_case(write_case(tmp_path, wrong, DYNAMICS))
        off = compare_trajectories(simulate(case.problem, loads_at=case.problem_at, **common),
                                   theirs, "tip")
        assert off["probe_difference"] > 1e-3, (wrong, off)


@pytest.mark.parametrize("method, mass, steps", [
    ("implicit_euler", "consistent", 100),
    # explicit Euler amplifies round-off by |1 + ihω_max| per step (undamped): 40 steps
    ("explicit_euler", "lumped", 40),
])
def test_every_framework_gets_the_same_nodal_load_per_step(tmp_path, method, mass, steps):
    """The crosscheck's framework path (each framework's own load assembly of the fields
    in the SVD basis, ``load_basis``) on a travelling load (rank 2 in time): the oracle's
    matrices through it equal the oracle's own simulate, and scikit-fem agrees."""
    path = write_case(tmp_path, ["0", "-q*sin(x - 4*t)"],
                      {**DYNAMICS, "steps": steps, "method": method, "mass": mass,
                       "dt": 0.002 if method == "explicit_euler" else DYNAMICS["dt"]})
    scene = case_file_scene(path)
    assert scene.loads_in_time.rank == 2  # sin(x − 4t) = sin x cos 4t − cos x sin 4t
    table = trajectory_comparison((scene,), ("reference", "skfem"))
    assert table["agrees"].all(), table
    reference = table[table["framework"] == "reference"].iloc[0]
    assert reference["probe_difference"] <= ROUND_OFF
    assert reference["energy_difference"] <= ROUND_OFF


def test_a_framework_with_a_wrong_load_assembly_fails_the_crosscheck(tmp_path):
    """The negative test of the framework path: a load assembly 0.1 % too large disagrees
    with the oracle beyond the scene's tolerance."""
    path = write_case(tmp_path, ["0", "-q*sin(w*t)*x"], DYNAMICS)
    scene = case_file_scene(path)
    loads = LoadsInTime(scene.loads_at, scene.dt, scene.n_steps)
    system = dynamic_system(scene.problem)
    probes = {scene.probe: scene.probe_dof}
    right = simulate_matrices(system, t_end=scene.t_end, dt=scene.dt, probes=probes,
                              load=loads.framework_load(external_force),
                              prescribed=loads.prescribed)
    wrong = simulate_matrices(system, t_end=scene.t_end, dt=scene.dt, probes=probes,
                              load=loads.framework_load(lambda p: 1.001 * external_force(p)),
                              prescribed=loads.prescribed)
    oracle = scene.simulate_reference()
    assert compare_trajectories(right, oracle, scene.probe)["probe_difference"] <= ROUND_OFF
    assert compare_trajectories(wrong, oracle, scene.probe)["probe_difference"] > \
        scene.tolerance()


def test_a_pressure_of_t_is_the_traction_minus_p_n_at_each_time(tmp_path):
    """pressure = "q*t" on the right side (outward normal +x): the traction at t is
    (−q t, 0) at its nodes, exactly (the expression times a unit normal)."""
    path = write_case(tmp_path, ["0", "0"], DYNAMICS)
    description = json.loads(path.read_text())
    description["tractions"] = [{"boundary": "right", "pressure": "q*t"}]
    path.write_text(json.dumps(description))
    case = load_dynamic_case(path)
    right = np.unique(case.problem.mesh.boundaries["right"])
    for t in (0.0, 0.7, 3.0):
        traction = case.problem_at(t).tractions[0].values[right]
        np.testing.assert_allclose(traction, np.tile([-0.3 * t, 0.0], (len(right), 1)),
                                   rtol=1e-15, atol=1e-15)


def test_prescribed_motion_of_t_is_imposed_at_every_step(tmp_path):
    """A Dirichlet value of t (implicit Euler, by elimination) holds exactly at each step;
    explicit Euler (Baumgarte's constraint, fixed ū only) refuses it, naming the remedy."""
    path = write_case(tmp_path, ["0", "0"], DYNAMICS,
                      dirichlet=[{"boundary": "left"},
                                 {"boundary": "right", "components": [0],
                                  "value": ["1e-3*sin(w*t)"]}])
    case = load_dynamic_case(path)
    assert case.time_dependent
    motion = simulate(case.problem, t_end=case.t_end, dt=case.dt, loads_at=case.problem_at,
                      record="all")
    right = np.unique(case.problem.mesh.boundaries["right"])
    expected = 1e-3 * np.sin(2.0 * motion.times)
    np.testing.assert_allclose(motion.displacement[:, right, 0], expected[:, None] + 0 * right,
                               rtol=0, atol=1e-18)  # set by elimination: no arithmetic
    assert motion.constraint_violation.max() <= 1e-18
    # without the motion's velocity and acceleration, Baumgarte's constraint cannot follow
    with pytest.raises(ValueError, match="implicit_euler"):
        simulate(case.problem, t_end=case.t_end, dt=case.dt, loads_at=case.problem_at,
                 method="explicit_euler")
    # the frameworks get the same prescribed values per step: scikit-fem agrees
    table = trajectory_comparison((case_file_scene(path),), ("reference", "skfem"))
    assert table["agrees"].all(), table


def moving_side(tmp_path, steps: int, dt: float) -> Path:
    """The plate clamped on the left, its right side moved in x by ū = 1e-3 sin²(ωt)
    (ū(0) = ū'(0) = 0: the state at rest is on the constraint), explicit Euler."""
    return write_case(tmp_path, ["0", "0"], {"dt": dt, "steps": steps,
                                             "method": "explicit_euler", "alpha": 0.0},
                      dirichlet=[{"boundary": "left"},
                                 {"boundary": "right", "components": [0],
                                  "value": ["1e-3*sin(w*t)**2"]}])


def test_explicit_euler_follows_a_prescribed_motion_with_its_exact_rates(tmp_path):
    """With α = 0 Baumgarte's constraint is Aᵀü = ū''(t): explicit Euler's constrained dofs
    then follow the scheme's recurrence u += h v, v += h ū''(t) exactly (to round-off), ū''
    being the exact second derivative of the expression (2ω² cos 2ωt · 1e-3)."""
    case = load_dynamic_case(moving_side(tmp_path, 200, 0.005))
    motion = simulate(case.problem, t_end=case.t_end, dt=case.dt, loads_at=case.problem_at,
                      rates_at=case.rates_at, method="explicit_euler", alpha=0.0,
                      record="all")
    u = v = 0.0
    expected = [0.0]
    for k in range(case.n_steps):
        u, v = u + case.dt * v, v + case.dt * 2e-3 * 4.0 * np.cos(4.0 * k * case.dt)
        expected.append(u)
    right = np.unique(case.problem.mesh.boundaries["right"])
    follows = motion.displacement[:, right, 0]
    assert np.abs(follows - np.array(expected)[:, None]).max() <= ROUND_OFF * 1e-3
    # and its error to ū itself is the scheme's: order 1 in h (band ±0.1, as for the
    # spatial orders), measured at the same end time with h halved
    exact = 1e-3 * np.sin(2.0 * motion.times) ** 2
    errors = [np.abs(follows - exact[:, None]).max()]
    fine = load_dynamic_case(moving_side(tmp_path, 400, 0.0025))
    finer = simulate(fine.problem, t_end=fine.t_end, dt=fine.dt, loads_at=fine.problem_at,
                     rates_at=fine.rates_at, method="explicit_euler", alpha=0.0, record="all")
    errors.append(np.abs(finer.displacement[:, right, 0]
                         - 1e-3 * np.sin(2.0 * finer.times)[:, None] ** 2).max())
    assert abs(np.log2(errors[0] / errors[1]) - 1.0) <= 0.1, errors
    # negative: the rates taken as zero (a fixed ū's constraint) leave the side behind
    wrong = simulate(case.problem, t_end=case.t_end, dt=case.dt, loads_at=case.problem_at,
                     rates_at=lambda t, order: case.rates_at(t, order) if order == 1
                     else case.rates_at(0.25, 2), method="explicit_euler", alpha=0.0,
                     record="all")
    assert np.abs(wrong.displacement[:, right, 0] - exact[:, None]).max() > 0.1 * 1e-3


def test_every_framework_follows_the_same_prescribed_motion(tmp_path):
    """Explicit Euler with a moving side through scikit-fem's matrices: the same ū, ū', ū''
    per step (``LoadsInTime``), the trajectory within the scene's tolerance of the oracle's."""
    path = moving_side(tmp_path, 60, 0.002)
    table = trajectory_comparison((case_file_scene(path),), ("reference", "skfem"))
    assert table["agrees"].all(), table
    assert (table["probe_difference"] <= ROUND_OFF).all(), table


def test_a_dynamics_case_solved_statically_names_the_key_using_t(tmp_path):
    """femcheck run of a [dynamics] case file whose load uses t: an error naming the key and
    where its time is; a static case file's t is still the static-problem error."""
    path = write_case(tmp_path, ["0", "q*t"], DYNAMICS)
    with pytest.raises(CaseError, match=r"tractions\[0\]\.value\[1\]: uses t .*femcheck "
                                        r"dynamics --case-file"):
        cases.load_case(path)
    static = write_case(tmp_path, ["0", "q*t"])
    with pytest.raises(CaseError, match=r"tractions\[0\]\.value\[1\]: 't' \(time\) is for "
                                        r"dynamics only: a case file is a static problem"):
        cases.load_case(static)


@pytest.mark.parametrize("dynamics, key, phrase", [
    ({"steps": 10}, "dynamics.dt", "missing"),
    ({"dt": 0.1}, "dynamics", "exactly one of t_end and steps"),
    ({"dt": 0.1, "steps": 10, "t_end": 1.0}, "dynamics", "exactly one of t_end and steps"),
    ({"dt": 0.3, "t_end": 1.0}, "dynamics.t_end", "whole number"),
    ({"dt": 0.1, "steps": 10, "method": "ivp"}, "dynamics.method", "implicit_euler"),
    ({"dt": 0.1, "steps": 10, "mass": "diagonal"}, "dynamics.mass", "lumped"),
    ({"dt": 0.1, "steps": 10, "damping": {"c": 1.0}}, "dynamics.damping", "nu_vis"),
    ({"dt": 0.1, "steps": 10, "probe": "nowhere"}, "dynamics.probe", "tip"),
    ({"dt": 0.1, "steps": 10, "initial_velocity": ["0", "t"]},
     "dynamics.initial_velocity[1]", "'t' (time)"),
    ({"dt": 0.1, "steps": 10, "tau": 1.0}, "dynamics.tau", "unknown key"),
])
def test_a_bad_dynamics_table_names_its_key(tmp_path, dynamics, key, phrase):
    path = write_case(tmp_path, ["0", "q*sin(t)"], dynamics)
    with pytest.raises(CaseError) as raised:
        load_dynamic_case(path)
    assert f"{key}:" in str(raised.value) and phrase in str(raised.value), str(raised.value)


def test_t_outside_the_loads_of_a_dynamics_case_is_refused_naming_the_key(tmp_path):
    """[exact] is a field of x, y, z even in a dynamics case file: t there is named."""
    path = write_case(tmp_path, ["0", "q*sin(t)"], DYNAMICS,
                      exact={"displacement": ["0", "t*x"]})
    with pytest.raises(CaseError, match=r"exact\.displacement\[1\]: 't' \(time\) is for "
                                        r"dynamics only: .*only its loads and prescribed values"):
        load_dynamic_case(path)


def test_a_constant_named_t_is_refused_where_t_is_time(tmp_path):
    path = write_case(tmp_path, ["0", "q"], DYNAMICS, constants={"q": 1.0, "t": 2.0})
    with pytest.raises(CaseError, match=r"constants\.t: t is time"):
        load_dynamic_case(path)


def test_an_unknown_name_in_a_load_of_t_names_the_token(tmp_path):
    path = write_case(tmp_path, ["0", "q*sin(omega*t)"], DYNAMICS)
    with pytest.raises(CaseError, match=r"tractions\[0\]\.value\[1\]: unknown name 'omega' "
                                        r"\(known: .*\bt\b"):
        load_dynamic_case(path)


def test_initial_state_by_expression(tmp_path):
    path = write_case(tmp_path, ["0", "0"], {**DYNAMICS, "initial_displacement": ["0", "1e-3*x"],
                                             "initial_velocity": ["0.01*y", "0"]})
    case = load_dynamic_case(path)
    points = case.problem.mesh.points
    np.testing.assert_array_equal(case.u0.reshape(-1, 2)[:, 1], 1e-3 * points[:, 0])
    np.testing.assert_array_equal(case.v0.reshape(-1, 2)[:, 0], 0.01 * points[:, 1])
    assert case.problem.material.rho == 1.5


# --- the command ---------------------------------------------------------------------------

def test_femcheck_dynamics_runs_a_case_file(tmp_path):
    """The example through the command: level 0, the oracle and scikit-fem, passing;
    its report, trajectories and JUnit XML written."""
    report = tmp_path / "report"
    status = main(["dynamics", "--case-file", str(EXAMPLE), "--adapters", "skfem",
                   "--levels", "0", "--report-dir", str(report)])
    assert status == 0
    table = (report / "trajectories.csv").read_text().splitlines()
    assert len(table) == 1 + 2  # level 0: the oracle's self-check, scikit-fem
    junit = (report / "junit.xml").read_text()
    assert "failures=\"0\"" in junit and "beam/L0/skfem/mode 3" in junit
    page = (report / "index.md").read_text()
    assert "loads vary in time" in page and "Not available here (left out): skfem" not in page
    frequencies = (report / "frequencies.csv").read_text().splitlines()
    assert len(frequencies) == 1 + 2 * 3  # the oracle and scikit-fem, 3 modes


@pytest.mark.parametrize("arguments, phrase", [
    (["--levels", "7"], "not levels of"),
    (["--adapters", "nosuch"], "assemble no matrices"),
])
def test_femcheck_dynamics_case_file_usage_errors(tmp_path, capsys, arguments, phrase):
    status = main(["dynamics", "--case-file", str(EXAMPLE), *arguments,
                   "--report-dir", str(tmp_path / "r")])
    assert status == 2 and phrase in capsys.readouterr().err


def test_a_bad_modes_is_refused_before_anything_is_integrated(tmp_path, capsys, monkeypatch):
    from femcheck import dynamics_crosscheck

    def integrated(*args, **kwargs):
        raise AssertionError("the trajectories were integrated before --modes was checked")
    monkeypatch.setattr(dynamics_crosscheck, "trajectory_comparison", integrated)
    status = main(["dynamics", "--case-file", str(EXAMPLE), "--modes", "0",
                   "--report-dir", str(tmp_path / "r")])
    assert status == 2 and "--modes must be at least 1, got 0" in capsys.readouterr().err


def test_femcheck_run_of_a_load_of_t_is_a_usage_error_naming_the_key(tmp_path, capsys):
    status = main(["run", "--case-file", str(EXAMPLE), "--adapters", "reference",
                   "--report-dir", str(tmp_path / "r"), "--no-cache", "--quiet"])
    assert status == 2
    assert "tractions[0].value[1]: uses t (time)" in capsys.readouterr().err


def test_an_unstable_step_is_a_usage_error_naming_dt(tmp_path, capsys):
    """Explicit Euler without damping amplifies every mode (|1 + ihω| > 1): a step this
    large overflows, and the command says which key, not a traceback."""
    path = write_case(tmp_path, ["0", "-q*sin(w*t)"],
                      {"dt": 0.5, "steps": 3000, "method": "explicit_euler"})
    status = main(["dynamics", "--case-file", str(path), "--adapters", "skfem",
                   "--report-dir", str(tmp_path / "r")])
    error = capsys.readouterr().err
    assert status == 2 and "dynamics.dt" in error and "unstable" in error, error


def test_femcheck_dynamics_refuses_a_case_file_without_dynamics(tmp_path, capsys):
    path = write_case(tmp_path, ["0", "-0.1"])
    status = main(["dynamics", "--case-file", str(path), "--report-dir", str(tmp_path / "r")])
    assert status == 2 and "dynamics: missing" in capsys.readouterr().err
