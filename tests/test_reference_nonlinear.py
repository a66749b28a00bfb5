"""The oracle's nonlinear elasticity (reference.nonlinear): tangent, limits, invariance, Newton.

Each test checks one property the slides' formulation (FORMULATION §6) implies, with the
reason for its tolerance beside it.
"""

from dataclasses import replace

import numpy as np
import pytest

from femcheck import reference
from femcheck.contracts.problem import Dirichlet, Material, Problem, Traction
from femcheck.contracts.validation import InvalidLoadSteps, constrained_dofs
from femcheck.reference.loads import external_force
from femcheck.reference.nonlinear import (
    InvertedElement,
    NewtonSettings,
    hyperelastic_body,
    solve_nonlinear,
)
from femcheck.reference.nonlinear.energies import Law, law_of, linear_tangent
from femcheck.reference.nonlinear.newton import (
    ENERGY_ROUND_OFF,
    LoadPath,
    NewtonFailure,
    newton_solve,
    solve_load_steps,
)
from femcheck.reference.samples import box_mesh, rectangle_mesh

LAWS = ("linear", "stvk", "neo_hookean")


def bar(dim: int, law: str, load: float = 0.0, jitter: float = 0.2) -> Problem:
    """A bar clamped on the left, with a transverse end traction ``load`` on the right."""
    if dim == 2:
        mesh = rectangle_mesh(6, 2, lengths=(3.0, 1.0), jitter=jitter, seed=1)
        material = Material(E=100.0, nu=0.3, plane="strain", thickness=0.5, law=law)
    else:
        mesh = box_mesh(4, 2, 2, lengths=(2.0, 1.0, 1.0), jitter=jitter, seed=2)
        material = Material(E=100.0, nu=0.3, law=law)
    traction = np.zeros(dim)
    traction[1] = load
    return Problem("bar", 0, mesh, material,
                   dirichlet=(Dirichlet("left", tuple(range(dim))),),
                   tractions=(Traction("right", traction),))


