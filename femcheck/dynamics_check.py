"""Dynamics cross-checks between frameworks: matrices, trajectories and natural frequencies.

Every framework assembles its own K, M (consistent and lumped), C and f
(``adapters.matrices.assemble_matrices``); then

- ``matrix_comparison``: each framework's matrices against the oracle's, max-norm relative
  (identical discretisation, exact integration: round-off only);
- ``simulate_matrices``: the oracle's Euler loop (``reference.dynamics.simulate_system``,
  the one ``simulate`` runs) on a framework's assembled matrices, so one integrator runs
  on every framework's matrices; ``trajectory_comparison`` compares the tip displacement and
  the energies over time on the scenes of ``SCENES`` (the slides' Report #5 block, a 2D and
  a 3D cantilever released from their static deflection);
- ``frequency_table``: the lowest ω of K φ = ω² M φ by each framework (the oracle's
  ``reference.modes``, scipy's eigsh on scikit-fem's matrices, SLEPc on dolfinx's), against
  the oracle (to the eigenproblem's round-off sensitivity, ``rounding_sensitivity``) and
  against Euler–Bernoulli theory on the slender cantilever as the mesh is refined.

``femcheck dynamics`` prints the tables.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from adapters.matrices import Matrices, assemble_matrices
from femcheck.problem import Problem, Traction
from reference.constraints import constraint_scale
from reference.dynamics import DynamicSystem, Trajectory, simulate, simulate_system

FRAMEWORKS = ("reference", "skfem", "fenicsx")
#: The parts of ``Matrices`` compared entry by entry.
MATRIX_FIELDS = ("K", "M", "M_lumped", "C", "f")
#: Floor of the frequency tolerance: an eigenproblem solved to round-off by two codes.
FREQUENCY_FLOOR = 1e-10


# --- frameworks and matrices -------------------------------------------------------------------

def available_frameworks(frameworks: tuple[str, ...] = FRAMEWORKS) -> tuple[str, ...]:
    """The frameworks among ``frameworks`` whose library imports here."""
    from adapters import get_adapter

    return tuple(name for name in frameworks if get_adapter(name).available()[0])


def relative_difference(a, b) -> float:
    """max |a − b| / max |b| (sparse or dense; 0 when both are zero)."""
    difference = abs(a - b)
    top = abs(b).max()
    largest = difference.max() if not sp.issparse(difference) or difference.nnz else 0.0
    return float(largest / top) if top > 0 else float(largest)


def matrix_comparison(problem: Problem, damping=None,
                      frameworks: tuple[str, ...] = FRAMEWORKS[1:]) -> pd.DataFrame:
    """One row per framework and matrix: its max-norm relative difference to the oracle's."""
    oracle = assemble_matrices("reference", problem, damping)
    rows = []
    for name in frameworks:
        matrices = assemble_matrices(name, problem, damping)
        same_constraints = (np.array_equal(matrices.constrained_dofs, oracle.constrained_dofs)
                            and np.array_equal(matrices.prescribed, oracle.prescribed))
        for field in MATRIX_FIELDS:
            mine, theirs = getattr(matrices, field), getattr(oracle, field)
            if theirs is None:
                continue
            rows.append({"case": problem.name, "level": problem.level, "framework": name,
                         "matrix": field, "n_dofs": problem.n_dofs,
                         "difference": relative_difference(mine, theirs),
                         "same_dirichlet": same_constraints})
    return pd.DataFrame(rows)


# --- one integrator on any framework's matrices ------------------------------------------------

def dynamic_system_of(matrices: Matrices, mass: str = "consistent") -> DynamicSystem:
    """The oracle's DynamicSystem built from a framework's matrices."""
    M = matrices.mass(mass)
    return DynamicSystem(M=M, K=matrices.K, C=matrices.C, f=matrices.f,
                         constrained=matrices.constrained_dofs, prescribed=matrices.prescribed,
                         scale=constraint_scale(M), n_nodes=matrices.n_dofs // matrices.dim,
                         dim=matrices.dim)


