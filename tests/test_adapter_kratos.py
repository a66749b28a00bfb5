"""Kratos adapter against the oracle: every hand-built Problem and registered case, direct
(Eigen SparseLU, the default; Skyline LU) to round-off, CG + Jacobi and AMGCL CG within
the rtol bound, the patch tests exact, node order checked, the load conventions
(LINE_LOAD per length, the tetrahedron rule) held to the oracle, and the banner kept off
stdout."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from framework_contract import FrameworkContract, moved_node
from hyperelastic_contract import (
    ROTATION_2D,
    STRETCH_2D,
    HyperelasticContract,
    deformation_3d,
    one_cell_at,
)
from test_adapters_crosscheck import (
    assert_agrees,
    iterative_bounds,
    problem_named,
    reference_solution,
    skip_unless_available,
)

from femcheck.adapters import get_adapter

ADAPTER = "kratos"
skip_unless_available(ADAPTER)

class TestKratosContract(FrameworkContract):
    adapter, module = ADAPTER, "KratosMultiphysics"


@pytest.mark.parametrize("key", ["plate-stress", "box-prescribed", "patch3d@0", "cantilever3d@0"])
def test_sparse_lu_equals_reference(key):
    solution = get_adapter(ADAPTER).solve(problem_named(key), {"solver": "sparse-lu"})
    assert solution.solver.name == "sparse-lu"
    assert_agrees(solution, reference_solution(key))


@pytest.mark.parametrize("key", ["plate-stress", "box-prescribed", "cantilever3d@0"])
def test_skyline_lu_equals_reference(key):
    solution = get_adapter(ADAPTER).solve(problem_named(key), {"solver": "skyline-lu"})
    assert solution.solver.name == "skyline-lu"
    assert_agrees(solution, reference_solution(key))


def test_direct_means_sparse_lu():
    solution = get_adapter(ADAPTER).solve(problem_named("box"), {"solver": "direct"})
    assert solution.solver.name == "sparse-lu"


@pytest.mark.parametrize("key", ["plate-strain", "box", "manufactured3d@0", "cantilever3d@0"])
def test_amgcl_within_rtol_bound(key):
    """AMGCL reports no iteration count (None), so this is check_iterative without it."""
    problem, rtol = problem_named(key), 1e-10
    solution = get_adapter(ADAPTER).solve(problem, {"solver": "cg+amgcl", "rtol": rtol})
    assert solution.ok and solution.solver.iterations is None
    q = iterative_bounds(problem, solution.displacement, reference_solution(key).displacement, rtol)
    assert q["residual"] <= 1.01 * rtol and q["energy_error"] <= q["sqrt_kappa"] * 1.01 * rtol, q


@pytest.mark.parametrize("solver", ["cg+jacobi", "cg+amgcl"])
def test_iterative_solves_start_from_zero_and_repeat_exactly(solver):
    """Kratos' CG takes the solution vector it is given as its start: once that was an
    uninitialised KM.Vector(n), and the same solve failed or passed by chance (on this
    cantilever it looked like a stall at 1.7e-8). From zero, two solves agree bit for bit."""
    first, second = (get_adapter(ADAPTER).solve(problem_named("cantilever@0"), {"solver": solver})
                     for _ in range(2))
    assert first.status == second.status == "ok", (first.reason, second.reason)
    assert np.array_equal(first.displacement, second.displacement)
    assert first.solver.residual <= 1e-10


@pytest.mark.parametrize("key", ["plate-strain", "box"])
def test_node_order_mismatch_is_an_error_naming_the_node(key):
    from femcheck.adapters.kratos_adapter import dof_map, kratos, model_part

    KM, _ = kratos()
    problem = problem_named(key)
    part, _ = model_part(KM.Model(), problem, None)
    with pytest.raises(ValueError, match=r"kratos: node 5 is at .* expected"):
        dof_map(part, moved_node(problem, 5))


def test_thick_plate_traction_uses_line_load_per_length():
    """Kratos' LINE_LOAD is per length of line: without the factor h the plate (h = 0.5)
    doubles its traction load. Holds the convention to the oracle at round-off."""
    problem = problem_named("plate-stress")
    assert problem.material.thickness == 0.5
    solution = get_adapter(ADAPTER).solve(problem, {"solver": "direct"})
    assert_agrees(solution, reference_solution("plate-stress"))


def test_tetrahedron_rule_of_order_2_is_only_accurate_to_1e_8():
    """The finding behind INTEGRATION_ORDER 3 in 3D: Kratos' 4-point tetrahedron rule has
    its points to 8 digits, so a linear body force on manufactured3d is 9e-9 off."""
    from femcheck.adapters import kratos_adapter

    key = "manufactured3d@0"
    reference = reference_solution(key)
    original = dict(kratos_adapter.INTEGRATION_ORDER)
    try:
        kratos_adapter.INTEGRATION_ORDER[3] = 2
        truncated = get_adapter(ADAPTER).solve(problem_named(key), {"solver": "direct"})
    finally:
        kratos_adapter.INTEGRATION_ORDER.update(original)
    scale = np.abs(reference.displacement).max()
    error = np.abs(truncated.displacement - reference.displacement).max() / scale
    assert 1e-10 < error < 1e-7, error


def test_banner_stays_off_stdout():
    code = ("import sys; sys.path.insert(0, 'tests'); from adapters import get_adapter; "
            "from adapter_problems import plate; "
            "s = get_adapter('kratos').solve(plate(), {'solver': 'direct'}); "
            "print('status', s.status)")
    child = subprocess.run([sys.executable, "-c", code],
                           capture_output=True, text=True, timeout=300)
    assert child.returncode == 0, child.stderr
    assert child.stdout.splitlines()[0] == "status ok", child.stdout[:500]
    assert "KRATOS" not in child.stdout.upper().replace("DEREGISTERING KRATOSMULTIPHYSICS", "")


class TestKratosHyperelastic(HyperelasticContract):
    """Newton on Kratos' total Lagrangian elements and hyperelastic laws
    (adapters/kratos_nonlinear.py)."""

    adapter = "kratos"


def kratos_law_at(F: np.ndarray, law: str) -> tuple[float, float, float, float]:
    """(Kratos' STRAIN_ENERGY, ½ S:E from its PK2 stress and Green strain, the oracle's ψ,
    μ) at one cell deformed homogeneously by F."""
    from femcheck.adapters.kratos_adapter import (
        KratosSystem,
        dof_map,
        kratos,
        linear_solver,
        model_part,
    )
    from femcheck.adapters.kratos_nonlinear import TOTAL_LAGRANGIAN, hyperelastic_law, set_state
    from femcheck.adapters.lame import lame_parameters

    if law not in get_adapter(ADAPTER).capabilities:
        pytest.skip("Kratos' ConstitutiveLawsApplication is not installed")
    KM, _ = kratos()
    problem = one_cell_at(F, law)
    dim = problem.dim
    part, _ = model_part(KM.Model(), problem, None, TOTAL_LAGRANGIAN[dim],
                         hyperelastic_law(law, dim))
    system = KratosSystem(part, linear_solver("skyline-lu", 1e-10, 1, dim))
    dofs = dof_map(part, problem)
    volume = part.GetElement(1).GetGeometry().DomainSize()
    u = np.zeros(len(system.b))
    u[dofs] = problem.mesh.points @ (F - np.eye(dim)).T
    set_state(part, problem, dofs, u)
    element, info = part.GetElement(1), part.ProcessInfo
    energy = element.CalculateOnIntegrationPoints(KM.STRAIN_ENERGY, info)[0]
    half_s_e = 0.5 * float(np.dot(
        element.CalculateOnIntegrationPoints(KM.PK2_STRESS_VECTOR, info)[0],
        element.CalculateOnIntegrationPoints(KM.GREEN_LAGRANGE_STRAIN_VECTOR, info)[0]))
    psi = get_adapter("reference").solve(problem, {}).strain_energy / volume
    return energy, half_s_e, psi, lame_parameters(problem.material, dim)[1]


@pytest.mark.parametrize("dim", [2, 3])
def test_kratos_stvk_strain_energy_halves_its_mu_term(dim):
    """Kratos 10.4's KirchhoffSaintVenant laws report STRAIN_ENERGY = ½λ tr(E)² + ½μ tr(E²),
    not the potential ½λ tr(E)² + μ tr(E²) of their own stress λ tr(E) I + 2μE (whose
    ½ S:E is ours): the adapter's energy is ½ S:E. When this fails, Kratos changed: the
    adapter's correction must go."""
    F = ROTATION_2D @ STRETCH_2D if dim == 2 else deformation_3d()
    energy, half_s_e, psi, mu = kratos_law_at(F, "stvk")
    E = 0.5 * (F.T @ F - np.eye(dim))
    mu_term = mu * float(np.sum(E * E))
    assert abs(half_s_e - psi) <= 1e-12 * psi
    assert abs(energy - (psi - 0.5 * mu_term)) <= 1e-12 * psi, (energy, psi, mu_term)


@pytest.mark.parametrize("F", [np.eye(2), ROTATION_2D @ STRETCH_2D])
def test_kratos_plane_strain_neo_hookean_strain_energy_lacks_c33(F):
    """Kratos 10.4's HyperElasticPlaneStrain2DLaw reports STRAIN_ENERGY = ψ − μ/2 (even at
    F = I: its I₁ is the 2 × 2 trace, without C₃₃ = 1); the 3D law's is ψ."""
    energy, _, psi, mu = kratos_law_at(F, "neo_hookean")
    assert abs(energy - (psi - 0.5 * mu)) <= 1e-12 * mu, (energy, psi, mu)
    energy_3d, _, psi_3d, _ = kratos_law_at(deformation_3d(), "neo_hookean")
    assert abs(energy_3d - psi_3d) <= 1e-12 * psi_3d
