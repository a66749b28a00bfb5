"""FElupe's own hyperelastic solve (StVK, Neo-Hookean; 2D plane strain and 3D): its
SolidBody of a built-in law, its PointLoad for the dead loads, its ``newtonraphson``.

The laws are FElupe's, checked against FORMULATION §6:
- Neo-Hookean: ``NeoHookeCompressible(mu, lmbda)``, ψ = μ/2 tr C − μ ln J + λ/2 (ln J)²,
  which is ours, (μ/2)(I₁ − ln I₃ − 3) + (λ/8)(ln I₃)², plus the constant 3μ/2 (ln I₃ =
  2 ln J): the same P and tangent; the strain energy reported here subtracts the constant.
  (FElupe's ``NeoHooke`` is the isochoric/volumetric split μ/2 (J^(-2/3) I₁ − 3) + K/2
  (J − 1)²: another energy, not used.)
- StVK: ``Hyperelastic(saint_venant_kirchhoff, mu, lmbda)``, ψ = μ E:E + λ/2 (tr E)²,
  exactly ours; its P and tangent by tensortrax's automatic differentiation (FElupe's
  "autodiff" extra: without tensortrax this adapter cannot solve StVK and says so).
2D plane strain is FElupe's ``FieldPlaneStrain``: the 2D gradient embedded in 3D with
F₃₃ = 1, so C₃₃ = 1 as in our plane-strain energy; the thickness h is the SolidBody's
multiplier. The loads are the linear adapter's exact nodal vector, applied as one FElupe
PointLoad at every node scaled by the load factor (dead loads). Newton is FElupe's, with
the prescribed values set before each step and our stopping rule as its ``check``:
‖r_free‖ ≤ rtol · max(‖λ f‖, ‖f_int‖, ‖r_free at the step's start‖), rtol = NEWTON_RTOL
(option "newton_rtol"), or a stall at round-off below 1e-8 of that scale (as
adapters/hyperelastic_newton.py). FElupe takes full steps (no line search).
"""

from __future__ import annotations

import importlib.util
import time

import numpy as np

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution, failed
from femcheck.contracts.solver_choice import NEWTON_RTOL
from femcheck.contracts.validation import constrained_dofs

from .base import library_versions
from .hyperelastic_newton import newton_stopped
from .hyperelastic_result import LoadStepRecord, inverted_element
from .lame import lame_parameters, thickness

#: P1 gradients are constant per cell, so ψ, P and the tangent are too: one point is exact
HYPERELASTIC_QUADRATURE_ORDER = 1
MAX_ITERATIONS = 50


def stvk_unavailable() -> str:
    """Why FElupe cannot solve StVK here ("" when it can): its law needs tensortrax."""
    if importlib.util.find_spec("tensortrax") is None:
        return ("felupe: its saint_venant_kirchhoff law needs tensortrax (FElupe's autodiff "
                "extra), not installed")
    return ""


def hyperelastic_law(law: str, lam: float, mu: float):
    """(FElupe material, ψ(F) per unit volume in OUR convention) for ``law``."""
    import felupe

    if law == "neo_hookean":
        material = felupe.NeoHookeCompressible(mu=mu, lmbda=lam)

        def density(F):  # FElupe's ψ less its constant 3μ/2 (ours vanishes at F = I)
            return material.function([F])[0] - 1.5 * mu

        return material, density
    if law == "stvk":
        missing = stvk_unavailable()
        if missing:
            raise ValueError(missing)
        material = felupe.Hyperelastic(felupe.saint_venant_kirchhoff, mu=mu, lmbda=lam)

        def density(F):  # FElupe's own energy function of C = FᵀF, evaluated by tensortrax
            import tensortrax

            C = np.einsum("kiqc,kjqc->ijqc", F, F)  # (3, 3, point, cell)
            return tensortrax.f(felupe.saint_venant_kirchhoff(
                tensortrax.Tensor(C, ntrax=2), mu=mu, lmbda=lam))

        return material, density
    raise ValueError(f"felupe: no hyperelastic law {law!r} (expected 'stvk' or 'neo_hookean')")


