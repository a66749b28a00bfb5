"""``femcheck stress``: numerical-stability stress tests, written as a report.

Five studies (``--studies``, default all), each a core function in its own module that
returns tables, turned here into findings and plots:

- ``critical_step`` (femcheck.stress.dynamics): explicit Euler's critical step by
  bisection against the ω_max bound and the damped spectrum; implicit Euler at 100×;
- ``locking`` (femcheck.stress.locking): displacement fraction of the exact solution as
  ν → 0.5 in plane strain, one-diagonal and crossed meshes;
- ``conditioning`` (femcheck.stress.conditioning): κ₂(K_ff) and CG+AMG iterations
  against h, ν and the element aspect ratio;
- ``scaling`` (femcheck.stress.scaling): dimensionless results over E ∈ [1e-3, 1e12] and
  lengths ∈ [1e-6, 1e6], and whether validation and baseline tolerances survive the scale;
- ``quality`` (femcheck.stress.quality): radius ratio and angles of perturbed, stretched
  and cap meshes against the L2/H1 errors.

Each finding is "ok" (as theory predicts), "warn" (a limitation a user must know about:
locking, a tolerance that stops working at some scale) or "fail" (femcheck, the oracle or
the theory disagree: exit status 1). The folder (default reports/stress-<timestamp>)
holds index.md, a self-contained index.html, one CSV per table, results.json and PNG plots.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from femcheck.rendering import (Command, Emphasis, Findings, Section, Verdict, jsonable,
                                markdown_table, write_page)
from femcheck.usage import EXIT_FAIL, EXIT_PASS, UsageError, split_list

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


# ------------------------------------------------------------------ sizes

SIZES: dict[str, dict[str, dict]] = {
    "tiny": {
        "critical_step": dict(levels=(0,), n_steps=1000, bracket=1.005),
        "locking": dict(nus=(0.3, 0.49, 0.4999), cantilever_levels=(0,), stream_sizes=(8,)),
        "conditioning": dict(sizes=(4, 8), nus=(0.3, 0.49, 0.499), aspects=(1, 4, 16), n=8),
        "scaling": dict(cases_and_levels=(("cantilever", 0, {"L": 4.0, "D": 1.0, "E": 1.0, "P": 1.0}),),
                        moduli=(1e-3, 1.0, 1e12), lengths=(1e-6, 1.0, 1e6)),
        "quality": dict(n=4, ratios=(1, 4, 16), perturbations=(0.0, 0.3), tet_level=0),
    },
    "default": {name: {} for name in ("critical_step", "locking", "conditioning", "scaling", "quality")},
}


# ------------------------------------------------------------------ the studies


def study_critical_step(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.dynamics import critical_step_study

    table = critical_step_study(**options)
    findings = []
    for row in table.itertuples():
        where = f"level {row.level}, {row.mass} mass"
        off = abs(row.measured_over_bound - 1.0)
        findings.append(("ok" if off <= 0.02 else "fail",
                         f"{where}: bisected critical step {row.h_measured:.4g} vs the ω_max bound "
                         f"{row.h_bound_omega_max:.4g} (ω_max = {row.omega_max:.4g}): off by {off:.2%} "
                         "(allowed 2 %: the bisection bracket plus the growth a finite run can show)"))
        agree = abs(row.h_bound_spectrum / row.h_bound_omega_max - 1.0)
        findings.append(("ok" if agree <= 1e-8 else "fail",
                         f"{where}: the full damped spectrum gives {row.h_bound_spectrum:.6g}, the ω_max "
                         f"formula {row.h_bound_omega_max:.6g} (relative difference {agree:.1e}; "
                         "the same eigenvalues by two routes, allowed 1e-8)"))
        findings.append(("ok" if row.h_undamped_spectrum == 0.0 else "fail",
                         f"{where}: undamped, explicit Euler has no stable step (critical step "
                         f"{row.h_undamped_spectrum:g}, Re κ = 0)"))
        findings.append(("ok" if row.implicit_energy_monotone and row.implicit_max_energy_ratio <= 1.0 else "fail",
                         f"{where}: implicit Euler at 100× the critical step: energy never rises "
                         f"(max/initial {row.implicit_max_energy_ratio:.3g}, final/initial "
                         f"{row.implicit_final_energy_ratio:.3g})"))
    plots = [_plot(folder / "critical_step.png", lambda ax: _bar_critical(ax, table))]
    return StudyResult("critical_step", "Explicit Euler's critical time step (Report #5 block, damped)",
                       {"critical_step": table}, findings, plots)


def study_locking(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.locking import locking_study

    table = locking_study(**options)
    findings = []
    for (problem, diagonal, n_cells), part in table.groupby(["problem", "diagonal", "n_cells"], sort=False):
        first, last = part.iloc[0], part.iloc[-1]
        where = f"{problem}, {diagonal}, {n_cells} cells"
        if diagonal == "right":
            decreasing = bool(np.all(np.diff(part["fraction"]) < 0))
            locks = last["fraction"] < 0.5 * first["fraction"]
            findings.append(("warn" if decreasing and locks else "fail",
                             f"{where}: P1 LOCKS — the displacement falls from {first['fraction']:.3f} of "
                             f"the exact one at ν = {first['nu']} to {last['fraction']:.3f} at ν = "
                             f"{last['nu']} (expected: decreasing to well below half)"))
        else:
            steady = abs(last["fraction"] / first["fraction"] - 1.0) <= 0.1
            findings.append(("ok" if steady else "warn",
                             f"{where}: fraction {first['fraction']:.3f} at ν = {first['nu']}, "
                             f"{last['fraction']:.3f} at ν = {last['nu']} (crossed meshes keep enough "
                             "divergence-free P1 fields: no locking expected, ≤ 10 % change)"))
    plots = [_plot(folder / "locking.png", lambda ax: _lines(
        ax, table, ["problem", "diagonal", "n_cells"], x="nu", y="fraction",
        xlabel="ν", ylabel="computed / exact displacement", xtransform=lambda nu: 0.5 - nu,
        xlog=True, xname="0.5 − ν"))]
    return StudyResult("locking", "Volumetric locking as ν → 0.5 (plane strain)", {"locking": table},
                       findings, plots)


def study_conditioning(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.conditioning import conditioning_slopes, conditioning_study

    table = conditioning_study(**options)
    slopes = conditioning_slopes(table)
    expected = {"h": (2.0, 0.3, "κ₂ ∝ h⁻²"), "nu-crossed": (1.0, 0.25, "κ₂ ∝ 1/(1−2ν)"),
                "aspect-cells": (2.0, 0.4, "κ₂ ∝ (h/a)⁻² for elements of aspect a in a fixed domain")}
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
            findings.append(("warn" if row.iterations_last > 1.5 * row.iterations_first else "ok", text))
    if not table["cg_converged"].all():
        findings.append(("fail", "CG+AMG did not converge on: "
                         + ", ".join(f"{r.series} {r.parameter}" for r in table[~table["cg_converged"]].itertuples())))
    plots = [_plot(folder / "conditioning.png", lambda ax: _lines(
        ax, table, ["series"], x="parameter", y="kappa2", xlabel="parameter (n, ν or aspect)",
        ylabel="κ₂(K_ff)", xtransform=lambda p: np.where(p < 0.5, 1.0 / (1.0 - 2.0 * p), p),
        xlog=True, ylog=True, xname="n, 1/(1−2ν) or aspect ratio"))]
    return StudyResult("conditioning", "Conditioning of K_ff and CG+AMG iterations",
                       {"conditioning": table, "conditioning_exponents": slopes}, findings, plots)


def study_scaling(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.scaling import CONFLICT, RELATIVE_CHANGE, scale_invariance_study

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
                         f"{r.case} E={r.E:g} ℓ={r.length_scale:g} {r.solver}" for r in broken.itertuples()))))
    invalid = summary[summary["validation"] != "ok"]
    findings.append(("ok" if invalid.empty else "fail",
                     "validation accepts every scaled problem" if invalid.empty else
                     "validation REJECTS scaled problems (validation side): " + "; ".join(
                         f"{r.case} E={r.E:g} ℓ={r.length_scale:g}: {r.validation}" for r in invalid.itertuples())))
    for column, side in (("validation_rejects_conflict", "validation (femcheck.validation)"),
                         ("oracle_rejects_conflict", "the oracle (reference.constraints.constrained_dofs)")):
        tested = summary[summary[column].notna()]
        missed = tested[~tested[column].astype(bool)]
        findings.append(("ok" if missed.empty else "warn",
                         f"{side} rejects Dirichlet values {CONFLICT - 1:.0%} apart at every scale"
                         if missed.empty else
                         f"{side} MISSES Dirichlet values {CONFLICT - 1:.0%} apart at "
                         + ", ".join(f"E={r.E:g} ℓ={r.length_scale:g}" for r in missed.itertuples())
                         + " — its tolerance has an absolute floor (1e-12·(1 + |ū|)), so it cannot tell "
                         "prescribed displacements ≲ 1e-10 apart"))
    blind = summary[~summary["baseline_detects_change"].astype(bool)]
    findings.append(("ok" if blind.empty else "warn",
                     "a baseline check notices a 1e-6 change of the strain energy at every scale" if blind.empty else
                     f"harness side (femcheck.checks tolerance 'baseline', femcheck.verdict's probe floor): a "
                     f"relative change of {RELATIVE_CHANGE:g} in the strain energy PASSES the baseline check at "
                     + ", ".join(f"{r.case} E={r.E:g} ℓ={r.length_scale:g}" for r in blind.itertuples())
                     + " — an absolute floor swamps small energies or probes: the baselines stop "
                     "guarding those scales"))
    iterative = table[table["solver"].str.contains("cg")]
    if not iterative.empty:
        worst = iterative.loc[iterative["max_rel_displacement_diff"].idxmax()]
        direct = table[~table["solver"].str.contains("cg")]["max_rel_displacement_diff"].max()
        consistent = worst["max_rel_displacement_diff"] <= 1e3 * max(direct, 1e-13)
        where = (f"({worst['max_rel_displacement_diff']:.1e}, within its {worst['tolerance']:g}; direct "
                 f"solves: {direct:.1e}) at {worst['case']} E={worst['E']:g} ℓ={worst['length_scale']:g}, "
                 f"after {worst['iterations']:.0f} iterations instead of {worst['base_iterations']:.0f}")
        findings.append(("ok" if consistent else "warn",
                         f"CG+AMG is as scale invariant as the direct solves: it differs most from its "
                         f"unscaled run {where}" if consistent else
                         f"CG+AMG differs from its unscaled run {where}: its relative-residual stop "
                         "‖b − Au‖/‖b‖ is not unit-consistent here — check that the constrained rows of the "
                         "eliminated system carry forces, not displacements (oracle side: reference."
                         "constraints.elimination_system with linear_solvers.cg_amg_solve)"))
    plots = [_plot(folder / "scaling.png", lambda ax: _heatmap(ax, summary))]
    return StudyResult("scaling", "Scale invariance over E and length", {"scaling": table, "scaling_summary": summary},
                       findings, plots)


def study_quality(options: dict, folder: Path) -> StudyResult:
    from femcheck.stress.quality import quality_study

    table = quality_study(**options)
    findings = []
    for family, part in table.groupby("family", sort=False):
        first, last = part.iloc[0], part.iloc[-1]
        growth = last["h1_rel_error"] / first["h1_rel_error"]
        text = (f"{family}: min radius ratio {first['min_radius_ratio']:.3f} → {last['min_radius_ratio']:.3f}, "
                f"angles [{last['min_angle_deg']:.1f}°, {last['max_angle_deg']:.1f}°] at the worst mesh; "
                f"H1 relative error {first['h1_rel_error']:.3f} → {last['h1_rel_error']:.3f} (×{growth:.2f})")
        if family == "stretched":
            findings.append(("ok" if growth <= 1.1 else "fail",
                             text + " — right triangles: no maximum-angle growth, error must not grow (≤ ×1.1)"))
        elif family == "caps":
            findings.append(("warn" if growth > 1.5 else "fail",
                             text + " — maximum angle → 180°: the error grows (Babuška–Aziz); the radius "
                             "ratio alone does not tell this family from 'stretched'"))
        else:
            findings.append(("ok" if growth <= 1.5 else "warn", text))
    plots = [_plot(folder / "quality.png", lambda ax: _lines(
        ax, table, ["family"], x="max_angle_deg", y="h1_rel_error", xlabel="largest angle (°)",
        ylabel="H1 relative error", ylog=True))]
    return StudyResult("quality", "Element quality (slivers, high aspect ratio) and the error",
                       {"quality": table}, findings, plots)


STUDIES: dict[str, Callable[[dict, Path], StudyResult]] = {
    "critical_step": study_critical_step,
    "locking": study_locking,
    "conditioning": study_conditioning,
    "scaling": study_scaling,
    "quality": study_quality,
}


# ------------------------------------------------------------------ plots


def _plot(path: Path, draw: Callable) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 4.5))
    draw(axes)
    axes.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _lines(ax, table: pd.DataFrame, groups: list[str], *, x: str, y: str, xlabel: str, ylabel: str,
           xtransform=None, xlog=False, ylog=False, xname=None) -> None:
    for key, part in table.groupby(groups, sort=False):
        values = part[x].to_numpy(float)
        ax.plot(xtransform(values) if xtransform else values, part[y], "o-",
                label=" ".join(map(str, key if isinstance(key, tuple) else (key,))))
    ax.set_xscale("log" if xlog else "linear")
    ax.set_yscale("log" if ylog else "linear")
    ax.set_xlabel(xname or xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)


def _bar_critical(ax, table: pd.DataFrame) -> None:
    labels = [f"L{r.level} {r.mass}" for r in table.itertuples()]
    positions = np.arange(len(table))
    ax.bar(positions - 0.2, table["h_bound_omega_max"], 0.4, label="bound from ω_max")
    ax.bar(positions + 0.2, table["h_measured"], 0.4, label="bisected")
    ax.set_xticks(positions, labels)
    ax.set_yscale("log")
    ax.set_ylabel("explicit Euler critical step")
    ax.legend(fontsize=8)


def _heatmap(ax, summary: pd.DataFrame) -> None:
    for case, part in summary.groupby("case", sort=False):
        ax.scatter(part["length_scale"], part["E"], s=80 + 40 * np.log10(np.maximum(part["max_displacement_diff"], 1e-16) / 1e-16),
                   alpha=0.5, label=f"{case} (size ∝ log max difference)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("length scale ℓ")
    ax.set_ylabel("Young's modulus E")
    ax.legend(fontsize=7)


# ------------------------------------------------------------------ report


#: Columns shown with all their digits (markdown_table's 3 significant digits turn ν = 0.4999 into 0.5).
EXACT_COLUMNS = ("nu", "parameter", "E", "length_scale")


def display(table: pd.DataFrame) -> pd.DataFrame:
    """The table for reading: parameters written in full (%g), not rounded."""
    shown = table.copy()
    for column in EXACT_COLUMNS:
        if column in shown and pd.api.types.is_float_dtype(shown[column]):
            shown[column] = shown[column].map(lambda v: f"{v:g}")
    return shown


TITLE = "femcheck stress report"


def verdict(results: list[StudyResult]) -> Verdict:
    """PASS unless a finding failed, with the counts of each status."""
    counts = {s: sum(status == s for r in results for status, _ in r.findings) for s in STATUSES}
    return Verdict(f"{'FAIL' if counts['fail'] else 'PASS'}: {counts['ok']} ok, {counts['warn']} "
                   f"warnings, {counts['fail']} failures", failed=bool(counts["fail"]))


def report_sections(results: list[StudyResult], command: str) -> list[Section]:
    """The page: the verdict and command, then per study its findings, tables and plots."""
    sections = [Section("", [verdict(results), Command(command)])]
    for result in results:
        sections.append(Section(result.title, [Emphasis(f"{result.name}, {result.seconds:.1f} s"),
                                               Findings(result.findings)]))
        sections += [Section(name, [display(table)], level=3)
                     for name, table in result.tables.items()]
        sections.append(Section("", [result.plots]))
    return sections


def write_report(results: list[StudyResult], folder: Path, command: str) -> Path:
    """index.md, index.html, one CSV per table and results.json; returns index.md's path."""
    folder.mkdir(parents=True, exist_ok=True)
    record = {}
    for result in results:
        for name, table in result.tables.items():
            table.to_csv(folder / f"{name}.csv", index=False)
        record[result.name] = {"title": result.title, "seconds": result.seconds,
                               "findings": [{"status": s, "text": t} for s, t in result.findings],
                               "tables": {n: t.to_dict(orient="records") for n, t in result.tables.items()}}
    (folder / "results.json").write_text(json.dumps(jsonable(record), indent=1))
    return write_page(folder, TITLE, report_sections(results, command), digits=4)


