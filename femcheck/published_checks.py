"""Published checks: each case's reference values (``Problem.published``) against its rows.

A reference value is checked for every adapter that solved the case, at a stated level
(an integer), at the finest level run, or against the Richardson-extrapolated value of the
GCI study of the levels run (``femcheck.convergence.grid_convergence``). Each becomes one
record with source "published", beside the baselines and never mixed with them: a baseline
says "as before", a published value "as the literature says".
"""

from __future__ import annotations

import pandas as pd

from femcheck.check_records import CheckRecord
from femcheck.contracts.checks import Check, evaluate
from femcheck.contracts.reference_values import AT_EXTRAPOLATED, AT_FINEST, ReferenceValue

#: a published check's name: <case>/<adapter>/published:<quantity>@L<level> or @extrapolated
NAME_MARK = "/published:"


def published_quantity(name: str) -> str:
    """The quantity of a published check, from its name (a check that failed before any
    comparison carries "published" as its quantity)."""
    return name.split(NAME_MARK, 1)[1].rsplit("@", 1)[0]


def published_checks(runs, rows: list[dict], convergence: list[dict]) -> list[CheckRecord]:
    """One record per (case, adapter, reference value) of the run; ``rows`` are the result
    rows as flat dicts (``ResultRow.as_flat_dict``), ``convergence`` the studies."""
    published: dict[str, tuple[ReferenceValue, ...]] = {}
    for run in runs:
        if run.problem is not None and run.problem.published:
            published.setdefault(run.case, run.problem.published)
    frame = pd.DataFrame(rows)
    if frame.empty or not published:
        return []
    records = []
    ok = frame[frame["status"] == "ok"]
    for (case, adapter), group in ok.groupby(["case", "adapter"], sort=False):
        for reference in published.get(case, ()):
            records.append(_record(reference, case, adapter, group, convergence))
    return records


def _record(reference: ReferenceValue, case: str, adapter: str, group: pd.DataFrame,
            convergence: list[dict]) -> CheckRecord:
    check = Check(reference.quantity, reference.expected, reference.atol, reference.rtol,
                  "published", f"{reference.source} (tolerance as stated in the case)")
    name = f"{case}/{adapter}{NAME_MARK}{reference.quantity}"
    if reference.at == AT_EXTRAPOLATED:
        study = next((c for c in convergence if c["case"] == case and c["adapter"] == adapter
                      and c["quantity"] == reference.quantity and c["study"] == "GCI"), None)
        if study is None:
            levels = sorted(int(level) for level in group["level"])
            return CheckRecord.failed(f"{name}@extrapolated", case, "all", adapter, "published",
                                 check.reason, f"FAILED published {reference.quantity}: no "
                                 f"Richardson extrapolation (needs 3 levels; ran {levels})")
        return CheckRecord.of(evaluate(check, study["extrapolated"]),
                            f"{name}@extrapolated", case, "all", adapter)
    level = int(group["level"].max()) if reference.at == AT_FINEST else int(reference.at)
    row = group[group["level"] == level]
    if row.empty or reference.quantity not in row:
        what = (f"level {level} was not run" if row.empty
                else f"the rows have no {reference.quantity}")
        return CheckRecord.failed(f"{name}@L{level}", case, level, adapter, "published",
                             check.reason, f"FAILED published {reference.quantity}: {what}")
    obtained = row[reference.quantity].iloc[0]
    return CheckRecord.of(evaluate(check, None if pd.isna(obtained) else float(obtained)),
                        f"{name}@L{level}", case, level, adapter)


__all__ = ["published_checks", "published_quantity"]
