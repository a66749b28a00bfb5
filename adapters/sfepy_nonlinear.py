"""SfePy's hyperelastic solve: our StVK and Neo-Hookean as terms of SfePy's own
total-Lagrangian family, assembled by SfePy, under the shared Newton loop.

No term of SfePy 2021.4 is either energy: ``dw_tl_he_neohook`` is the isochoric
μ/2 (J^(-2/3) I₁ − 3) (with ``dw_tl_bulk_penalty`` K/2 (J − 1)² beside it: a function of
F that equals ours, μ/2 (I₁ − 3 − 2 ln J) + λ/2 (ln J)², for no μ, K, since ours couples
I₁ and J), ``dw_tl_he_mooney_rivlin``, ``_genyeoh`` and ``_ogden`` are isochoric too, and
there is no St. Venant–Kirchhoff term. SfePy's way to add a law is a term class of that
family (``HyperElasticTLBase``, as its own ``dw_tl_he_genyeoh`` is written in Python): it
gives the second Piola–Kirchhoff stress S and the tangent modulus ℂ = 2 ∂S/∂C at the
quadrature points, in SfePy's symmetric storage (11, 22, 33, 12, 13, 23; in 2D 11, 22,
12); SfePy computes F from the displacement and assembles ∫ S : δE and the material and
geometric tangent itself (``dw_he_rtm``). The formulas here are written from ψ(C), apart
from the oracle's P-form: StVK S = λ tr E I + 2μ E, ℂ = λ I⊗I + 2μ 𝕀; Neo-Hookean S =
μ (I − C⁻¹) + λ ln J C⁻¹, ℂ = λ C⁻¹⊗C⁻¹ + (μ − λ ln J)(C⁻¹_ik C⁻¹_jl + C⁻¹_il C⁻¹_jk). In 2D
SfePy's TL family works on the in-plane F: plane strain (C₃₃ = 1 enters ψ only as a
constant of I₁). U = Σ ψ(F) |cell| h from SfePy's ``ev_grad`` and ``ev_volume`` per cell.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp

from .hyperelastic_newton import HyperelasticForms

#: P1 gradients are constant per cell: one point integrates ψ, S and ℂ exactly
HYPERELASTIC_ORDER = 1
#: SfePy's symmetric storage of a tensor (its ``sym`` components)
SYMMETRIC_PAIRS = {2: ((0, 0), (1, 1), (0, 1)),
                   3: ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))}
TERMS = {"stvk": "dw_tl_femcheck_stvk", "neo_hookean": "dw_tl_femcheck_neo_hookean"}


def stress_and_modulus(law: str, F: np.ndarray, lam: np.ndarray, mu: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """S (..., d, d) and ℂ = 2 ∂S/∂C (..., d, d, d, d) at F (..., d, d); λ, μ broadcast
    over the leading axes."""
    d = F.shape[-1]
    identity = np.eye(d)
    C = np.einsum("...ki,...kj->...ij", F, F)
    lam, mu = lam[..., None, None], mu[..., None, None]
    if law == "stvk":
        E = 0.5 * (C - identity)
        S = lam * np.trace(E, axis1=-2, axis2=-1)[..., None, None] * identity + 2.0 * mu * E
        ii = np.einsum("ij,kl->ijkl", identity, identity)
        symmetric = (np.einsum("ik,jl->ijkl", identity, identity)
                     + np.einsum("il,jk->ijkl", identity, identity))
        modulus = lam[..., None, None] * ii + mu[..., None, None] * symmetric
        return S, np.broadcast_to(modulus, F.shape[:-2] + (d,) * 4)
    if law == "neo_hookean":
        C_inv = np.linalg.inv(C)
        log_J = np.log(np.linalg.det(F))[..., None, None]
        S = mu * (identity - C_inv) + lam * log_J * C_inv
        modulus = (lam[..., None, None] * np.einsum("...ij,...kl->...ijkl", C_inv, C_inv)
                   + (mu - lam * log_J)[..., None, None]
                   * (np.einsum("...ik,...jl->...ijkl", C_inv, C_inv)
                      + np.einsum("...il,...jk->...ijkl", C_inv, C_inv)))
        return S, modulus
    raise ValueError(f"sfepy: no hyperelastic law {law!r} (expected 'stvk' or 'neo_hookean')")


def strain_energy_density(law: str, F: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """ψ(F) of FORMULATION §6 (2D: plane strain, C₃₃ = 1)."""
    d = F.shape[-1]
    C = np.einsum("...ki,...kj->...ij", F, F)
    if law == "stvk":
        E = 0.5 * (C - np.eye(d))
        return 0.5 * lam * np.trace(E, axis1=-2, axis2=-1) ** 2 + mu * np.sum(E * E, (-2, -1))
    I1 = np.trace(C, axis1=-2, axis2=-1) + (3 - d)
    log_I3 = np.log(np.linalg.det(C))
    return 0.5 * mu * (I1 - log_I3 - 3.0) + lam / 8.0 * log_I3 ** 2


@functools.lru_cache(maxsize=None)
def register_terms() -> None:
    """Add our two laws to SfePy's term table (once per process)."""
    from sfepy.terms import term_table
    from sfepy.terms.terms_hyperelastic_base import HyperElasticBase
    from sfepy.terms.terms_hyperelastic_tl import HyperElasticTLBase

    def term_class(law: str):
        def at_points(mat, F):
            mat = HyperElasticBase.tile_mat(mat, F.shape[0])  # (cell, point, 1, 2): λ h, μ h
            return stress_and_modulus(law, F, mat[..., 0, 0], mat[..., 0, 1])

        def stress_function(self, out, mat, F, **kwargs):
            S, _ = at_points(mat, F)
            for index, (i, j) in enumerate(SYMMETRIC_PAIRS[F.shape[-1]]):
                out[..., index, 0] = S[..., i, j]

        def tan_mod_function(self, out, mat, F, **kwargs):
            _, modulus = at_points(mat, F)
            pairs = SYMMETRIC_PAIRS[F.shape[-1]]
            for row, (i, j) in enumerate(pairs):
                for column, (k, m) in enumerate(pairs):
                    out[..., row, column] = modulus[..., i, j, k, m]

        return type(f"Femcheck{law.title()}TLTerm", (HyperElasticTLBase,), {
            "__doc__": f"The {law} law of FORMULATION §6 in SfePy's TL family.",
            "name": TERMS[law], "family_data_names": ["mtx_f"],
            "arg_shapes": {"material": "1, 2", "virtual": ("D", "state"), "state": "D"},
            "stress_function": stress_function, "tan_mod_function": tan_mod_function})

    for law in TERMS:
        term_table[TERMS[law]] = term_class(law)


