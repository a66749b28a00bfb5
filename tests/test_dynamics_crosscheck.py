"""Dynamics cross-checks between frameworks (femcheck.dynamics_crosscheck, adapters.matrices).

Measured (femcheck dynamics): every framework's K, M, lumped M, C and f
equal the oracle's to ≤ 2e-15 relative; the trajectories under the oracle's implicit Euler
agree to ≤ 2e-12 (report5_block, cantilever3d) and 3.5e-10 (the slender beam, whose
bending is sensitive to K's rounding); the lowest three ω agree to ≤ 2e-8 (mode 1, level
3) — each below its derived tolerance (``frequency_tolerance``, ``Scene.tolerance``).
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest
from adapter_problems import box, permuted, plate

from femcheck import cases
from femcheck.adapters import get_adapter
from femcheck.adapters.base import shift_invert_frequencies
from femcheck.adapters.matrices import assemble_matrices, matrix_frameworks
from femcheck.cases.dynamic_scenes import CANTILEVER_BETA_L
from femcheck.compare import max_norm_relative_difference
from femcheck.contracts.problem import Material, Mesh, Problem
from femcheck.dynamics_crosscheck.frequencies import frequency_table
from femcheck.dynamics_crosscheck.integration import simulate_matrices
from femcheck.dynamics_crosscheck.matrix_comparison import matrix_comparison
from femcheck.dynamics_crosscheck.scenes import SCENES, Scene
from femcheck.dynamics_crosscheck.trajectories import compare_trajectories, trajectory_comparison

FRAMEWORKS = ["skfem", pytest.param("fenicsx", marks=pytest.mark.fenicsx)]
#: identical discretisation and exact integration: the matrices differ by round-off only
MATRIX_TOLERANCE = 1e-12
VISCOUS = (20.0, 0.35)  # slide 42's Kelvin–Voigt constants (c, ν_vis)


@functools.lru_cache(maxsize=None)
def scene(name: str) -> Scene:
    return SCENES[name]()


@functools.lru_cache(maxsize=None)
def matrices_of(framework: str, scene_name: str):
    """A framework's matrices of a scene, with the scene's own damping (or none)."""
    s = scene(scene_name)
    return assemble_matrices(framework, s.problem, s.damping)


@functools.lru_cache(maxsize=None)
def oracle_trajectory(scene_name: str):
    return scene(scene_name).simulate(matrices_of("reference", scene_name))


def matrix_problems() -> dict[str, Problem]:
    """The scenes' Problems plus hand-built ones with every load type, a prescribed
    non-zero Dirichlet value, a per-component roller, and a renumbered mesh."""
    problems = {name: scene(name).problem for name in SCENES}
    problems["plate-prescribed"] = plate(8, 4, plane="strain", prescribed_shift=0.01)
    problems["plate-permuted"] = permuted(plate(6, 3, plane="stress"), seed=3)[0]
    problems["box-prescribed"] = box(3, prescribed_shift=0.02)
    return problems


# --- matrices ----------------------------------------------------------------------------------

@pytest.mark.parametrize("framework", FRAMEWORKS)
@pytest.mark.parametrize("key", sorted(matrix_problems()))
def test_matrices_equal_the_oracle(framework, key):
    problem = matrix_problems()[key]
    table = matrix_comparison(problem, VISCOUS, (framework,))
    assert set(table["matrix"]) == {"K", "M", "M_lumped", "C", "f"}
    worst = table.set_index("matrix")["difference"]
    assert (worst <= MATRIX_TOLERANCE).all(), worst.to_dict()
    # the Dirichlet dofs and values map back to the identical node-major dofs
    assert table["same_dirichlet"].all()


def test_lumped_mass_is_the_slides_split_of_each_element():
    problem = scene("report5_block").problem
    lumped = assemble_matrices("skfem", problem).M_lumped.diagonal()
    # a third of each triangle's mass ρh|T| on each of its nodes (FORMULATION §5), per component
    points, cells = problem.mesh.points, problem.mesh.cells
    e1, e2 = points[cells[:, 1]] - points[cells[:, 0]], points[cells[:, 2]] - points[cells[:, 0]]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    m = problem.material
    expected = np.bincount(cells.ravel(), np.repeat(m.rho * m.thickness * area / 3, 3))
    np.testing.assert_allclose(lumped[0::2], expected, rtol=1e-13)  # sums of ≤ 6 terms
    np.testing.assert_allclose(lumped[1::2], expected, rtol=1e-13)


def test_a_wrong_mass_matrix_is_seen_in_the_matrix_comparison():
    good = matrices_of("skfem", "report5_block")
    oracle = matrices_of("reference", "report5_block")
    # lumped in place of consistent: entries differ by O(1) of the diagonal
    assert max_norm_relative_difference(good.M_lumped, oracle.M) > 0.1
    assert max_norm_relative_difference(1.001 * good.M, oracle.M) > 1e3 * MATRIX_TOLERANCE


# --- one integrator on every framework's matrices ----------------------------------------------

@pytest.mark.parametrize("name", sorted(SCENES))
def test_the_matrix_stepper_is_the_oracles_implicit_euler(name):
    s = scene(name)
    mine, theirs = oracle_trajectory(name), s.simulate_reference()
    assert mine.times.size == theirs.times.size == round(s.t_end / s.dt) + 1
    # the same steps (ImplicitEuler) and the same energy account on the same matrices:
    # only the order of floating-point sums may differ, hence 1e-12 of each quantity's scale
    for field in ("kinetic", "strain", "dissipated", "external_work", "constraint_work",
                  "numerical"):
        a, b = getattr(mine, field), getattr(theirs, field)
        assert np.abs(a - b).max() <= 1e-12 * max(np.abs(theirs.energy).max(), 1e-300), field
    p = s.probe
    assert np.abs(mine.probes[p] - theirs.probes[p]).max() <= 1e-12 * np.abs(theirs.probes[p]).max()


def test_the_matrix_stepper_is_the_oracles_explicit_euler():
    from femcheck.reference.dynamics import simulate

    s = scene("report5_block")
    matrices = matrices_of("reference", "report5_block")
    kwargs = dict(t_end=0.02, dt=1e-3, method="explicit_euler", load_schedule=s.load_schedule)
    mine = simulate_matrices(matrices, **kwargs, probes={s.probe: s.probe_dof})
    theirs = simulate(s.problem, **kwargs, damping=s.damping)
    # same Baumgarte saddle solve per step: round-off only
    np.testing.assert_allclose(mine.probes[s.probe], theirs.probes[s.probe], rtol=1e-12,
                               atol=1e-12 * np.abs(theirs.probes[s.probe]).max())
    np.testing.assert_allclose(mine.numerical, theirs.numerical, rtol=1e-12,
                               atol=1e-12 * np.abs(theirs.energy).max())


@pytest.mark.parametrize("framework", FRAMEWORKS)
@pytest.mark.parametrize("name", sorted(SCENES))
def test_trajectories_agree_between_frameworks(framework, name):
    s = scene(name)
    differences = compare_trajectories(s.simulate(matrices_of(framework, name)),
                                          oracle_trajectory(name), s.probe)
    tolerance = s.tolerance()  # max(1e-10, (2 + ω₁t)·s₁): see Scene.tolerance
    for key in ("probe_difference", "energy_difference", "dissipation_difference"):
        assert differences[key] <= tolerance, (key, differences[key], tolerance)
    if name != "slender_cantilever":  # stocky bodies: round-off far below the floor
        assert differences["probe_difference"] <= 1e-11
    # the motion is real: the probe moves and energy is there to compare
    assert differences["probe_max"] > 0 and differences["energy_max"] > 0


def test_trajectory_comparison_table_covers_every_scene():
    table = trajectory_comparison(frameworks=("reference", "skfem"))
    assert len(table) == 2 * len(SCENES)
    assert table["agrees"].all(), table
    reference_rows = table[table["framework"] == "reference"]
    assert (reference_rows["against"] == "simulate").all()


def test_a_wrong_density_is_seen_in_the_trajectory():
    name = "cantilever3d"
    good = matrices_of("skfem", name)
    wrong = replace(good, M=1.01 * good.M)  # a framework reading ρ 1 % too high
    differences = compare_trajectories(scene(name).simulate(wrong), oracle_trajectory(name),
                                          scene(name).probe)
    # the period grows by 0.5 %: after about one period the tip is off by a few percent
    assert differences["probe_difference"] > 1e3 * scene(name).tolerance()


# --- natural frequencies -----------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def frequency_rows(frameworks: tuple[str, ...], levels=(0, 1, 2), mass="consistent"):
    return frequency_table(levels, ("reference", *frameworks), mass=mass)


@pytest.mark.parametrize("framework", FRAMEWORKS)
def test_frequencies_agree_with_the_oracle(framework):
    table = frequency_rows((framework,))
    rows = table[table["framework"] == framework]
    assert len(rows) == 9  # 3 levels × 3 modes
    # tolerance = max(1e-10, 2·sensitivity) (frequency_tolerance): ≤ 1.3e-8 for mode 1 at
    # level 2, the slender beam's eigenvalue round-off (measured ≤ 2.8e-9 here)
    assert (rows["difference"] <= rows["tolerance"]).all(), rows
    assert rows["agrees"].all()
    assert rows["tolerance"].max() <= 2e-8  # ~1e-8: the eigenproblem's conditioning, no more


@pytest.mark.parametrize("framework", FRAMEWORKS)
def test_lumped_frequencies_agree_with_the_oracle(framework):
    table = frequency_rows((framework,), (1,), "lumped")
    rows = table[table["framework"] == framework]
    assert (rows["difference"] <= rows["tolerance"]).all(), rows


@pytest.mark.parametrize("framework", ["reference", *FRAMEWORKS])
def test_frequencies_converge_to_euler_bernoulli(framework):
    table = frequency_rows(() if framework == "reference" else (framework,))
    rows = table[table["framework"] == framework]
    error = rows.pivot(index="level", columns="mode", values="eb_error").to_numpy()
    # levels 0, 1, 2: ω/ω_EB − 1 falls for every mode (measured 36→10→2.5 %, 34→8.8→1.4 %,
    # 31→6.8→−0.4 %): P1 triangles lock in bending on the coarse meshes, less as h halves
    assert np.all(np.abs(error[1:]) < np.abs(error[:-1]))
    differences = error[:-1] - error[1:]
    order = np.log2(differences[0] / differences[1])
    # the P1 eigenvalue rate is 2; pre-asymptotic on these locking meshes (measured 1.79,
    # 1.82, 1.83): band [1.6, 2.2]
    assert np.all((order > 1.6) & (order < 2.2)), order
    # Richardson (order 2) lands on the 2D-elasticity beam limit, below Euler–Bernoulli by
    # shear and rotary inertia: first-order Timoshenko ½(β_nL)²(r/L)²(1 + E/κG) = 0.15,
    # 0.95, 2.65 %; measured extrapolations 0.0, −1.1, −2.9 % (band ±0.5 points for the
    # pre-asymptotic remainder and the higher-order Timoshenko terms)
    extrapolated = error[-1] - differences[-1] / 3
    p = cases.build("slender_cantilever", 0).params
    beta = np.asarray(CANTILEVER_BETA_L[:3])
    slenderness = p["D"] ** 2 / 12 / p["L"] ** 2
    timoshenko = 0.5 * beta**2 * slenderness * (1 + 2 * (1 + p["nu"]) / (5 / 6))
    assert np.all(np.abs(extrapolated + timoshenko) <= 0.005), (extrapolated, -timoshenko)


def wrong_mass_solver(how: str):
    """eigsh on scikit-fem's matrices with one deliberate mass mistake."""
    def solve(problem, n_modes, mass):
        m = assemble_matrices("skfem", problem)
        wrong = (replace(m, M=1.01 * m.M) if how == "density"
                 else replace(m, M=m.M_lumped))  # lumped where consistent is asked for
        return shift_invert_frequencies(wrong, n_modes, mass)
    return solve


