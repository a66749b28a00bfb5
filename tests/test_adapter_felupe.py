"""The FElupe adapter against the oracle: hand-built Problems, every case, patch tests,
node order, iterative solver, isolated path (see tests/framework_contract.py)."""

from __future__ import annotations

import numpy as np
import pytest
from framework_contract import FrameworkContract
from hyperelastic_contract import HyperelasticContract
from test_adapters_crosscheck import problem_named, skip_unless_available

skip_unless_available("felupe")

from femcheck.adapters import felupe_adapter  # noqa: E402 (after the skip: nothing to test without FElupe)


class TestFelupe(FrameworkContract):
    adapter, module = "felupe", "felupe"
    mesh_builder = "femcheck.adapters.felupe_adapter:felupe_mesh"


class TestFelupeHyperelastic(HyperelasticContract):
    adapter = "felupe"

    def solved(self, problem, options=None):
        """As the contract's, skipping StVK (also as the negative tests' other law) where
        tensortrax, which FElupe's StVK needs, is not installed."""
        if (options or {}).get("law", problem.material.law) == "stvk":
            pytest.importorskip("tensortrax", reason="FElupe's StVK needs tensortrax")
        return super().solved(problem, options)


@pytest.mark.parametrize("dim", [2, 3])
def test_load_rule_integrates_quadratics_exactly(dim):
    """The rule the body forces use integrates x², xy over the unit simplex exactly.

    Regression: FElupe 11.3's order-2 tetrahedron rule (points cut to 8 digits) is off by
    7.5e-9 on x², which put manufactured3d 9e-9 away from the oracle.
    """
    import felupe

    rule = {2: felupe.TriangleQuadrature, 3: felupe.TetrahedronQuadrature}[dim](
        order=felupe_adapter.LOAD_QUADRATURE_ORDER[dim])
    x, w = rule.points, rule.weights
    # ∫x² = 2/(d+2)!, ∫xy = 1/(d+2)! over the unit d-simplex
    factorial = {2: 24, 3: 120}[dim]
    assert abs(w @ x[:, 0] ** 2 - 2 / factorial) <= 1e-15
    assert abs(w @ (x[:, 0] * x[:, 1]) - 1 / factorial) <= 1e-15


def test_traction_loads_sum_to_the_total_force():
    """The hand-written facet loads of a constant traction add up to t·|Γ|·h (plate: right
    edge of length 1, thickness 1), and a linear traction's moment is exact."""
    import numpy as np

    problem = problem_named("plate-stress")
    loads = felupe_adapter.traction_vector(problem, 1.0).reshape(-1, 2)
    # the traction: 0.3 + 0.1 y, -1 + 0.5 y² on x = 2, 0 ≤ y ≤ 1
    y = problem.mesh.points[:, 1]
    assert np.isclose(loads[:, 0].sum(), 0.35, rtol=1e-14, atol=0)  # ∫ 0.3 + 0.1 y dy
    # ∫ y (0.3 + 0.1 y)
    assert np.isclose((loads[:, 0] * y).sum(), 0.15 + 0.1 / 3, rtol=1e-14, atol=0)
    assert np.all(loads[np.abs(problem.mesh.points[:, 0] - 2.0) > 0] == 0)


# ------------------------------------------------------------------ hyperelastic laws
# FElupe's laws evaluated at random deformation gradients against the oracle's ψ, P and
# A = ∂²ψ/∂F² (reference.nonlinear.energies): the same formulas in double precision, so
# they agree to round-off, 1e-12 relative to the largest entry (quantities of order one).

def _gradients(dim: int, count: int = 7, seed: int = 3) -> np.ndarray:
    """(count, dim, dim) H = F − I with det F > 0, of order 0.3 (large strains)."""
    H = 0.3 * np.random.default_rng(seed).uniform(-1.0, 1.0, (count, dim, dim))
    assert np.all(np.linalg.det(np.eye(dim) + H) > 0)
    return H


def _felupe_F(H: np.ndarray) -> np.ndarray:
    """FElupe's layout (3, 3, point, cell) of F = I + H; a 2D H embedded with F₃₃ = 1, as
    FElupe's FieldPlaneStrain does."""
    F = np.tile(np.eye(3), (len(H), 1, 1))
    F[:, :H.shape[1], :H.shape[2]] += H
    return F.transpose(1, 2, 0)[:, :, None, :]


def _close(obtained: np.ndarray, expected: np.ndarray) -> None:
    difference = np.abs(obtained - expected).max()
    assert difference <= 1e-12 * np.abs(expected).max(), (difference, obtained, expected)


@pytest.mark.parametrize("law", ["stvk", "neo_hookean"])
@pytest.mark.parametrize("dim", [2, 3])
def test_felupe_laws_are_the_oracles_energy_stress_and_tangent(law, dim):
    """ψ (less NeoHookeCompressible's constant 3μ/2), P and, in 3D, the tangent A_iJkL;
    in 2D the plane-strain ψ and the in-plane P (P's 33 entry is the out-of-plane stress,
    which plane strain leaves as a reaction)."""
    from femcheck.adapters.felupe_nonlinear import hyperelastic_law
    from femcheck.reference.nonlinear import energies

    if law == "stvk":
        pytest.importorskip("tensortrax", reason="FElupe's StVK needs tensortrax")
    lam, mu = 1.7, 0.6
    H = _gradients(dim)
    F = _felupe_F(H)
    material, density = hyperelastic_law(law, lam, mu)
    oracle = {"stvk": (energies.stvk_energy, energies.stvk_stress, energies.stvk_tangent),
              "neo_hookean": (energies.neo_hookean_energy, energies.neo_hookean_stress,
                              energies.neo_hookean_tangent)}[law]
    _close(density(F)[0], oracle[0](H, lam, mu))
    statevars = np.zeros((0, 1, len(H)))
    P = material.gradient([F, statevars])[0][:dim, :dim, 0].transpose(2, 0, 1)
    _close(P, oracle[1](H, lam, mu))
    if dim == 3:
        A = material.hessian([F, statevars])[0][..., 0, :].transpose(4, 0, 1, 2, 3)
        _close(A, oracle[2](H, lam, mu))


def test_felupes_nearly_incompressible_neo_hooke_is_another_energy():
    """Why the adapter uses NeoHookeCompressible: FElupe's NeoHooke is the isochoric/
    volumetric split μ/2 (J^(-2/3) I₁ − 3) + K/2 (J − 1)², not the slides' ψ (with K = λ +
    2μ/3 it matches only to first order: here off by percents)."""
    import felupe

    from femcheck.reference.nonlinear import energies

    lam, mu = 1.7, 0.6
    H = _gradients(3)
    split = felupe.NeoHooke(mu=mu, bulk=lam + 2 * mu / 3).function([_felupe_F(H)])[0][0]
    ours = energies.neo_hookean_energy(H, lam, mu)
    assert np.abs(split - ours).max() > 1e-2 * np.abs(ours).max()


def test_without_tensortrax_stvk_is_a_skip_naming_it(monkeypatch):
    """FElupe's StVK needs tensortrax (its autodiff extra): without it the adapter skips
    StVK with that reason, and still solves Neo-Hookean."""
    import importlib.util

    from femcheck import cases
    from femcheck.adapters import get_adapter

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *args: None if name == "tensortrax" else real(name, *args))
    adapter = get_adapter("felupe")
    capable, why = adapter.can_solve(cases.build("bending2d", 0))
    assert not capable and "tensortrax" in why and "saint_venant_kirchhoff" in why
    assert adapter.can_solve(cases.build("compression2d", 0)) == (True, "")
