"""Each framework adapter against the reference oracle on the identical mesh.

Identical discretisation (same P1 mesh, same material law, loads integrated exactly) and a
direct solve leave only round-off between two codes, hence the 1e-10 relative tolerances.
Iterative solves are held to a bound derived from their rtol (see ``iterative_bounds``).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from adapter_problems import box, permuted, plate

from femcheck.adapters import get_adapter
from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution
from femcheck.roundoff import roundoff_tolerance

ROUND_OFF = 1e-10  # identical discretisation + direct solve: only round-off differs
FRAMEWORKS = ["skfem", pytest.param("fenicsx", marks=pytest.mark.fenicsx)]

HAND_BUILT = {
    "plate-stress": lambda: plate(plane="stress"),
    "plate-strain": lambda: plate(plane="strain"),
    "plate-prescribed": lambda: plate(8, 4, plane="strain", prescribed_shift=0.01),
    "box": lambda: box(3),
    "box-prescribed": lambda: box(3, prescribed_shift=0.02),
}


def problem_keys() -> list:
    """The hand-built Problems, then "name@level" for every registered case at its smallest
    suite level (a case needing parameters, or an unimportable cases/, is a skip)."""
    keys = [pytest.param(key, id=key) for key in sorted(HAND_BUILT)]
    try:
        from femcheck import cases

        registry = cases.CASES
    except Exception as error:  # cases/ is written concurrently; say why nothing ran
        skip = pytest.mark.skip(reason=f"cases not importable: {error}")
        return keys + [pytest.param("cases", marks=skip)]
    for name, info in sorted(registry.items()):
        level = min(info.levels) if info.levels else 0
        needs = f"case {name!r} needs parameters {list(info.required)}"
        marks = [pytest.mark.skip(reason=needs)] if info.required else []
        keys.append(pytest.param(f"{name}@{level}", id=f"{name}-{level}", marks=marks))
    return keys


@functools.lru_cache(maxsize=None)
def problem_named(key: str) -> Problem:
    if key in HAND_BUILT:
        return HAND_BUILT[key]()
    from femcheck import cases

    name, level = key.rsplit("@", 1)
    return cases.build(name, int(level))


@functools.lru_cache(maxsize=None)
def reference_solution(key: str) -> Solution:
    # Elimination, as the frameworks do: the reference's Lagrange saddle-point solve is
    # exact in theory but on the cantilever (E = 3e7 next to unit constraint entries) its
    # round-off reaches 5.5e-9, while its elimination solve agrees with skfem to 1.6e-13.
    return get_adapter("reference").solve(problem_named(key),
                                          {"solver": "direct", "dirichlet": "elimination"})


def skip_if_nonlinear(problem: Problem) -> None:
    """A hyperelastic case is compared step by step in test_nonlinear_adapters instead."""
    if problem.nonlinear:
        pytest.skip(f"{problem.name}: law {problem.material.law!r}, a Newton solve "
                    "(compared step by step in test_nonlinear_adapters)")


def solve_or_skip(adapter_name: str, problem: Problem, options: dict) -> Solution:
    adapter = get_adapter(adapter_name)
    ok, reason = adapter.can_solve(problem)
    if not ok:
        pytest.skip(reason)
    solution = adapter.solve(problem, options)
    assert solution.status == "ok", solution.reason
    return solution


def relative_differences(solution: Solution, reference: Solution) -> dict[str, float]:
    """Max nodal differences over the reference's max magnitude; scalars relative."""
    def max_relative(a, b):
        return float(np.abs(a - b).max() / np.abs(b).max())

    energy = abs(reference.strain_energy)
    return {
        "displacement": max_relative(solution.displacement, reference.displacement),
        "reactions": max_relative(solution.reactions, reference.reactions),
        "strain_energy": abs(solution.strain_energy - reference.strain_energy) / energy,
        # relative to the energy scale: the work is zero when only displacements are prescribed
        "external_work": abs(solution.external_work - reference.external_work)
        / max(abs(reference.external_work), energy),
    }


def assert_agrees(solution: Solution, reference: Solution, tolerance: float = ROUND_OFF) -> None:
    differences = relative_differences(solution, reference)
    worst = {k: v for k, v in differences.items() if not v <= tolerance}
    assert not worst, f"{solution.adapter} vs reference beyond {tolerance:g}: {worst}"