@pytest.mark.parametrize("how", ["density", "lumped-for-consistent"])
def test_a_wrong_mass_is_detected_by_the_frequency_comparison(how):
    table = frequency_table((0, 2), ("reference",), solvers={"wrong": wrong_mass_solver(how)})
    rows = table[table["framework"] == "wrong"]
    # ρ 1 % high lowers every ω by 0.50 %; lumping lowers them by 0.048–0.74 % at level 0 and
    # 0.003–0.048 % at level 2 (a smaller change on finer meshes): measured ≥ 2.4e3 times
    # each mode's round-off tolerance, so a margin of 100 leaves no doubt
    assert not rows["agrees"].any(), rows
    assert (rows["difference"] > 100 * rows["tolerance"]).all(), rows


# --- bad input ---------------------------------------------------------------------------------

def test_bad_input_is_named():
    problem = scene("report5_block").problem
    with pytest.raises(KeyError, match="abaqus.*valid: reference, skfem, fenicsx"):
        assemble_matrices("abaqus", problem)
    with pytest.raises(ValueError, match="c = -1.0"):
        assemble_matrices("skfem", problem, (-1.0, 0.3))
    with pytest.raises(ValueError, match="ν_vis = 0.5"):
        assemble_matrices("skfem", problem, (20.0, 0.5))
    with pytest.raises(ValueError, match="damping must be"):
        assemble_matrices("skfem", problem, 20.0)
    rod = Problem(name="rod", level=0, mesh=Mesh(np.array([[0.0], [1.0]]), np.array([[0, 1]])),
                  material=Material(E=1.0, nu=0.0))
    with pytest.raises(ValueError, match="2D and 3D only"):
        assemble_matrices("skfem", rod)
    matrices = matrices_of("skfem", "report5_block")
    with pytest.raises(ValueError, match="whole number"):
        simulate_matrices(matrices, t_end=1.0, dt=0.3)
    with pytest.raises(ValueError, match="dt = 0.0 must be"):
        simulate_matrices(matrices, t_end=1.0, dt=0.0)
    with pytest.raises(ValueError, match="method must be"):
        simulate_matrices(matrices, t_end=1.0, dt=0.5, method="rk4")
    with pytest.raises(ValueError, match=f"u0 must hold {matrices.n_dofs}"):
        simulate_matrices(matrices, t_end=1.0, dt=0.5, u0=np.zeros(3))
    with pytest.raises(ValueError, match="mass must be"):
        matrices.mass("diagonal")
    assert set(matrix_frameworks()) == {"reference", "skfem", "fenicsx", "ngsolve", "felupe",
                                        "nutils", "mfem", "getfem", "kratos", "sfepy"}


