"""The five stress studies as findings: each runs its core function and judges the tables.

``STUDIES`` maps a name to a function (options, folder) -> ``StudyResult``; ``SIZES`` holds
the options of each study per size ("tiny" for tests, "default"). A finding is "ok" (as
theory predicts), "warn" (a limitation a user must know about) or "fail" (femcheck, the
oracle or the theory disagree); the thresholds and their reasons are in each finding's text.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .study_figures import (
    draw_compression,
    draw_critical_steps,
    draw_lines,
    draw_rotation_energies,
    draw_scale_map,
    plot_to_file,
)

STATUSES = ("ok", "warn", "fail")


@dataclass
class StudyResult:
    """What one study found: its tables, findings (status, text) and plot files."""

    name: str
    title: str
    tables: dict[str, pd.DataFrame]
    findings: list[tuple[str, str]] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        return any(status == "fail" for status, _ in self.findings)


SIZES: dict[str, dict[str, dict]] = {
    "tiny": {
        "critical_step": dict(levels=(0,), n_steps=1000, bracket=1.005),
        "locking": dict(nus=(0.3, 0.49, 0.4999), cantilever_levels=(0,), stream_sizes=(8,)),
        "conditioning": dict(sizes=(4, 8), nus=(0.3, 0.49, 0.499), aspects=(1, 4, 16), n=8),
        "scaling": dict(cases_and_levels=(("cantilever", 0,
                                           {"L": 4.0, "D": 1.0, "E": 1.0, "P": 1.0}),),
                        moduli=(1e-3, 1.0, 1e12), lengths=(1e-6, 1.0, 1e6)),
        "quality": dict(n=4, ratios=(1, 4, 16), perturbations=(0.0, 0.3), tet_level=0),
        "rotation": dict(dims=(2,), adapters=("reference", "skfem")),
        "compression": dict(steps=20, adapters=("reference", "skfem")),
        "small_load": dict(cases=("bending2d",), fractions=(0.004, 0.008, 0.016),
                           adapters=("reference", "skfem")),
    },
    "default": {name: {} for name in
                ("critical_step", "locking", "conditioning", "scaling", "quality", "rotation",
                 "compression", "small_load")},
}


def study_critical_step(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.critical_step import critical_step_study

    table = critical_step_study(**options)
    findings = []
    for row in table.itertuples():
        where = f"level {row.level}, {row.mass} mass"
        off = abs(row.measured_over_bound - 1.0)
        findings.append(("ok" if off <= 0.02 else "fail",
                         f"{where}: bisected critical step {row.h_measured:.4g} vs the ω_max "
                         f"bound {row.h_bound_omega_max:.4g} (ω_max = {row.omega_max:.4g}): "
                         f"off by {off:.2%} (allowed 2 %: the bisection bracket plus the growth "
                         "a finite run can show)"))
        agree = abs(row.h_bound_spectrum / row.h_bound_omega_max - 1.0)
        findings.append(("ok" if agree <= 1e-8 else "fail",
                         f"{where}: the full damped spectrum gives {row.h_bound_spectrum:.6g}, "
                         f"the ω_max formula {row.h_bound_omega_max:.6g} (relative difference "
                         f"{agree:.1e}; the same eigenvalues by two routes, allowed 1e-8)"))
        findings.append(("ok" if row.h_undamped_spectrum == 0.0 else "fail",
                         f"{where}: undamped, explicit Euler has no stable step (critical step "
                         f"{row.h_undamped_spectrum:g}, Re κ = 0)"))
        stable = row.implicit_energy_monotone and row.implicit_max_energy_ratio <= 1.0
        findings.append(("ok" if stable else "fail",
                         f"{where}: implicit Euler at 100× the critical step: energy never rises "
                         f"(max/initial {row.implicit_max_energy_ratio:.3g}, final/initial "
                         f"{row.implicit_final_energy_ratio:.3g})"))
    plots = [plot_to_file(folder / "critical_step.png", lambda ax: draw_critical_steps(ax, table))]
    return StudyResult("critical_step",
                       "Explicit Euler's critical time step (Report #5 block, damped)",
                       {"critical_step": table}, findings, plots)


def study_locking(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.locking import locking_study

    table = locking_study(**options)
    findings = []
    groups = table.groupby(["problem", "diagonal", "n_cells"], sort=False)
    for (problem, diagonal, n_cells), part in groups:
        first, last = part.iloc[0], part.iloc[-1]
        where = f"{problem}, {diagonal}, {n_cells} cells"
        if diagonal == "right":
            decreasing = bool(np.all(np.diff(part["fraction"]) < 0))
            locks = last["fraction"] < 0.5 * first["fraction"]
            findings.append(("warn" if decreasing and locks else "fail",
                             f"{where}: P1 LOCKS — the displacement falls from "
                             f"{first['fraction']:.3f} of the exact one at ν = {first['nu']} to "
                             f"{last['fraction']:.3f} at ν = {last['nu']} "
                             "(expected: decreasing to well below half)"))
        else:
            steady = abs(last["fraction"] / first["fraction"] - 1.0) <= 0.1
            findings.append(("ok" if steady else "warn",
                             f"{where}: fraction {first['fraction']:.3f} at ν = {first['nu']}, "
                             f"{last['fraction']:.3f} at ν = {last['nu']} (crossed meshes keep "
                             "enough divergence-free P1 fields: no locking expected, "
                             "≤ 10 % change)"))
    plots = [plot_to_file(folder / "locking.png", lambda ax: draw_lines(
        ax, table, ["problem", "diagonal", "n_cells"], x="nu", y="fraction",
        xlabel="ν", ylabel="computed / exact displacement", xtransform=lambda nu: 0.5 - nu,
        xlog=True, xname="0.5 − ν"))]
    return StudyResult("locking", "Volumetric locking as ν → 0.5 (plane strain)",
                       {"locking": table}, findings, plots)


def study_conditioning(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.conditioning import conditioning_slopes, conditioning_study

    table = conditioning_study(**options)
    slopes = conditioning_slopes(table)
    expected = {"h": (2.0, 0.3, "κ₂ ∝ h⁻²"), "nu-crossed": (1.0, 0.25, "κ₂ ∝ 1/(1−2ν)"),
                "aspect-cells": (2.0, 0.4,
                                 "κ₂ ∝ (h/a)⁻² for elements of aspect a in a fixed domain")}
    findings = []
    for row in slopes.itertuples():
        text = (f"{row.series}: κ₂ exponent {row.kappa2_exponent:.2f} against {row.against} "
                f"(κ₂ {row.kappa2_first:.3g} → {row.kappa2_last:.3g}); CG+AMG iterations "
                f"{row.iterations_first} → {row.iterations_last}")
        if row.series in expected:
            target, band, theory = expected[row.series]
            status = "ok" if abs(row.kappa2_exponent - target) <= band else "fail"
            findings.append((status, f"{text}; theory {theory}: {target} ± {band}"))
        else:
            grew = row.iterations_last > 1.5 * row.iterations_first
            findings.append(("warn" if grew else "ok", text))
    if not table["cg_converged"].all():
        unconverged = table[~table["cg_converged"]].itertuples()
        findings.append(("fail", "CG+AMG did not converge on: "
                         + ", ".join(f"{r.series} {r.parameter}" for r in unconverged)))
    plots = [plot_to_file(folder / "conditioning.png", lambda ax: draw_lines(
        ax, table, ["series"], x="parameter", y="kappa2", xlabel="parameter (n, ν or aspect)",
        ylabel="κ₂(K_ff)", xtransform=lambda p: np.where(p < 0.5, 1.0 / (1.0 - 2.0 * p), p),
        xlog=True, ylog=True, xname="n, 1/(1−2ν) or aspect ratio"))]
    return StudyResult("conditioning", "Conditioning of K_ff and CG+AMG iterations",
                       {"conditioning": table, "conditioning_exponents": slopes}, findings, plots)


def study_scaling(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.scale_invariance import CONFLICT, RELATIVE_CHANGE, scale_invariance_study

    table = scale_invariance_study(**options)
    keys = ["case", "E", "length_scale"]
    summary = table.groupby(keys, sort=False).agg(
        validation=("validation", "first"), solvers_passed=("passed", "sum"),
        solvers=("solver", "count"), max_displacement_diff=("max_rel_displacement_diff", "max"),
        max_energy_diff=("rel_energy_diff", "max"),
        validation_rejects_conflict=("validation_rejects_conflict", "first"),
        oracle_rejects_conflict=("oracle_rejects_conflict", "first"),
        baseline_detects_change=("baseline_detects_1e-6", "all")).reset_index()
    findings = []
    broken = table[~table["passed"].astype(bool)]
    findings.append(("ok" if broken.empty else "fail",
                     f"dimensionless displacement and energy identical within tolerance in "
                     f"{int(table['passed'].sum())} of {len(table)} case × E × ℓ × solver runs "
                     f"(largest difference {table['max_rel_displacement_diff'].max():.1e})"
                     + ("" if broken.empty else "; failing: " + "; ".join(
                         f"{_scaled_run(r)} {r.solver}" for r in broken.itertuples()))))
    invalid = summary[summary["validation"] != "ok"]
    findings.append(("ok" if invalid.empty else "fail",
                     "validation accepts every scaled problem" if invalid.empty else
                     "validation REJECTS scaled problems (validation side): " + "; ".join(
                         f"{_scaled_run(r)}: {r.validation}" for r in invalid.itertuples())))
    sides = (("validation_rejects_conflict", "validation (contracts.validation)"),
             ("oracle_rejects_conflict", "the oracle (contracts.validation.constrained_dofs)"))
    for column, side in sides:
        tested = summary[summary[column].notna()]
        missed = tested[~tested[column].astype(bool)]
        findings.append(("ok" if missed.empty else "warn",
                         f"{side} rejects Dirichlet values {CONFLICT - 1:.0%} apart at every scale"
                         if missed.empty else
                         f"{side} MISSES Dirichlet values {CONFLICT - 1:.0%} apart at "
                         + ", ".join(f"E={r.E:g} ℓ={r.length_scale:g}" for r in missed.itertuples())
                         + " — its tolerance has an absolute floor (1e-12·(1 + |ū|)), so it "
                         "cannot tell prescribed displacements ≲ 1e-10 apart"))
    blind = summary[~summary["baseline_detects_change"].astype(bool)]
    findings.append(("ok" if blind.empty else "warn",
                     "a baseline check notices a 1e-6 change of the strain energy at every scale"
                     if blind.empty else
                     "harness side (contracts.checks tolerance 'baseline', femcheck.verdict's "
                     f"probe floor): a relative change of {RELATIVE_CHANGE:g} in the strain "
                     "energy PASSES the baseline check at "
                     + ", ".join(_scaled_run(r) for r in blind.itertuples())
                     + " — an absolute floor swamps small energies or probes: the baselines stop "
                     "guarding those scales"))
    iterative = table[table["solver"].str.contains("cg")]
    if not iterative.empty:
        worst = iterative.loc[iterative["max_rel_displacement_diff"].idxmax()]
        direct = table[~table["solver"].str.contains("cg")]["max_rel_displacement_diff"].max()
        consistent = worst["max_rel_displacement_diff"] <= 1e3 * max(direct, 1e-13)
        where = (f"({worst['max_rel_displacement_diff']:.1e}, within its "
                 f"{worst['tolerance']:g}; direct solves: {direct:.1e}) at {worst['case']} "
                 f"E={worst['E']:g} ℓ={worst['length_scale']:g}, after "
                 f"{worst['iterations']:.0f} iterations instead of "
                 f"{worst['base_iterations']:.0f}")
        findings.append(("ok" if consistent else "warn",
                         "CG+AMG is as scale invariant as the direct solves: it differs most "
                         f"from its unscaled run {where}" if consistent else
                         f"CG+AMG differs from its unscaled run {where}: its relative-residual "
                         "stop ‖b − Au‖/‖b‖ is not unit-consistent here — check that the "
                         "constrained rows of the eliminated system carry forces, not "
                         "displacements (oracle side: reference.constraints.elimination_system "
                         "with linear_solvers.cg_amg_solve)"))
    plots = [plot_to_file(folder / "scaling.png", lambda ax: draw_scale_map(ax, summary))]
    return StudyResult("scaling", "Scale invariance over E and length",
                       {"scaling": table, "scaling_summary": summary}, findings, plots)


def _scaled_run(row) -> str:
    """One scaled run of the scale-invariance study, as its findings name it."""
    return f"{row.case} E={row.E:g} ℓ={row.length_scale:g}"


def study_quality(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.quality import quality_study

    table = quality_study(**options)
    findings = []
    for family, part in table.groupby("family", sort=False):
        first, last = part.iloc[0], part.iloc[-1]
        growth = last["h1_rel_error"] / first["h1_rel_error"]
        text = (f"{family}: min radius ratio {first['min_radius_ratio']:.3f} → "
                f"{last['min_radius_ratio']:.3f}, angles [{last['min_angle_deg']:.1f}°, "
                f"{last['max_angle_deg']:.1f}°] at the worst mesh; H1 relative error "
                f"{first['h1_rel_error']:.3f} → {last['h1_rel_error']:.3f} (×{growth:.2f})")
        if family == "stretched":
            findings.append(("ok" if growth <= 1.1 else "fail",
                             text + " — right triangles: no maximum-angle growth, error must "
                             "not grow (≤ ×1.1)"))
        elif family == "caps":
            findings.append(("warn" if growth > 1.5 else "fail",
                             text + " — maximum angle → 180°: the error grows (Babuška–Aziz); "
                             "the radius ratio alone does not tell this family from 'stretched'"))
        else:
            findings.append(("ok" if growth <= 1.5 else "warn", text))
    plots = [plot_to_file(folder / "quality.png", lambda ax: draw_lines(
        ax, table, ["family"], x="max_angle_deg", y="h1_rel_error", xlabel="largest angle (°)",
        ylabel="H1 relative error", ylog=True))]
    return StudyResult("quality", "Element quality (slivers, high aspect ratio) and the error",
                       {"quality": table}, findings, plots)


def study_rotation(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.rigid_rotation import rotation_study

    table = rotation_study(**options)
    return StudyResult("rotation", "Large rotation: the linear model's spurious energy (slides)",
                       {"rotation": table}, rotation_findings(table),
                       [plot_to_file(folder / "rotation.png",
                                     lambda ax: draw_rotation_energies(ax, table))])


#: the closed form U_linear(θ) is exact for P1 (F is constant per element): it must hold to
#: the linear direct solves' round-off floor
ROTATION_RTOL = 1e-10


def skipped_finding(findings: list, where: str, part: pd.DataFrame) -> bool:
    """Adds a warning for an adapter that skipped every run (it claims the law but cannot
    do it here: a limitation, not a disagreement, as in ``femcheck run``); True if so."""
    if not (part["status"] == "skipped").all():
        return False
    findings.append(("warn", f"{where}: skipped: {part['reason'].iloc[0]}"))
    return True


def failed_finding(findings: list, where: str, part: pd.DataFrame,
                   label: Callable[[tuple], str] | None = None, at: str = "") -> bool:
    """Adds a failure for the runs of ``part`` that did not solve, each named by
    ``label(row)`` (``at`` before the first) with its reason, or by the first reason
    alone without ``label``; True if any did not solve."""
    failed = part[part["status"] != "ok"]
    if failed.empty:
        return False
    if label is None:
        detail = f": {failed['reason'].iloc[0]}"
    else:
        detail = f" at {at}" + "; ".join(f"{label(row)}: {row.reason}"
                                         for row in failed.itertuples())
    findings.append(("fail", f"{where}: the solve failed{detail}"))
    return True


def rotation_findings(table: pd.DataFrame) -> list[tuple[str, str]]:
    """Per dim × law × adapter: the linear energy against 2(λ+μ)(1 − cos θ)²V, the
    hyperelastic ones against the round-off bound; a failed solve is a failure. Every node
    is prescribed, so each displacement must be (R − I)X to round-off of the bar's length."""
    from femcheck.stress.rigid_rotation import LENGTH

    findings = []
    for (dim, law, adapter), part in table.groupby(["dim", "law", "adapter"], sort=False):
        where = f"{dim}D {law} through {adapter}"
        if (skipped_finding(findings, where, part)
                or failed_finding(findings, where, part, lambda row: f"{row.angle:g}°")):
            continue
        energies = ", ".join(f"{r.angle:g}° {r.strain_energy:.3g}" for r in part.itertuples())
        placed = part["max_displacement_error"].max()
        if law == "linear":
            off = float((part["strain_energy"] / part["expected_energy"] - 1.0).abs().max())
            ok = off <= ROTATION_RTOL and bool(np.all(np.diff(part["strain_energy"]) > 0))
            findings.append(("ok" if ok else "fail",
                             f"{where}: the Cauchy strain is not rotation invariant — a rigid "
                             f"rotation stores U = {energies} (grows with θ), the closed form "
                             f"2(λ+μ)(1 − cos θ)²V to {off:.1e} (allowed {ROTATION_RTOL:g}: "
                             "exact for P1, round-off only)"))
        else:
            worst = float((part["strain_energy"].abs() / part["round_off_bound"]).max())
            bound = part["round_off_bound"].max()
            findings.append(("ok" if worst <= 1.0 else "fail",
                             f"{where}: rigid rotations store U = {energies}: at most "
                             f"{worst:.1e} of the round-off bound {bound:.1e} "
                             "(Green strain is rotation invariant; the bound is the first-order "
                             "round-off of F from the rotated coordinates)"))
        if placed > 1e-12 * LENGTH:
            findings.append(("fail", f"{where}: the displacement is not the prescribed rotation "
                             f"(off by {placed:.1e}; every node is prescribed)"))
    return findings