def hyperelastic_forms(model, modules: dict, law: str, lam: float, mu: float,
                       h: float) -> HyperelasticForms:
    """U(u) = ∫ h ψ(I + ∇u) dx, its internal force and tangent, by SfePy on the adapter's
    ``model`` (SfepyModel: its domain, P1 field and variables u, v)."""
    if law not in TERMS:
        raise ValueError(f"sfepy: no hyperelastic law {law!r} (expected 'stvk' or "
                         f"'neo_hookean')")
    register_terms()
    integral = modules["Integral"]("hyperelastic", order=HYPERELASTIC_ORDER)
    material = modules["Material"]("hyperelastic", lam_mu=np.array([[h * lam, h * mu]]))
    term = modules["Term"].new(f"{TERMS[law]}(hyperelastic.lam_mu, v, u)", integral,
                               model.omega, hyperelastic=material, v=model.v, u=model.u)
    equations = modules["Equations"]([modules["Equation"]("hyperelastic", term)])
    sfepy_problem = modules["Problem"]("femcheck-hyperelastic", equations=equations,
                                       active_only=False)
    sfepy_problem.time_update()
    sfepy_problem.update_materials()
    graph = equations.create_matrix_graph(any_dof_conn=True, active_only=False,
                                          verbose=False)
    n_dofs = model.problem.n_dofs

    def at(u: np.ndarray) -> None:
        model.u.set_data(np.asarray(u, dtype=float))  # invalidates SfePy's cached F

    def internal_force(u: np.ndarray) -> np.ndarray:
        at(u)
        return np.asarray(equations.evaluate(mode="weak", dw_mode="vector",
                                             asm_obj=np.zeros(n_dofs)), dtype=float)

    def tangent(u: np.ndarray) -> sp.csr_matrix:
        at(u)
        graph.data[:] = 0.0
        return sp.csr_matrix(equations.evaluate(mode="weak", dw_mode="matrix",
                                                asm_obj=graph), copy=True)

    def strain_energy(u: np.ndarray) -> float:
        at(u)
        H = sfepy_problem.evaluate(f"ev_grad.{HYPERELASTIC_ORDER}.Omega(u)", mode="el_avg",
                                   copy_materials=False)[:, 0]  # (cell, component, ∂/∂X)
        F = np.eye(H.shape[-1]) + H
        measures = sfepy_problem.evaluate(f"ev_volume.{HYPERELASTIC_ORDER}.Omega(u)",
                                          mode="el_eval", copy_materials=False).ravel()
        return float(h * np.sum(strain_energy_density(law, F, lam, mu) * measures))

    return HyperelasticForms(internal_force=internal_force, tangent=tangent,
                             strain_energy=strain_energy)