def simulate_matrices(matrices: Matrices, *, t_end: float, dt: float,
                      method: str = "implicit_euler", mass: str = "consistent",
                      load_schedule: Callable[[float], float] | None = None,
                      u0: np.ndarray | None = None, v0: np.ndarray | None = None,
                      probes: dict[str, int] | None = None, alpha: float = 10.0) -> Trajectory:
    """``reference.dynamics.simulate``'s Euler schemes on given matrices, every step recorded.

    probes: name -> node-major dof. The loop and energy account are the oracle's own
    (``simulate_system``), so on the oracle's matrices the result equals ``simulate``'s
    (tested).
    """
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} and dt = {dt!r} must be finite numbers > 0")
    n_steps = int(round(t_end / dt))
    if n_steps < 1 or abs(n_steps * dt - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end = {t_end} must be a whole number ≥ 1 of steps dt = {dt} > 0")
    u, v = (_flat(x, matrices.n_dofs, name) for x, name in ((u0, "u0"), (v0, "v0")))
    return simulate_system(dynamic_system_of(matrices, mass), n_steps=n_steps, dt=dt,
                           method=method, u0=u, v0=v, probe_dofs=probes or {},
                           load_schedule=load_schedule, alpha=alpha, mass=mass,
                           info={"n_steps": n_steps, "framework": matrices.framework})


def _flat(value: np.ndarray | None, n_dofs: int, name: str) -> np.ndarray:
    if value is None:
        return np.zeros(n_dofs)
    value = np.asarray(value, dtype=float).ravel()
    if value.shape != (n_dofs,) or not np.isfinite(value).all():
        raise ValueError(f"{name} must hold {n_dofs} finite values, got shape {value.shape}")
    return value.copy()


# --- the scenes --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Scene:
    """A dynamic run: the Problem, (c, ν_vis) or None, the initial state, the load in time,
    the time span and step, and the probed dof (node-major)."""

    name: str
    problem: Problem
    damping: tuple[float, float] | None
    u0: np.ndarray | None
    load_schedule: Callable[[float], float]
    t_end: float
    dt: float
    probe: str
    probe_dof: int

    def tolerance(self) -> float:
        """max(1e-10, (2 + ω₁ t_end)·s₁) for the trajectory differences between frameworks.

        s₁ = ``rounding_sensitivity`` of mode 1 (which dominates these motions): the initial
        energy ½u0ᵀKu0 moves by up to 2s₁ with K's rounding, and a frequency error s₁ω₁
        shifts the phase by s₁ω₁t, i.e. the displacement by up to that fraction of its
        amplitude. Stocky bodies are far below the 1e-10 floor of direct solves.
        """
        from reference.modes import natural_frequencies

        omega = natural_frequencies(self.problem, 1).omega[0]
        sensitivity = rounding_sensitivity(self.problem, 1)[0]
        return max(FREQUENCY_FLOOR, (2.0 + omega * self.t_end) * sensitivity)

    def simulate_reference(self) -> Trajectory:
        """The oracle's own ``simulate`` of this scene (implicit Euler, consistent mass)."""
        return simulate(self.problem, t_end=self.t_end, dt=self.dt, damping=self.damping,
                        load_schedule=self.load_schedule, u0=self.u0)

    def simulate(self, matrices: Matrices) -> Trajectory:
        """``simulate_matrices`` of this scene on a framework's matrices."""
        return simulate_matrices(matrices, t_end=self.t_end, dt=self.dt,
                                 load_schedule=self.load_schedule, u0=self.u0,
                                 probes={self.probe: self.probe_dof})


def report5_scene(level: int = 1) -> Scene:
    """The slides' Report #5: viscoelastic block, pressure on for t < 5, then released."""
    import cases
    from cases.dynamics import damping_of, load_schedule_of

    problem = cases.build("report5_block", level)
    probe = problem.probes["top_uy"]
    return Scene("report5_block", problem, damping_of(problem), None, load_schedule_of(problem),
                 t_end=10.0, dt=0.05, probe="top_uy",
                 probe_dof=probe.node * problem.dim + probe.component)


def released_scene(problem: Problem, probe: str, t_end: float, dt: float) -> Scene:
    """Released from the oracle's static deflection under the Problem's load: u0 = that
    static u, load off, no damping."""
    import reference

    static = reference.solve(problem)
    if not static.ok:
        raise RuntimeError(f"{problem.name}: the static solve failed: {static.reason}")
    node, component = problem.probes[probe].node, problem.probes[probe].component
    return Scene(problem.name, problem, None, static.displacement, lambda t: 0.0, t_end, dt,
                 probe, node * problem.dim + component)


def slender_cantilever_scene(level: int = 0) -> Scene:
    """The L/D = 20 beam under a transverse end shear (in place of the case's axial pull),
    released: bending vibration, one period of mode 1 (2π/ω₁ ≈ 57)."""
    import cases
    from femcheck.problem import Probe

    problem = cases.build("slender_cantilever", level)
    p = problem.params
    tip = problem.probes["tip_ux"].node
    problem = replace(problem, tractions=(Traction("tip", np.array([0.0, p["P"] / p["D"]])),),
                      probes={"tip_uy": Probe(tip, 1)})
    return released_scene(problem, "tip_uy", t_end=60.0, dt=0.25)


def cantilever3d_scene(level: int = 0) -> Scene:
    """The 3D box beam released from its end-shear deflection, about one period of mode 1."""
    import cases

    return released_scene(cases.build("cantilever3d", level), "tip_uz", t_end=5.0, dt=0.025)


SCENES: dict[str, Callable[[], Scene]] = {
    "report5_block": report5_scene,
    "slender_cantilever": slender_cantilever_scene,
    "cantilever3d": cantilever3d_scene,
}


def compare_trajectories(mine: Trajectory, theirs: Trajectory, probe: str) -> dict[str, float]:
    """Max-over-time differences: the probe relative to its largest |value|, the energies
    (T + U, the dissipation D) relative to the largest mechanical energy."""
    scale = float(np.abs(theirs.probes[probe]).max())
    energy_scale = float(np.abs(theirs.energy).max())
    return {
        "probe_max": scale,
        "probe_difference": float(np.abs(mine.probes[probe] - theirs.probes[probe]).max()) / scale,
        "energy_max": energy_scale,
        "energy_difference": float(np.abs(mine.energy - theirs.energy).max()) / energy_scale,
        "dissipation_difference":
            float(np.abs(mine.dissipated - theirs.dissipated).max()) / energy_scale,
        "balance_drift": float(np.abs(mine.balance - mine.balance[0]).max()) / energy_scale,
    }


def trajectory_comparison(scenes: tuple[str, ...] = tuple(SCENES),
                          frameworks: tuple[str, ...] = FRAMEWORKS) -> pd.DataFrame:
    """Each framework's trajectory against the oracle's matrices' under the same integrator.

    The row of framework "reference" compares ``simulate_matrices`` on the oracle's matrices
    with the oracle's own ``reference.dynamics.simulate`` (against = "simulate"): it shows
    the loop is the oracle's integrator.
    """
    rows = []
    for scene_name in scenes:
        scene = SCENES[scene_name]()
        baseline = scene.simulate(assemble_matrices("reference", scene.problem, scene.damping))
        tolerance = scene.tolerance()
        for name in frameworks:
            start = time.perf_counter()
            if name == "reference":
                mine, theirs, against = baseline, scene.simulate_reference(), "simulate"
            else:
                matrices = assemble_matrices(name, scene.problem, scene.damping)
                mine, theirs, against = scene.simulate(matrices), baseline, "reference"
            differences = compare_trajectories(mine, theirs, scene.probe)
            worst = max(differences[key] for key in
                        ("probe_difference", "energy_difference", "dissipation_difference"))
            rows.append({"case": scene.name, "level": scene.problem.level, "framework": name,
                         "against": against, "n_dofs": scene.problem.n_dofs,
                         "n_steps": len(mine.times) - 1, "probe": scene.probe, **differences,
                         "tolerance": tolerance, "agrees": worst <= tolerance,
                         "seconds": time.perf_counter() - start})
    return pd.DataFrame(rows)


# --- natural frequencies -----------------------------------------------------------------------

def matrix_frequencies(matrices: Matrices, n_modes: int = 3, mass: str = "consistent"
                       ) -> np.ndarray:
    """The lowest ω of K φ = ω² M φ on the free dofs, scipy's eigsh in shift-invert about 0."""
    free = matrices.free_dofs
    K = matrices.K[free][:, free].tocsc()
    M = matrices.mass(mass)[free][:, free].tocsc()
    values = spla.eigsh(K, k=n_modes, M=M, sigma=0.0, which="LM")[0]
    return np.sqrt(np.sort(values))


def frequencies(framework: str, problem: Problem, n_modes: int = 3,
                mass: str = "consistent") -> np.ndarray:
    """The lowest ω by one framework's own eigen solution: the oracle's reference.modes,
    eigsh on scikit-fem's matrices, SLEPc on dolfinx's."""
    if framework == "reference":
        from reference.modes import natural_frequencies

        return natural_frequencies(problem, n_modes, mass).omega
    if framework == "fenicsx":
        from adapters.fenicsx.matrices import natural_frequencies

        return natural_frequencies(problem, n_modes, mass)
    return matrix_frequencies(assemble_matrices(framework, problem), n_modes, mass)


def quadratic_form_rounding(A: sp.spmatrix, x: np.ndarray) -> float:
    """ε |x|ᵀ|A||x| / |xᵀAx|: the relative change of xᵀAx if every entry of A moves by one
    rounding unit ε (first order). Large when xᵀAx is a small difference of large terms."""
    x = np.asarray(x, dtype=float).ravel()
    value = abs(float(x @ (A @ x)))
    bound = float(np.abs(x) @ (abs(A) @ np.abs(x)))
    return np.finfo(float).eps * bound / value if value > 0 else 0.0


def rounding_sensitivity(problem: Problem, n_modes: int = 3, mass: str = "consistent"
                         ) -> np.ndarray:
    """|δω/ω| per mode if every entry of K and M moves by one rounding unit:
    ½(ε|φ|ᵀ|K||φ|/ω² + ε|φ|ᵀ|M||φ|) for M-orthonormal φ (as ω² = φᵀKφ / φᵀMφ).

    A slender beam's bending energy φᵀKφ is a small difference of large element terms, so
    two correct assemblies, rounded differently, legitimately give lowest ω that differ by
    about this much; so do two correct eigen solvers on the same matrices (a factorisation
    is backward stable: its error acts like a perturbation of K's entries of that size).
    """
    from reference.dynamics import dynamic_system
    from reference.modes import natural_frequencies

    modes = natural_frequencies(problem, n_modes, mass)
    system = dynamic_system(problem, mass)
    shapes = modes.shapes.reshape(n_modes, -1)
    return np.array([0.5 * (quadratic_form_rounding(system.K, phi)
                            + quadratic_form_rounding(system.M, phi)) for phi in shapes])


def frequency_tolerance(problem: Problem, n_modes: int = 3, mass: str = "consistent"
                        ) -> np.ndarray:
    """max(1e-10, 2·sensitivity) per mode: the assembly's rounding and the eigen solver's
    backward error each contribute up to one ``rounding_sensitivity``."""
    return np.maximum(FREQUENCY_FLOOR, 2.0 * rounding_sensitivity(problem, n_modes, mass))


FrequencySolver = Callable[[Problem, int, str], np.ndarray]


def frequency_table(levels: tuple[int, ...] = (0, 1, 2, 3),
                    frameworks: tuple[str, ...] = FRAMEWORKS, n_modes: int = 3,
                    mass: str = "consistent", case: str = "slender_cantilever",
                    solvers: dict[str, FrequencySolver] | None = None) -> pd.DataFrame:
    """ω per level, framework and mode on the slender cantilever: the error to
    Euler–Bernoulli, the difference to the oracle and its ``frequency_tolerance``.

    ``solvers`` (name -> f(problem, n_modes, mass) -> ω) are checked besides the frameworks
    (a test passes a deliberately wrong one there)."""
    solvers = {**{name: (lambda p, n, m, name=name: frequencies(name, p, n, m))
                  for name in frameworks}, **(solvers or {})}
    import cases
    from cases.dynamics import euler_bernoulli_frequencies

    rows = []
    for level in levels:
        problem = cases.build(case, level)
        p = problem.params
        theory = euler_bernoulli_frequencies(L=p["L"], D=p["D"], E=p["E"], rho=p["rho"],
                                             n_modes=n_modes)
        tolerance = frequency_tolerance(problem, n_modes, mass)
        oracle = frequencies("reference", problem, n_modes, mass)
        for name, solver in solvers.items():
            omega = oracle if name == "reference" else solver(problem, n_modes, mass)
            difference = np.abs(omega / oracle - 1)
            for mode in range(n_modes):
                rows.append({"level": level, "n_dofs": problem.n_dofs, "framework": name,
                             "mode": mode + 1, "omega": omega[mode],
                             "omega_euler_bernoulli": theory[mode],
                             "eb_error": omega[mode] / theory[mode] - 1,
                             "difference": difference[mode], "tolerance": tolerance[mode],
                             "agrees": bool(difference[mode] <= tolerance[mode])})
    return pd.DataFrame(rows)


# --- the printed report ------------------------------------------------------------------------

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``femcheck dynamics``."""
    parser.add_argument("--levels", default="0,1,2,3",
                        help="comma-separated slender-cantilever levels of the frequency table")
    parser.add_argument("--report-dir", type=Path,
                        help="report folder (default: reports/dynamics-<timestamp>)")


TITLE = "Dynamics cross-checks"


def run(args: argparse.Namespace) -> int:
    """Print the matrix, trajectory and frequency tables and write them as a report.

    Exit status 1 when a trajectory or a frequency disagrees beyond its tolerance.
    """
    from femcheck.rendering import Section, Verdict, render_markdown, write_page
    from femcheck.usage import EXIT_FAIL, EXIT_PASS, parse_levels

    levels = tuple(parse_levels(args.levels))  # a usage error before anything is computed
    frameworks = available_frameworks()
    missing = sorted(set(FRAMEWORKS) - set(frameworks))
    matrices = pd.concat([matrix_comparison(scene.problem, scene.damping or (20.0, 0.35),
                                            frameworks[1:])
                          for scene in (factory() for factory in SCENES.values())])
    trajectories = trajectory_comparison(frameworks=frameworks)
    frequencies_ = frequency_table(levels, frameworks)
    disagreements = int((~trajectories["agrees"]).sum() + (~frequencies_["agrees"]).sum())
    verdict = ("PASS: every framework agrees with the oracle" if not disagreements
               else f"FAIL: {disagreements} comparisons beyond their tolerance")
    matrix_table = matrices.pivot_table(index=["case", "framework"], columns="matrix",
                                        values="difference", sort=False).reset_index()
    sections = [
        Section("", [Verdict(verdict, failed=bool(disagreements))]
                + ([f"Not available here (left out): {', '.join(missing)}"] if missing else [])),
        Section("Matrices against the oracle's (max-norm relative difference)", [matrix_table]),
        Section("Trajectories (implicit Euler, consistent mass; max over time)",
                [trajectories.drop(columns=["probe_max", "energy_max"])]),
        Section("Natural frequencies of the slender cantilever (consistent mass)", [frequencies_]),
    ]
    print(render_markdown(TITLE, sections))
    folder = args.report_dir or Path("reports") / time.strftime("dynamics-%Y%m%d-%H%M%S")
    write_page(folder, TITLE, sections)
    matrices.to_csv(folder / "matrices.csv", index=False)
    trajectories.to_csv(folder / "trajectories.csv", index=False)
    frequencies_.to_csv(folder / "frequencies.csv", index=False)
    print(f"\nreport: {folder / 'index.html'}")
    return EXIT_FAIL if disagreements else EXIT_PASS