def solve_hyperelastic(problem: Problem, options: dict, name: str, mesh, region_of,
                       checked_dofs, loads) -> Solution:
    """FElupe's Newton at each of the Problem's load steps on ``mesh``, from the adapter's
    parts: ``region_of(mesh, dim, order)`` its P1 region, ``checked_dofs(field)`` the
    (n_nodes, dim) dofs of a field after checking node order, ``loads(dof_of_node)`` the
    exact load vector."""
    import felupe
    from felupe.tools import NewtonConvergenceError

    dim = problem.dim
    timings = {}
    start = time.perf_counter()
    region = region_of(mesh, dim, HYPERELASTIC_QUADRATURE_ORDER)
    field = felupe.FieldContainer([felupe.FieldPlaneStrain(region, dim=2) if dim == 2
                                   else felupe.Field(region, dim=3)])
    dof_of_node = checked_dofs(field)
    f = loads(dof_of_node)
    lam, mu = lame_parameters(problem.material, dim)
    h = thickness(problem.material, dim)
    # option "law" overrides the Problem's: only for the negative tests (another energy
    # must be caught), like the linear path's "plane"
    law = options.get("law", problem.material.law)
    material, density = hyperelastic_law(law, lam, mu)
    body = felupe.SolidBody(material, field, multiplier=h)
    n = problem.mesh.n_nodes
    load = felupe.PointLoad(field, np.arange(n), values=np.zeros((n, dim)))
    rtol = float(options.get("newton_rtol", NEWTON_RTOL))
    nodal, prescribed = constrained_dofs(problem)  # node·dim + c
    D = dof_of_node.ravel()[nodal]
    free = np.setdiff1d(np.arange(n * dim), D)
    timings["assembly"] = time.perf_counter() - start

    def strain_energy(x) -> float:
        F = x.extract(grad=True, add_identity=True)[0]
        return float(h * np.sum(density(F) * region.dV))

    start = time.perf_counter()
    equilibria = LoadStepRecord()
    for load_factor in problem.load_steps or (1.0,):
        external = load_factor * f
        load.update(external.reshape(n, dim))
        u = field[0].values.ravel()  # a view: prescribed values set before the step
        u[D] = load_factor * prescribed
        with np.errstate(invalid="ignore", divide="ignore"):  # an inverted J: NaN, caught
            history = {"residuals": [], "energies": [], "scale": 0.0}

            def record(x, r) -> bool:
                """Our stopping rule on FElupe's residual r = f_int − λ f."""
                values = x[0].values.ravel()
                norm = float(np.linalg.norm(r[free]))
                residuals = history["residuals"]
                first = residuals[0] if residuals else norm
                scale = max(float(np.linalg.norm(external)),
                            float(np.linalg.norm(r + external)), first)
                residuals.append(norm)
                history["scale"] = scale
                history["energies"].append(strain_energy(x) - float(external @ values))
                return newton_stopped(residuals, scale, rtol)

            def check(dx, x, f, xtol, ftol, dof1=None, dof0=None, items=None):
                success = record(x, f)
                return float(np.linalg.norm(dx)), history["residuals"][-1], success

            r0 = h * body.assemble.vector(field=field).toarray().ravel() - external
            if record(field, r0):
                iterations, r = 0, r0
            else:
                try:
                    result = felupe.newtonraphson(
                        field, items=[body, load], dof1=free, dof0=D, ext0=u[D],
                        check=check, maxiter=MAX_ITERATIONS, verbose=0)
                except NewtonConvergenceError as error:
                    return failed(name, problem.name, problem.level,
                                  f"FElupe's Newton failed at load factor {load_factor:g}: "
                                  f"{str(error).strip()} (residuals {history['residuals']})")
                field, iterations, r = result.x, result.iterations, result.fun
        J = np.linalg.det(field.extract(grad=True, add_identity=True)[0].transpose(2, 3, 0, 1))
        element = int(np.argmin(J.min(axis=0)))
        if not np.all(np.isfinite(J)) or J.min() <= 0.0:
            return inverted_element(name, problem, element, load_factor, J.min())
        u = field[0].values.ravel()
        equilibria.add(load_factor, u, r, D, dof_of_node, iterations, strain_energy(field),
                       float(external @ u), history["residuals"], history["energies"],
                       history["scale"])
    timings["solve"] = time.perf_counter() - start

    versions = library_versions("felupe", *(("tensortrax",) if law == "stvk" else ()),
                                "numpy", "scipy")
    return equilibria.solution(name, problem, "felupe-newtonraphson+spsolve", rtol,
                               timings, versions, law)