# ------------------------------------------------------------------ command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--studies", help=f"comma-separated studies (default: all): {', '.join(STUDIES)}")
    parser.add_argument("--size", choices=tuple(SIZES), default="default",
                        help="problem sizes: 'tiny' runs in seconds (for tests), 'default' in about a minute")
    parser.add_argument("--report-dir", type=Path, help="report folder (default: reports/stress-<timestamp>)")
    parser.add_argument("--quiet", action="store_true", help="print only the verdict, not the tables")


def run(args: argparse.Namespace) -> int:
    """``femcheck stress``: run the studies, print their findings, write the report."""
    names = split_list(args.studies, "--studies") or list(STUDIES)
    unknown = [name for name in names if name not in STUDIES]
    if unknown:
        raise UsageError(f"unknown stud(y/ies) {', '.join(unknown)}; valid: {', '.join(STUDIES)}")
    folder = args.report_dir or Path("reports") / f"stress-{time.strftime('%Y%m%d-%H%M%S')}"
    command = "femcheck stress " + " ".join(
        ([f"--studies {args.studies}"] if args.studies else []) + [f"--size {args.size}"])
    results = []
    for name in names:
        started = time.perf_counter()
        result = STUDIES[name](dict(SIZES[args.size][name]), folder)
        result.seconds = time.perf_counter() - started
        results.append(result)
        if not args.quiet:
            print(f"\n== {result.title} ({result.seconds:.1f} s)")
            for status, text in result.findings:
                print(f"  {status.upper():4s} {text}")
            for table_name, table in result.tables.items():
                print(f"\n{table_name}:\n{markdown_table(display(table))}")
    index = write_report(results, folder, command)
    failed = [r.name for r in results if r.failed]
    print(f"\nfemcheck stress: {'FAIL (' + ', '.join(failed) + ')' if failed else 'PASS'}; "
          f"report: {index.parent / 'index.html'}")
    return EXIT_FAIL if failed else EXIT_PASS
