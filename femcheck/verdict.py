"""The verdict: every declared check evaluated on a run's result rows.

Checks come from four places, each labelled with its source:
- oracle: each non-oracle adapter's displacement and strain energy against the oracle's
  on the identical mesh (tolerance by solver kind, ``oracle_tolerance``);
- analytic: the case's own declarations in cases/case_checks.py (patch-test exactness,
  convergence orders, equilibrium);
- baseline: energies and probes against baselines/<case>.json (non-regression);
- run: an adapter that failed or timed out is itself a failed check (a skip is not).
Each check becomes one ``CheckRecord`` (femcheck.check_records) for the reports and JUnit.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from femcheck.check_records import CheckRecord
from femcheck.contracts.checks import Check, Tolerance, compare_to_baseline, evaluate, tolerance
from femcheck.convergence import asymptotic_order, observed_order
from femcheck.oracle import ORACLE
from femcheck.result_rows import ResultRow, group_rows

if TYPE_CHECKING:
    from femcheck.cases.case_checks import CaseCheck


def oracle_tolerance(row: ResultRow, problem=None) -> tuple[float, str]:
    """The allowed relative difference to the oracle, and why.

    Direct solves: 1e-10, raised to ε·κ₁(K_ff) when the observed difference exceeds 1e-10
    and the system is that ill-conditioned (estimated only then: it costs one more LU).
    Iterative solves: the default table's bound for a solve to residual 1e-10. Newton
    solves (nonlinear): the row's ``steps.tolerance`` (femcheck.nonlinear_steps).
    """
    if row.steps is not None:
        return row.steps.tolerance, row.steps.tolerance_reason
    if row.rtol is not None:
        tol = tolerance("displacement_iterative")
        return tol.atol, tol.reason
    tol = tolerance("displacement")
    difference = row.oracle
    observed = (max(difference.max_relative, difference.energy_relative or 0.0)
                if difference is not None else 0.0)
    if problem is not None and observed > tol.atol:
        from femcheck.roundoff import roundoff_tolerance

        return roundoff_tolerance(problem)
    return tol.atol, tol.reason


def _oracle_checks(rows: list[ResultRow], problems: dict) -> list[CheckRecord]:
    records = []
    for row in rows:
        if row.adapter == ORACLE or not row.ok or row.oracle is None:
            continue
        atol, reason = oracle_tolerance(row, problems.get((row.case, row.level)))
        prefix = f"{row.case}/L{row.level}/{row.adapter}"
        differences = {"max_diff_vs_oracle": row.oracle.max_relative,
                       "energy_diff_vs_oracle": row.oracle.energy_relative}
        if row.steps is not None:  # a nonlinear result: every load step too
            differences |= row.steps.checked()
        for quantity, obtained in differences.items():
            check = Check(quantity, 0.0, atol, 0.0, "oracle", reason)
            records.append(CheckRecord.of(evaluate(check, obtained), f"{prefix}/{quantity}",
                                          row.case, row.level, row.adapter))
    return records


def _status_checks(rows: list[ResultRow]) -> list[CheckRecord]:
    records = []
    for row in rows:
        if row.status in ("failed", "timeout"):
            name = f"{row.case}/L{row.level}/{row.adapter}/run"
            message = f"FAILED run of {row.adapter}: {row.status}: {row.reason}"
            records.append(CheckRecord.failed(name, row.case, row.level, row.adapter, "run",
                                              "the adapter must finish", message))
    return records


def _declared_checks(rows: list[ResultRow],
                     orders: dict[str, list[CaseCheck]] | None = None) -> list[CheckRecord]:
    """The common checks, the built-in cases' own (``CASE_CHECKS``) and the orders a Problem
    declares itself (``orders`` by case label: a case file's [orders])."""
    from femcheck.cases.case_checks import CASE_CHECKS, COMMON_CHECKS

    records = []
    for (case, adapter), group in group_rows(rows, "case", "adapter").items():
        declared_checks = (*COMMON_CHECKS, *CASE_CHECKS.get(case, []),
                           *(orders or {}).get(case, []))
        for declared in declared_checks:
            if adapter == ORACLE and not declared.oracle_too:
                continue
            check = Check(declared.quantity, declared.expected, declared.atol, declared.rtol,
                          declared.source, declared.reason)
            if declared.is_order:
                order = _order(group, declared.quantity.removeprefix("order:"), declared.finest)
                if order is None:
                    continue
                obtained, levels_used = order
                check = replace(check, reason=f"{declared.reason}; {levels_used}")
                name = f"{case}/{adapter}/{declared.quantity}"
                records.append(CheckRecord.of(evaluate(check, obtained), name, case, "all",
                                              adapter))
                continue
            for row in group:
                obtained = row.quantity(declared.quantity)
                if obtained is None or np.isnan(obtained):
                    continue
                name = f"{case}/L{row.level}/{adapter}/{declared.quantity}"
                records.append(CheckRecord.of(evaluate(check, obtained), name, case, row.level,
                                              adapter))
    return records


def _problem_orders(runs) -> dict[str, list[CaseCheck]]:
    """Each case's ``Problem.expected_orders`` as order checks (the first level's Problem:
    a case's levels share its description)."""
    from femcheck.cases.case_checks import CaseCheck

    orders: dict[str, list[CaseCheck]] = {}
    for run in runs:
        if run.problem is not None and run.case not in orders:
            orders[run.case] = [
                CaseCheck(f"order:{expected.quantity}", expected.order, "analytic",
                          expected.band, 0.0,
                          f"{expected.reason or 'declared by the case'}; rate band "
                          f"±{expected.band:g}")
                for expected in run.problem.expected_orders]
    return orders


def _order(group: list[ResultRow], quantity: str,
           finest: int | None) -> tuple[float, str] | None:
    """Observed order of a row quantity (or of a probe's error to its exact value) over the
    levels of ``group``, and which levels it was fitted over: the finest ``finest`` when
    declared, else the levels in the asymptotic range (``convergence.asymptotic_order``);
    None when fewer than two (or ``finest``) levels have a positive one."""
    usable = [(row.h, error, row.level) for row in group
              if (error := row.quantity(quantity)) is not None and error > 0]
    if len(usable) < max(2, finest or 2):
        return None
    h = np.array([u[0] for u in usable], dtype=float)
    errors = np.array([u[1] for u in usable], dtype=float)
    if finest is not None:
        return (observed_order(h, errors, finest),
                f"fitted over the finest {finest} levels (declared)")
    fit = asymptotic_order(h, errors, [u[2] for u in usable])
    return fit.order, fit.description


def _baseline_checks(rows: list[ResultRow], root: Path, update: bool,
                     roots: dict[str, tuple[Path, str]] | None = None) -> list[CheckRecord]:
    """Energies and probes against <root>/<case>.json, one check per stored value
    (``roots`` gives a case label its own folder and file name: a case file's baselines
    live beside it). An unreadable baseline file is one failed check naming it.

    Tolerances are relative (1e-8); a probe also gets an absolute floor of 1e-8 × the
    largest nodal displacement of its own solution, so a probe that is zero by symmetry
    is not judged on round-off — and the floor scales with the problem's units.
    """
    from femcheck.cases.case_checks import BASELINE_QUANTITIES

    base = tolerance("baseline")
    records = []
    for (case,), group in group_rows(rows, "case").items():
        folder, name = (roots or {}).get(case, (root, case))
        for row in group:
            # the solver is part of the key: a different solver is a different baseline
            key = f"{row.adapter}:{row.solver}"
            probes = [f"probe:{probe}" for probe in row.probes]
            values = {q: value for q in (*BASELINE_QUANTITIES, *probes)
                      if (value := row.quantity(q)) is not None and np.isfinite(value)}
            floor = base.rtol * float(row.max_displacement or 0.0)
            why = f"{base.reason}; absolute floor 1e-8 × max |u| = {floor:.2g} for a nodal value"
            overrides = {q: Tolerance(floor, base.rtol, why) for q in probes}
            try:
                results = compare_to_baseline(name, {str(row.level): {key: values}}, folder,
                                              update=update, overrides=overrides)
            except (OSError, ValueError) as error:  # corrupt or unwritable baseline file
                records.append(_unreadable_baseline(case, row.level, key, error))
                continue
            for result in results:
                records.append(CheckRecord.of(result, result.check.quantity, case, row.level,
                                              key))
    return records


def _unreadable_baseline(case: str, level: int, adapter: str, error: Exception) -> CheckRecord:
    name = f"{case}/L{level}/{adapter}/baseline"
    return CheckRecord.failed(name, case, level, adapter, "baseline",
                              "a baseline must be readable",
                              f"FAILED baseline: {type(error).__name__}: {error}")


def evaluate_checks(runs, rows: list[ResultRow], baseline_dir: Path, update_baselines: bool,
                    baseline_roots: dict[str, tuple[Path, str]] | None = None,
                    ) -> list[CheckRecord]:
    """All check records of a run (see the module docstring); ``baseline_roots`` maps a case
    label to its own baseline folder and file name (default: ``baseline_dir``, the label)."""
    if not rows:
        return []
    return [
        *_status_checks(rows),
        *_oracle_checks(rows, {(run.case, run.level): run.problem for run in runs}),
        *_declared_checks(rows, _problem_orders(runs)),
        *_baseline_checks(rows, Path(baseline_dir), update_baselines, baseline_roots),
    ]


__all__ = ["evaluate_checks", "oracle_tolerance"]