def slope(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


# ----------------------------------------------------------------------------- Taylor test


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", LAWS)
def test_taylor_remainders_fall_as_eps_squared(dim, law):
    """U(u+εv) − U(u) − ε∇U·v and ∇U(u+εv) − ∇U(u) − ε∇²U v fall as ε² (while the
    first-order differences fall as ε): the gradient is U's and the tangent ∇U's."""
    body = hyperelastic_body(bar(dim, law))
    rng = np.random.default_rng(7)
    u = 0.1 * rng.standard_normal(body.n_dofs)  # strains of ~10 %: well inside J > 0
    v = rng.standard_normal(body.n_dofs)
    U, g, K = body.energy(u), body.gradient(u), body.hessian(u)
    eps = np.logspace(-3, -5, 5)  # small enough for ε∇U·v to lead, large against round-off
    energy_first = [abs(body.energy(u + e * v) - U) for e in eps]
    energy_second = [abs(body.energy(u + e * v) - U - e * g @ v) for e in eps]
    gradient_second = [np.linalg.norm(body.gradient(u + e * v) - g - e * (K @ v)) for e in eps]
    assert 0.9 <= slope(eps, energy_first) <= 1.1
    if law == "linear":  # U is quadratic: its Taylor remainder is exactly ½ε²vᵀKv
        assert np.allclose(energy_second, 0.5 * eps ** 2 * (v @ K @ v), rtol=1e-6)
        assert max(gradient_second) <= 1e-10 * np.linalg.norm(K @ v)  # ∇U linear: round-off
        return
    # the band: a pure ε² law has slope 2; the ε³ term adds its few % at ε = 1e-3
    assert 1.9 <= slope(eps, energy_second) <= 2.1
    assert 1.9 <= slope(eps, gradient_second) <= 2.1


def test_taylor_test_catches_a_wrong_tangent():
    """The negative test: a tangent missing its geometric stiffness (δ_ik S_JL) leaves a
    gradient remainder that falls only as ε."""
    body = hyperelastic_body(bar(2, "stvk"))
    rng = np.random.default_rng(8)
    u, v = 0.1 * rng.standard_normal(body.n_dofs), rng.standard_normal(body.n_dofs)
    linear_part = hyperelastic_body(bar(2, "linear")).hessian(u)  # no S, no F: wrong
    g = body.gradient(u)
    eps = np.logspace(-2, -4, 5)
    remainder = [np.linalg.norm(body.gradient(u + e * v) - g - e * (linear_part @ v))
                 for e in eps]
    assert slope(eps, remainder) < 1.2


@pytest.mark.parametrize("law", LAWS)
def test_tangent_is_symmetric_to_round_off(law):
    body = hyperelastic_body(bar(3, law))
    K = body.hessian(0.05 * np.random.default_rng(3).standard_normal(body.n_dofs))
    # the pattern mirrors the upper blocks: every matrix it builds is exactly symmetric
    assert abs(K - K.T).max() == 0.0


# ----------------------------------------------------------------------------- linear limits


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_law_by_newton_is_the_linear_oracle(dim):
    """The linear law's energy is quadratic: one Newton step is K u = f, the same
    discretisation as reference.solve solved directly, so they agree to 1e-10."""
    problem = bar(dim, "linear", load=0.5)
    nonlinear = solve_nonlinear(problem)
    linear = reference.solve(problem, dirichlet="elimination")
    assert nonlinear.steps[-1].iterations == 1
    scale = np.abs(linear.displacement).max()
    assert np.abs(nonlinear.displacement - linear.displacement).max() <= 1e-10 * scale
    assert nonlinear.strain_energy == pytest.approx(linear.strain_energy, rel=1e-10)
    assert np.abs(nonlinear.reactions - linear.reactions).max() <= 1e-10 * np.abs(
        linear.reactions).max()


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
def test_small_load_limit_approaches_the_linear_solution_as_load_squared(dim, law):
    """u_nonlinear(s) − u_linear(s) = O(s²): the linear model is the first-order term."""
    loads = np.array([1e-3, 2e-3, 4e-3, 8e-3])
    differences = []
    for load in loads:
        problem = bar(dim, law, load=load)
        u = solve_nonlinear(problem).displacement
        u_linear = reference.solve(problem).displacement
        differences.append(np.abs(u - u_linear).max())
    # the band around 2: the s³ term is 1e-2 of the s² term at these loads
    assert 1.95 <= slope(loads, differences) <= 2.05
    assert differences[0] > 0  # the models do differ: a linear solve would give exactly 0


# ----------------------------------------------------------------------------- rotations


def rotation(angle: float, dim: int) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    if dim == 2:
        return np.array([[c, -s], [s, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # about z


def rotated_bar_energies(dim: int, law: str, degrees: float) -> list[float]:
    """The bar's left end turned rigidly by λθ through its Dirichlet data, the rest free,
    in steps of at most 10°: the strain energy at each step."""
    problem = bar(dim, law)
    body = hyperelastic_body(problem)
    points = problem.mesh.points
    nodes = problem.mesh.boundary_nodes("left")
    dofs = (nodes[:, None] * dim + np.arange(dim)).ravel()

    def rotated_end(load_factor: float) -> np.ndarray:
        R = rotation(np.radians(degrees) * load_factor, dim)
        return (points[nodes] @ R.T - points[nodes]).ravel()

    path = LoadPath(np.zeros(body.n_dofs), dofs, rotated_end(1.0), prescribed_at=rotated_end)
    n_steps = max(1, int(np.ceil(degrees / 10.0)))
    factors = tuple(np.arange(1, n_steps + 1) / n_steps)
    return [body.energy(step.u) for step in solve_load_steps(body, path, factors)]


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_rotation_costs_no_energy_with_green_strain(dim):
    """Slides: the Cauchy strain shows "visible artifacts for large rotations"; the Green
    strain is rotation invariant. Turning one end by 10°–180° leaves the rest to follow
    rigidly: StVK's and Neo-Hookean's energy stays at round-off, the linear model's grows
    with the angle."""
    reference_energy = 100.0 * 3.0  # E × the bar's volume: the energy of a unit strain
    linear = []
    for degrees in (10, 45, 90, 180):
        for law in ("stvk", "neo_hookean"):
            energies = rotated_bar_energies(dim, law, degrees)
            # round-off: Neo-Hookean's μ tr E − μ ln J cancels to first order, so its
            # energy is ~ε·μV at a rigid motion (measured ≤ 1e-16 here), StVK's ~ε²
            assert max(energies) <= 1e-13 * reference_energy, (law, degrees, max(energies))
        linear.append(rotated_bar_energies(dim, "linear", degrees)[-1])
    assert np.all(np.diff(linear) > 0)
    assert linear[0] > 1e-6 * reference_energy  # at 10° already 1e7 × the bound above


# ----------------------------------------------------------------------------- Newton


def newton_near_equilibrium(law: Law, amplitude: float = 1e-2) -> list[float]:
    """Newton's residuals (relative to the step's scale) started at amplitude × noise
    from the equilibrium of the 2D bar bent by about a third of its length."""
    problem = bar(2, "stvk" if law.name not in LAWS else law.name, load=2.0)
    body = replace(hyperelastic_body(problem), law=law)
    dofs, values = constrained_dofs(problem)
    path = LoadPath(external_force(problem), dofs, values)
    settings = NewtonSettings(rtol=1e-14, max_iterations=12)
    exact = hyperelastic_body(problem)  # the true law's tangent finds the equilibrium
    solution = newton_solve(exact, path, np.zeros(body.n_dofs), 1.0, settings)
    assert np.abs(solution.u).max() > 1.0  # a large deformation (the bar's length is 3)
    start = solution.u + amplitude * np.random.default_rng(4).standard_normal(body.n_dofs)
    near = newton_solve(body, path, start, 1.0, settings)  # NewtonFailure if it is slow
    assert np.abs(near.u - solution.u).max() <= 1e-10 * np.abs(solution.u).max()
    return list(np.array(near.residuals) / near.scale)


@pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
def test_newton_converges_quadratically_near_the_solution(law):
    """From 1e-2 away, the residual reaches 1e-14 in at most 5 iterations with
    r_{k+1} ≤ C r_k² for one C (measured 0.05-2; the bound 1e2 leaves room for another
    mesh or load, not for a linear rate, which would need C ≥ ρ/r_k → 1e12)."""
    r = np.array(newton_near_equilibrium(law_of(law, 2, "strain")))
    assert len(r) - 1 <= 5, r
    above_round_off = r[r > 1e-14]  # the measured round-off floor is 2-4e-15
    constants = above_round_off[1:] / above_round_off[:-1] ** 2
    assert len(constants) >= 2 and constants.max() <= 1e2, r


def test_a_tangent_without_geometric_stiffness_loses_quadratic_convergence():
    """The negative test: StVK's P with the linear model's tangent (no δ_ik S_JL, no F)
    is still a descent direction, but converges only linearly: 12 iterations from the
    same start do not reach 1e-14."""
    stvk = law_of("stvk", 2, "strain")
    wrong = Law("stvk-with-linear-tangent", stvk.energy, stvk.stress, linear_tangent)
    with pytest.raises(NewtonFailure, match="did not converge"):
        newton_near_equilibrium(wrong)


def test_solution_reports_every_load_step():
    problem = replace(bar(2, "neo_hookean", load=2.0), load_steps=(0.25, 0.5, 0.75, 1.0))
    solution = solve_nonlinear(problem)
    assert [step.load_factor for step in solution.steps] == [0.25, 0.5, 0.75, 1.0]
    assert solution.step_displacements.shape == (4, *solution.displacement.shape)
    assert np.array_equal(solution.step_displacements[-1], solution.displacement)
    energies = [step.strain_energy for step in solution.steps]
    assert np.all(np.diff(energies) > 0)  # a growing dead load stores more energy
    for step in solution.steps:
        assert step.residuals[-1] <= 1e-12 * step.residuals[0] * 1e3  # rtol·scale ≥ r_0
        assert len(step.energies) == step.iterations + 1
        # every accepted step descends, up to the round-off regime where the line search
        # accepts a full step that lowers the residual (ENERGY_ROUND_OFF of |Π|)
        rise = np.diff(step.energies)
        assert np.all(rise <= ENERGY_ROUND_OFF * np.abs(step.energies[1:])), rise


def test_more_load_steps_reach_the_same_equilibrium():
    """The equilibrium at the full load does not depend on the path to it (one branch)."""
    problem = bar(3, "stvk", load=1.0)
    one = solve_nonlinear(replace(problem, load_steps=(1.0,))).displacement
    four = solve_nonlinear(replace(problem, load_steps=(0.25, 0.5, 0.75, 1.0))).displacement
    # both converge to rtol 1e-12: the equilibria agree to ~κ·1e-12 (κ of this bar ~1e2)
    assert np.abs(one - four).max() <= 1e-9 * np.abs(one).max()


# ----------------------------------------------------------------------------- failures


def compressed_block(law: str, squeeze: float) -> Problem:
    """A unit square pressed down by ``squeeze`` of its height at the top, sliding."""
    mesh = rectangle_mesh(2, 2, lengths=(1.0, 1.0))
    top = np.zeros((mesh.n_nodes, 2))
    top[:, 1] = -squeeze
    return Problem("block", 0, mesh, Material(E=10.0, nu=0.3, plane="strain", law=law),
                   dirichlet=(Dirichlet("bottom", (1,)), Dirichlet("left", (0,)),
                              Dirichlet("top", (1,), top)))


@pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
def test_an_inverted_element_is_an_error_naming_element_and_step(law):
    """Pressing the block through itself (the top below the bottom) inverts elements:
    Neo-Hookean's energy is undefined there, StVK's converges to an inverted state; both
    are an error naming the element and the load factor, never a NaN."""
    with pytest.raises(InvertedElement, match=r"element \d+ inverted at load factor 1") as error:
        solve_nonlinear(compressed_block(law, squeeze=1.2))
    assert error.value.jacobian <= 0.0 and error.value.load_factor == 1.0


def test_adaptive_stepping_passes_where_one_step_inverts():
    """Neo-Hookean pressed to half its height in one step: the start (the top moved, the
    rest not) inverts the top row; halving the step gets there, at the same equilibrium
    as explicit steps."""
    problem = compressed_block("neo_hookean", squeeze=0.5)
    with pytest.raises(InvertedElement):
        solve_nonlinear(problem)
    adaptive = solve_nonlinear(problem, NewtonSettings(adaptive=True))
    stepped = solve_nonlinear(replace(problem, load_steps=(0.25, 0.5, 0.75, 1.0)))
    assert np.abs(adaptive.displacement - stepped.displacement).max() <= 1e-10


def test_plane_stress_is_refused_by_name():
    with pytest.raises(ValueError, match="plane='stress' is not supported"):
        law_of("stvk", 2, "stress")


@pytest.mark.parametrize("steps, message", [((0.5,), "last load step must be 1.0"),
                                            ((0.5, 0.5, 1.0), "must increase"),
                                            ((-0.5, 1.0), "finite and > 0")])
def test_bad_load_steps_are_named(steps, message):
    with pytest.raises(InvalidLoadSteps, match=message):
        solve_nonlinear(replace(bar(2, "stvk", load=0.1), load_steps=steps))