def check_direct(adapter_name: str, key: str) -> None:
    problem = problem_named(key)
    skip_if_nonlinear(problem)
    solution = solve_or_skip(adapter_name, problem, {"solver": "direct"})
    assert solution.displacement.shape == (problem.mesh.n_nodes, problem.dim)
    assert set(solution.timings) >= {"mesh", "assembly", "solve", "postprocess"}
    assert solution.solver.name in get_adapter(adapter_name).direct_solvers
    # 1e-10, or ε·κ₁(K_ff) where the system is worse conditioned (a slender beam: κ ≈ 4e6)
    tolerance, _ = roundoff_tolerance(problem)
    assert_agrees(solution, reference_solution(key), tolerance)


@pytest.mark.parametrize("adapter_name", FRAMEWORKS)
@pytest.mark.parametrize("key", problem_keys())
def test_direct_solve_equals_reference(adapter_name, key):
    check_direct(adapter_name, key)


# -- iterative solvers ---------------------------------------------------------------------
def iterative_bounds(problem: Problem, displacement: np.ndarray, reference: np.ndarray,
                     rtol: float):
    """Energy-norm quantities of the iterative result on skfem's condensed system K_ff u_f = b_f.

    With e = u − u_ref (zero on constrained dofs) and r = b_f − K_ff u_f = K_ff e_f:
    ‖e‖_K² = rᵀK⁻¹r ≤ ‖r‖²/λ_min and ‖u‖_K² = bᵀK⁻¹b ≥ ‖b‖²/λ_max, so
    ‖e‖_K/‖u‖_K ≤ √κ · ‖r‖/‖b‖. The energy U = ½uᵀKu changes by eᵀf + ½‖e‖_K² (K u_ref = f
    on free dofs), so |ΔU| ≤ ‖e‖_K ‖f_f‖_{K⁻¹} + ½‖e‖_K².
    """
    import skfem

    from femcheck.adapters.skfem_adapter import assemble

    system = assemble(problem)
    K, b, _, free = skfem.condense(system.K, system.f, x=system.prescribed, D=system.constrained)

    def as_dofs(u: np.ndarray) -> np.ndarray:
        return np.bincount(system.dof_of_node.ravel(), weights=u.ravel(), minlength=len(system.f))

    u, u_ref = as_dofs(displacement)[free], as_dofs(reference)[free]
    lam_min = spla.eigsh(K, 1, sigma=0, which="LM", return_eigenvectors=False)[0]
    lam_max = spla.eigsh(K, 1, which="LA", return_eigenvectors=False)[0]
    e = u - u_ref
    f_free = system.f[free]
    prescribed = system.prescribed[system.constrained]
    return {
        # dolfinx keeps the constrained rows as identity rows with b = prescribed value
        "identity_rows_factor": np.sqrt(1 + (prescribed @ prescribed) / (b @ b)),
        "residual": np.linalg.norm(b - K @ u) / np.linalg.norm(b),
        "sqrt_kappa": np.sqrt(lam_max / lam_min),
        "energy_error": np.sqrt(e @ K @ e) / np.sqrt(u_ref @ K @ u_ref),
        "u_energy_norm": np.sqrt(u_ref @ K @ u_ref),
        "f_dual_norm": np.sqrt(f_free @ spla.spsolve(K.tocsc(), f_free)),
    }


def check_iterative(adapter_name: str, key: str, rtol: float = 1e-10) -> None:
    problem = problem_named(key)
    skip_if_nonlinear(problem)
    solution = solve_or_skip(adapter_name, problem, {"solver": "iterative", "rtol": rtol})
    reference = reference_solution(key)
    assert solution.solver.converged and solution.solver.iterations > 0
    q = iterative_bounds(problem, solution.displacement, reference.displacement, rtol)
    # Each solver stops on ‖r‖ ≤ rtol‖b‖ of its own system. skfem and the reference solve
    # the condensed one; PETSc's also holds identity rows for the constrained dofs with
    # b = prescribed value there (zero residual at the solution), so its ‖b‖ is larger by
    # √(1 + ‖g‖²/‖b_f‖²). 1% slack: solvers test their recursively updated residual.
    factor = q["identity_rows_factor"] if adapter_name == "fenicsx" else 1.0
    effective_rtol = 1.01 * factor * rtol
    assert q["residual"] <= effective_rtol, q
    energy_bound = q["sqrt_kappa"] * effective_rtol
    assert q["energy_error"] <= energy_bound, q
    error_bound = energy_bound * q["u_energy_norm"]
    energy_change_bound = error_bound * q["f_dual_norm"] + 0.5 * error_bound**2
    # + round-off floor: the two energies come from two codes' own K.
    assert abs(solution.strain_energy - reference.strain_energy) <= (
        energy_change_bound + ROUND_OFF * abs(reference.strain_energy)), q