def test_the_command_prints_the_three_tables(capsys, tmp_path):
    from femcheck.cli import main

    status = main(["dynamics", "--levels", "0", "--report-dir", str(tmp_path)])
    out = capsys.readouterr().out
    for heading in ("## Matrices", "## Trajectories", "## Natural frequencies"):
        assert heading in out
    assert "| slender_cantilever | 0 | skfem | reference |" in out
    # every row of every table agrees but Kratos' tetrahedron mass (KRATOS_TET_MASS in
    # test_framework_dynamics), which the verdict then reports as a failure
    disagreeing = [line for line in out.splitlines() if "False" in line]
    assert all("kratos" in line and "cantilever3d" in line for line in disagreeing), disagreeing
    assert status == (1 if disagreeing else 0)


def test_femcheck_dynamics_writes_its_report_and_passes(tmp_path):
    from femcheck.cli import main

    status = main(["dynamics", "--levels", "0", "--report-dir", str(tmp_path)])
    for name in ("index.md", "index.html", "matrices.csv", "trajectories.csv", "frequencies.csv",
                 "junit.xml"):
        assert (tmp_path / name).is_file()
    kratos = get_adapter("kratos").available()[0]  # its tetrahedron mass: test_framework_dynamics
    assert status == (1 if kratos else 0)
    assert ("FAIL" if kratos else "PASS") in (tmp_path / "index.md").read_text()