def study_compression(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.strong_compression import compression_study, force_control_study

    table = compression_study(**options)
    forced = force_control_study(adapters=options.get("adapters"))
    return StudyResult("compression",
                       "StVK under strong compression against Neo-Hookean (uniaxial strain)",
                       {"compression": table, "compression_force_control": forced},
                       compression_findings(table) + force_control_findings(forced),
                       [plot_to_file(folder / "compression.png",
                                     lambda ax: draw_compression(ax, table))])


#: every node is prescribed, so F = diag(1, s) exactly: forces agree with the closed forms
#: to round-off (the linear direct solves' floor)
COMPRESSION_RTOL = 1e-10
#: a least-squares cubic through samples of a cubic is exact up to round-off times the
#: conditioning of its (scaled) Vandermonde system, far below this
PEAK_TOLERANCE = 1e-8


def compression_findings(table: pd.DataFrame) -> list[tuple[str, str]]:
    """Per law × adapter: the forces against the closed forms; StVK's peak stretch and force
    found from the code's forces against 1/√3 and −(λ+2μ)/(3√3) (named as a warning: the
    law's known weakness); Neo-Hookean's force monotone."""
    from femcheck.stress.strong_compression import peak_stretch, squeezed_block, stvk_peak

    findings = []
    for (law, adapter), part in table.groupby(["law", "adapter"], sort=False):
        where = f"{law} through {adapter}"
        if skipped_finding(findings, where, part) or failed_finding(findings, where, part):
            continue
        scale = float(part["expected_force"].abs().max())
        off = float((part["force"] - part["expected_force"]).abs().max()) / scale
        findings.append(("ok" if off <= COMPRESSION_RTOL else "fail",
                         f"{where}: the top force at {len(part)} stretches down to "
                         f"s = {part['stretch'].min():.2g} matches the closed form P_yy(s) to "
                         f"{off:.1e} of its largest (allowed {COMPRESSION_RTOL:g}: every node "
                         "prescribed, F exact)"))
        s, force = part["stretch"].to_numpy(), part["force"].to_numpy()
        if law == "stvk":
            found_s, found_force = peak_stretch(s, force)
            exact_s, exact_force = stvk_peak(squeezed_block())
            agrees = (abs(found_s - exact_s) <= PEAK_TOLERANCE
                      and abs(found_force / exact_force - 1.0) <= PEAK_TOLERANCE)
            findings.append(("warn" if agrees else "fail",
                             f"{where}: StVK LOSES CONVEXITY under compression — the force peaks "
                             f"at stretch {found_s:.6f} (analytic 1/√3 = {exact_s:.6f}) with "
                             f"{found_force:.4g} (analytic −(λ+2μ)/(3√3) = {exact_force:.4g}), "
                             f"then falls to {force[-1]:.3g} at s = {s[-1]:.2g}; squashed flat an "
                             f"element costs only (λ+2μ)/8 per volume, so nothing stops it "
                             f"inverting (energy at s = {s[-1]:.2g}: "
                             f"{part['energy_per_volume'].iloc[-1]:.3g}; peak within "
                             f"{PEAK_TOLERANCE:g})"))
        else:
            monotone = bool(np.all(np.diff(force) < 0.0))
            findings.append(("ok" if monotone else "fail",
                             f"{where}: the compressive force grows monotonically to "
                             f"{force[-1]:.3g} at s = {s[-1]:.2g} (energy "
                             f"{part['energy_per_volume'].iloc[-1]:.3g}; ψ → ∞ as J → 0)"))
    return findings


def study_small_load(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.small_load import small_load_study

    table = small_load_study(**options)
    return StudyResult("small_load", "Small-load limit: nonlinear → linear as the load squared",
                       {"small_load": table}, small_load_findings(table),
                       [plot_to_file(folder / "small_load.png", lambda ax: draw_lines(
                           ax, table[table["status"] == "ok"], ["case", "adapter"],
                           x="load_fraction", y="difference", xlabel="load / full load",
                           ylabel="max |u_nonlinear − u_linear|", xlog=True, ylog=True))])


#: u_nl − u_lin = t²u₂ + O(t³): at t ≤ 0.032 the t³ term bends the fitted slope by a few
#: hundredths at most (observed: 2.000–2.001)
SMALL_LOAD_EXPONENT = (2.0, 0.1)


def small_load_findings(table: pd.DataFrame) -> list[tuple[str, str]]:
    """Per case × adapter: the fitted exponent of the nonlinear − linear difference on the
    load against 2 ± 0.1; a failed solve is a failure."""
    from femcheck.stress.small_load import fitted_exponent

    target, band = SMALL_LOAD_EXPONENT
    findings = []
    for (case, adapter), part in table.groupby(["case", "adapter"], sort=False):
        where = f"{case} ({part['law'].iloc[0]}) through {adapter}"
        if (skipped_finding(findings, where, part)
                or failed_finding(findings, where, part,
                                  lambda row: f"{row.load_fraction:g}", at="load ")):
            continue
        slope = fitted_exponent(part["load_fraction"], part["difference"])
        findings.append(("ok" if abs(slope - target) <= band else "fail",
                         f"{where}: max|u_nl − u_lin| falls as load^{slope:.3f} (expected "
                         f"{target:g} ± {band:g}) from {part['relative_difference'].iloc[-1]:.1e} "
                         f"to {part['relative_difference'].iloc[0]:.1e} of the displacement at "
                         f"loads {part['load_fraction'].iloc[-1]:g} → "
                         f"{part['load_fraction'].iloc[0]:g}"))
    return findings


def force_control_findings(table: pd.DataFrame) -> list[tuple[str, str]]:
    """compression2d past StVK's limit load: Neo-Hookean must be solved, StVK must not
    return a (right-side-out) equilibrium the oracle does not have."""
    findings = []
    for row in table.itertuples():
        where = f"compression2d at p = {row.pressure:g}, {row.law} through {row.adapter}"
        if row.status == "skipped":
            findings.append(("warn", f"{where}: skipped: {row.reason}"))
        elif row.law == "neo_hookean":
            findings.append(("ok" if row.status == "ok" else "fail",
                             f"{where}: {'solved' if row.status == 'ok' else 'FAILED'} "
                             f"(corner u_y {row.corner_uy:.4g}; ψ → ∞ as J → 0 keeps it right "
                             f"side out){'' if row.status == 'ok' else ': ' + row.reason}"))
        else:
            findings.append(("warn" if row.status != "ok" else "fail",
                             f"{where}: no equilibrium with every element right side out past "
                             f"StVK's limit load — {row.reason[:300]}" if row.status != "ok"
                             else f"{where}: returned an admitted equilibrium (corner u_y "
                             f"{row.corner_uy:.4g}) where the oracle finds none"))
    return findings


STUDIES: dict[str, Callable[[dict, Path], StudyResult]] = {
    "critical_step": study_critical_step,
    "locking": study_locking,
    "conditioning": study_conditioning,
    "scaling": study_scaling,
    "quality": study_quality,
    "rotation": study_rotation,
    "compression": study_compression,
    "small_load": study_small_load,
}