@pytest.mark.parametrize("adapter_name", FRAMEWORKS)
@pytest.mark.parametrize("key", problem_keys())
def test_iterative_solve_within_rtol_bound(adapter_name, key):
    check_iterative(adapter_name, key)


def test_iterative_bound_catches_an_unconverged_solve():
    """Negative test: a CG stopped far too early must fail the rtol-derived bound."""
    problem = problem_named("plate-strain")
    loose = get_adapter("skfem").solve(problem, {"solver": "iterative", "rtol": 1e-3})
    oracle = reference_solution("plate-strain").displacement
    q = iterative_bounds(problem, loose.displacement, oracle, 1e-10)
    assert q["residual"] > 1.01e-10 and q["energy_error"] > q["sqrt_kappa"] * 1.01e-10


# -- plane stress versus plane strain ------------------------------------------------------
@pytest.mark.parametrize("adapter_name", FRAMEWORKS)
@pytest.mark.parametrize("key,wrong", [("plate-stress", "strain"), ("plate-strain", "stress")])
def test_cross_check_catches_plane_mode_confusion(adapter_name, key, wrong):
    problem = problem_named(key)
    confused = solve_or_skip(adapter_name, problem, {"solver": "direct", "plane": wrong})
    with pytest.raises(AssertionError, match="beyond"):
        assert_agrees(confused, reference_solution(key))
    # ν = 0.3: λ differs by a factor (1−ν)²/(1−2ν) ≈ 1.2, far above round-off.
    assert relative_differences(confused, reference_solution(key))["displacement"] > 1e-3


# -- node numbering ------------------------------------------------------------------------
@pytest.mark.parametrize("adapter_name", ["reference", *FRAMEWORKS])
@pytest.mark.parametrize("key", ["plate-prescribed", "box-prescribed"])
def test_renumbered_nodes_keep_their_displacements(adapter_name, key):
    check_renumbered(adapter_name, key)


def check_renumbered(adapter_name: str, key: str) -> None:
    """Renumbering the Problem's nodes moves displacements and reactions with them."""
    original = reference_solution(key)
    renumbered, new_of_old = permuted(problem_named(key), seed=3)
    solution = solve_or_skip(adapter_name, renumbered, {"solver": "direct"})
    scale = np.abs(original.displacement).max()
    # node i of the original is node new_of_old[i] of the renumbered Problem
    difference = np.abs(solution.displacement[new_of_old] - original.displacement).max()
    assert difference <= ROUND_OFF * scale
    assert np.abs(solution.reactions[new_of_old] - original.reactions).max() <= ROUND_OFF * np.abs(
        original.reactions).max()


# -- shared by the framework adapters' test modules --------------------------------------

def skip_unless_available(adapter_name: str) -> None:
    """Skip the calling module, with the import error, when the framework is not here."""
    ok, reason = get_adapter(adapter_name).available()
    if not ok:
        pytest.skip(reason, allow_module_level=True)


#: P1 contains linear fields: a direct solve of the small, well-conditioned patch systems
#: reproduces the exact field to rounding (as test_reference_patch holds the oracle).
PATCH_ROUND_OFF = 1e-12


def check_patch_exact(adapter_name: str, key: str) -> None:
    """The adapter's displacement equals the patch case's exact linear field at every node."""
    problem = problem_named(key)
    solution = solve_or_skip(adapter_name, problem, {"solver": "direct"})
    exact = problem.exact.displacement(problem.mesh.points)
    error = np.abs(solution.displacement - exact).max() / np.abs(exact).max()
    assert error <= PATCH_ROUND_OFF, (f"{adapter_name} on {key}: {error:.2e} "
                                      f"from the exact linear field")
