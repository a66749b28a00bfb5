"""The stress studies' core functions on tiny sizes, and ``femcheck stress`` end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from femcheck import cases
from femcheck.cli import main
from femcheck.stress.conditioning import (
    box_problem,
    conditioning_slopes,
    conditioning_study,
    extreme_eigenvalues,
)
from femcheck.stress.critical_step import (
    bisect_critical_step,
    critical_step_study,
    is_stable,
    omega_max,
    omega_max_bound,
)
from femcheck.stress.locking import (
    locking_study,
    stream_displacement,
    stream_gradient,
    stream_problem,
)
from femcheck.stress.quality import cap_mesh, radius_ratio, simplex_angles, stretched_mesh
from femcheck.stress.scale_invariance import dimensionless, scale_invariance_study, scaled_problem
from femcheck.usage import EXIT_PASS, EXIT_USAGE

# --- critical time step ----------------------------------------------------------------------

def test_critical_step_matches_the_omega_max_bound():
    table = critical_step_study(levels=(0,), masses=("lumped",), n_steps=1000, bracket=1.005)
    row = table.iloc[0]
    # the brief's band: the 0.5 % bisection bracket plus the growth a 1000-step run can show
    assert row["measured_over_bound"] == pytest.approx(1.0, abs=0.02)
    # the same eigenvalues by two routes (ω_max formula vs the dense damped spectrum)
    assert row["h_bound_spectrum"] == pytest.approx(row["h_bound_omega_max"], rel=1e-8)
    assert row["h_undamped_spectrum"] == 0.0
    assert row["implicit_energy_monotone"] and row["implicit_max_energy_ratio"] <= 1.0


def test_explicit_euler_above_the_bound_is_unstable():
    from femcheck.contracts.validation import constrained_dofs

    problem = cases.build("report5_block", 0)
    damping = (20.0, 0.35)
    bound = omega_max_bound(omega_max(problem, "lumped"), 20.0 / 30.0)
    u0 = np.random.default_rng(1).standard_normal(problem.n_dofs)
    u0[constrained_dofs(problem)[0]] = 0.0
    assert is_stable(problem, 0.95 * bound, "lumped", damping, u0, 1000)
    assert not is_stable(problem, 1.05 * bound, "lumped", damping, u0, 1000)


def test_omega_max_bound_formula():
    beta = 0.5
    assert omega_max_bound(1.0, beta) == beta  # underdamped: h ≤ β for every mode
    omega = 40.0
    h = omega_max_bound(omega, beta)
    kappa = np.roots([1.0, beta * omega**2, omega**2])  # κ² + βω²κ + ω² = 0
    assert np.abs(1.0 + h * kappa).max() == pytest.approx(1.0, rel=1e-12)  # on the stability edge


def test_bisection_refuses_an_unstable_start():
    problem = cases.build("report5_block", 0)
    with pytest.raises(ValueError, match="unstable already"):
        bisect_critical_step(problem, "lumped", (20.0, 0.35), start=1.0, n_steps=100)


# --- locking ---------------------------------------------------------------------------------

def test_locking_fraction_decreases_with_nu_on_one_diagonal_meshes():
    table = locking_study(nus=(0.3, 0.45, 0.49, 0.4999), cantilever_levels=(0,), stream_sizes=(8,),
                          diagonals=("right", "crossed"))
    for (problem, diagonal), part in table.groupby(["problem", "diagonal"]):
        fractions = part["fraction"].to_numpy()
        if diagonal == "right":
            assert np.all(np.diff(fractions) < 0), problem
            assert fractions[-1] < 0.25 * fractions[0], problem  # locked (measured ≤ 0.19×)
        else:
            # crossed meshes: no locking; the fraction moves by under 10 % (measured ≤ 8 %)
            assert fractions[-1] == pytest.approx(fractions[0], rel=0.1), problem


def test_stream_solution_is_divergence_free_and_converges():
    x = np.random.default_rng(0).random((20, 2))
    gradient = stream_gradient(x)
    assert np.abs(gradient[:, 0, 0] + gradient[:, 1, 1]).max() <= 1e-15
    step = 1e-6
    numeric = np.stack([(stream_displacement(x + step * e) - stream_displacement(x - step * e))
                        / (2 * step) for e in np.eye(2)], axis=2)
    np.testing.assert_allclose(numeric, gradient, atol=1e-9)  # central differences: O(step²)
    from femcheck.stress.locking import displacement_fraction

    errors = [displacement_fraction(stream_problem(n, 0.3), "ux")["l2_rel_error"] for n in (8, 16)]
    # a wrong body force would stall the error; P1 in L2 is O(h²): rate band 2 ± 0.3
    assert math.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.3)


# --- conditioning ----------------------------------------------------------------------------

def test_condition_number_and_iterations_grow_with_aspect_ratio_and_refinement():
    table = conditioning_study(sizes=(4, 8, 16), nus=(0.3, 0.49), aspects=(1, 4, 16), n=8)
    stretched = table[table["series"] == "aspect-cells"]
    assert np.all(np.diff(stretched["kappa2"]) > 0)
    assert np.all(np.diff(stretched["cg_amg_iterations"]) > 0)
    assert table["cg_converged"].all()
    slopes = conditioning_slopes(table).set_index("series")
    assert slopes.loc["h", "kappa2_exponent"] == pytest.approx(2.0, abs=0.3)  # κ ∝ h⁻²


def test_extreme_eigenvalues_dense_and_sparse_agree(monkeypatch):
    import femcheck.stress.conditioning as conditioning

    problem = box_problem(8, width=4.0)
    dense = extreme_eigenvalues(problem)
    monkeypatch.setattr(conditioning, "DENSE_FREE_DOFS", 0)
    sparse = extreme_eigenvalues(problem)
    np.testing.assert_allclose(sparse, dense, rtol=1e-7)  # eigsh to tol 1e-8


# --- scale invariance ------------------------------------------------------------------------

def test_scale_invariance_holds_for_moderate_scales():
    table = scale_invariance_study(
        cases_and_levels=(("cantilever", 0, {"L": 4.0, "D": 1.0, "E": 1.0, "P": 1.0}),),
        moduli=(1e-3, 1e6), lengths=(1e-3, 1e3))
    assert table["passed"].all()
    assert (table["validation"] == "ok").all()


def test_an_inconsistent_scaling_is_caught():
    """Negative: forget to scale the prescribed displacements and the answer changes."""
    from dataclasses import replace

    from femcheck import reference

    base = cases.build("cantilever", 0, L=4.0, D=1.0, E=1.0, P=1.0)
    good = scaled_problem(base, 1e3, 1e6)
    wrong = replace(good, dirichlet=base.dirichlet)
    u0, _ = dimensionless(base, reference.solve(base), 1.0, 1.0)
    u_good, _ = dimensionless(good, reference.solve(good), 1e3, 1e6)
    u_wrong, _ = dimensionless(wrong, reference.solve(wrong), 1e3, 1e6)
    assert np.abs(u_good - u0).max() <= 1e-10 * np.abs(u0).max()  # consistent: round-off × κ
    assert np.abs(u_wrong - u0).max() > 1e-3 * np.abs(u0).max()


# --- element quality -------------------------------------------------------------------------

def test_quality_measures_of_known_shapes():
    equilateral = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, math.sqrt(3) / 2]])
    regular = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    one = np.array([[0, 1, 2]]), np.array([[0, 1, 2, 3]])
    assert radius_ratio(equilateral, one[0])[0] == pytest.approx(1.0, rel=1e-14)
    assert radius_ratio(regular, one[1])[0] == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(simplex_angles(regular, one[1]), math.degrees(math.acos(1 / 3)),
                               rtol=1e-14)
    # four nearly coplanar
    sliver = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-3]], float)
    assert radius_ratio(sliver, one[1])[0] < 1e-2
    assert simplex_angles(sliver, one[1]).max() > 179.0
    assert radius_ratio(np.array([[0, 0], [1, 0], [2, 0]], float), one[0])[0] == 0.0  # degenerate


def test_cap_and_stretched_meshes_have_the_stated_angles():
    for ratio in (2, 8):
        caps = simplex_angles(cap_mesh(4, ratio).points, cap_mesh(4, ratio).cells)
        assert caps.max() == pytest.approx(2 * math.degrees(math.atan(ratio / 2)), rel=1e-12)
        np.testing.assert_allclose(caps.sum(axis=1), 180.0, rtol=1e-12)
        stretched = stretched_mesh(4, ratio)
        assert (simplex_angles(stretched.points, stretched.cells).max()
                == pytest.approx(90.0, rel=1e-12))


# --- the command -----------------------------------------------------------------------------

def test_stress_command_writes_its_report(tmp_path):
    folder = tmp_path / "stress"
    status = main(["stress", "--size", "tiny", "--studies", "locking,quality,scaling",
                   "--report-dir", str(folder), "--quiet"])
    assert status == EXIT_PASS
    for name in ("index.md", "index.html", "results.json", "locking.csv", "quality.csv",
                 "scaling.csv", "scaling_summary.csv", "locking.png"):
        assert (folder / name).is_file(), name
    record = json.loads((folder / "results.json").read_text())
    assert set(record) == {"locking", "quality", "scaling"}
    assert any(f["status"] == "warn" and "LOCKS" in f["text"]
               for f in record["locking"]["findings"])
    assert "data:image/png;base64" in (folder / "index.html").read_text()


def test_stress_command_rejects_an_unknown_study(tmp_path, capsys):
    assert main(["stress", "--studies", "nonsense", "--report-dir", str(tmp_path)]) == EXIT_USAGE
    assert "nonsense" in capsys.readouterr().err
