"""Quadrature and error norms."""

import math

import numpy as np
import pytest

from femcheck.contracts.problem import Dirichlet, ExactSolution, Material, Problem
from femcheck.reference import error_norms, solve, stiffness_matrix
from femcheck.reference.quadrature import simplex_rule
from femcheck.reference.samples import box_mesh, interval_mesh, rectangle_mesh


def monomial_integral(exponents) -> float:
    """∫ Π x_i^{e_i} over the unit simplex, divided by its volume 1/d!: Π e_i! d!/(Σe + d)!."""
    d = len(exponents)
    return (math.prod(math.factorial(e) for e in exponents) * math.factorial(d)
            / math.factorial(sum(exponents) + d))


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("degree", [1, 4, 6])
def test_rules_are_exact_to_their_degree(dim, degree):
    barycentric, weights = simplex_rule(dim, degree)
    assert np.all(weights > 0) and np.all(barycentric >= 0)
    x = barycentric[:, 1:]
    exponent_sets = [e for e in np.ndindex(*(degree + 1,) * dim) if sum(e) <= degree]
    for exponents in exponent_sets:
        value = float(weights @ np.prod(x ** np.array(exponents), axis=1))
        assert value == pytest.approx(monomial_integral(exponents), rel=1e-13, abs=1e-15)
    # two degrees higher is not exact (rules are exact to 2n−1 ≥ degree): degrees differ
    top = (degree + 2,) + (0,) * (dim - 1)
    exact_top = monomial_integral(top)
    assert abs(float(weights @ x[:, 0] ** (degree + 2)) - exact_top) > 1e-10 * exact_top


def linear_exact(dim: int) -> ExactSolution:
    G = np.arange(1.0, dim * dim + 1).reshape(dim, dim) * 1e-3
    return ExactSolution(lambda x: x @ G.T + 0.1, lambda x: np.broadcast_to(G, (len(x), dim, dim)))


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_exact_solution_has_zero_error_and_energy_norm_is_uKu(dim):
    if dim == 2:
        mesh = rectangle_mesh(3, 3, jitter=0.3, seed=11)
        material = Material(E=5.0, nu=0.3, plane="stress", thickness=0.5)
    else:
        mesh = box_mesh(2, 2, 2, jitter=0.2, seed=12)
        material = Material(E=5.0, nu=0.3)
    exact = linear_exact(dim)
    problem = Problem("linear", 0, mesh, material, exact=exact,
                      dirichlet=(Dirichlet("boundary", tuple(range(dim)),
                                           exact.displacement(mesh.points)),))
    u = solve(problem).displacement
    norms = error_norms(problem, u)
    for name in ("l2", "h1", "energy"):  # patch test exactness: rounding only
        assert norms[name] <= 1e-11 * norms[f"{name}_exact"]
    K = stiffness_matrix(problem)
    flat = exact.displacement(mesh.points).ravel()
    # energy norm² of a P1 field = uᵀKu (both exact integrals of the same constants)
    assert norms["energy_exact"] ** 2 == pytest.approx(flat @ K @ flat, rel=1e-12)


def test_interpolation_error_of_a_parabola_is_known_exactly():
    """u = x² on [0, 1], n elements: ‖u − I_h u‖_L2 = h²/√30, |u − I_h u|_H1 = h/√3."""
    n = 8
    mesh = interval_mesh(n)
    exact = ExactSolution(lambda x: x**2, lambda x: (2 * x)[:, :, None])
    problem = Problem("parabola", 0, mesh, Material(E=3.0, nu=0.0, thickness=2.0), exact=exact)
    norms = error_norms(problem, mesh.points**2)
    h = 1.0 / n
    assert norms["l2"] == pytest.approx(h**2 / math.sqrt(30), rel=1e-12)
    assert norms["h1"] == pytest.approx(h / math.sqrt(3), rel=1e-12)
    assert norms["energy"] == pytest.approx(math.sqrt(3.0 * 2.0) * h / math.sqrt(3), rel=1e-12)
    assert norms["l2_exact"] == pytest.approx(math.sqrt(1 / 5), rel=1e-12)
    assert norms["h1_exact"] == pytest.approx(math.sqrt(4 / 3), rel=1e-12)


def test_interpolation_errors_converge_at_the_p1_rates():
    """Smooth u on uniform refinements: L2 rate 2, H1 rate 1 (bands ±0.15: asymptotic P1 rates)."""
    def u(x):
        return np.column_stack([np.sin(np.pi * x[:, 0]) * x[:, 1], np.cos(x[:, 0] + x[:, 1])])

    def grad(x):
        s, c = np.sin(np.pi * x[:, 0]), np.cos(np.pi * x[:, 0])
        t = -np.sin(x[:, 0] + x[:, 1])
        return np.stack([np.column_stack([np.pi * c * x[:, 1], s]), np.column_stack([t, t])],
                        axis=1)

    errors = []
    for n in (8, 16, 32):
        mesh = rectangle_mesh(n, n)
        problem = Problem("smooth", 0, mesh, Material(E=1.0, nu=0.3, plane="strain"),
                          exact=ExactSolution(u, grad))
        norms = error_norms(problem, u(mesh.points))
        errors.append([norms["l2"], norms["h1"]])
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates[:, 0] - 2) < 0.15) and np.all(np.abs(rates[:, 1] - 1) < 0.15)


def test_a_wrong_displacement_gives_a_clear_error_norm():
    """Negative: perturbing one node of the exact interpolant makes the errors non-zero."""
    mesh = rectangle_mesh(3, 3, jitter=0.3, seed=11)
    exact = linear_exact(2)
    problem = Problem("linear", 0, mesh, Material(E=5.0, nu=0.3, plane="strain"), exact=exact)
    u = exact.displacement(mesh.points).copy()
    u[5, 1] += 1e-3
    norms = error_norms(problem, u)
    assert norms["l2"] > 1e-5 and norms["h1"] > 1e-4 and norms["energy"] > 1e-4


def test_shared_exact_samples_give_the_same_norms_for_every_field():
    """The harness evaluates the exact solution once per Problem and judges every adapter's
    field against it: the norms must be those of a fresh evaluation, bit for bit (the
    same operations on the same numbers), and samples of another Problem are refused."""
    from femcheck import cases
    from femcheck.reference.errors import ExactSamples

    problem = cases.build("manufactured2d", 1)
    u = solve(problem).displacement
    samples = ExactSamples(problem)
    assert samples.keep  # small enough to be kept
    for field in (u, 0.5 * u, np.zeros_like(u)):
        assert error_norms(problem, field, samples=samples) == error_norms(problem, field)
    other = cases.build("manufactured2d", 0)
    with pytest.raises(ValueError, match="another problem"):
        error_norms(other, solve(other).displacement, samples=samples)


def test_samples_too_large_to_keep_are_evaluated_again(monkeypatch):
    from femcheck import cases
    from femcheck.reference.errors import ExactSamples

    monkeypatch.setattr(ExactSamples, "KEEP_BYTES", 0)
    problem = cases.build("manufactured2d", 1)
    u = solve(problem).displacement
    samples = ExactSamples(problem)
    assert not samples.keep
    first = error_norms(problem, u, samples=samples)
    assert error_norms(problem, u, samples=samples) == first == error_norms(problem, u)
