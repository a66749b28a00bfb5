"""Check records: one typed record per evaluated check, as the reports and the JUnit file read it.

A record is a ``contracts.checks.CheckResult`` labelled with its name, case, level and
adapter (``CheckRecord.of``); a check that could not be evaluated at all (a failed run, an
unreadable baseline) is a failed record with no numbers (``CheckRecord.failed``).
``counts_as_failure`` says which records fail a run; ``as_flat_dict`` is the record as
checks.json holds it. The runner's ``RunResult.failures`` and the verdict both import it
from here, which keeps the runner from importing the verdict.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal

from femcheck.contracts.checks import CheckResult, CheckStatus, Source

#: the source of a record that failed before any comparison: the run itself
RecordSource = Source | Literal["run"]


@dataclass(frozen=True)
class CheckRecord:
    """One check of a run: what was compared, to what, within which tolerance, and why.

    ``level`` is "all" for a check over every level (an observed order); ``source`` is
    "run" or "baseline" also for a check that failed before any number was compared.
    """

    name: str
    case: str
    level: int | str
    adapter: str
    quantity: str
    source: RecordSource
    expected: float | None
    obtained: float | None
    difference: float | None
    tolerance: float | None
    atol: float | None
    rtol: float | None
    passed: bool
    status: CheckStatus
    reason: str
    message: str

    @classmethod
    def of(cls, result: CheckResult, name: str, case: str, level: int | str,
           adapter: str) -> CheckRecord:
        """The record of an evaluated check."""
        check = result.check
        return cls(name, case, level, adapter, check.quantity, check.source, check.expected,
                   result.obtained, result.difference, result.tolerance, check.atol, check.rtol,
                   result.passed, result.status, check.reason, result.message)

    @classmethod
    def failed(cls, name: str, case: str, level: int | str, adapter: str, quantity: str,
               reason: str, message: str) -> CheckRecord:
        """The record of a check that failed before any number could be compared.

        ``quantity`` is also its source ("run", "baseline"); ``reason`` says what was required.
        """
        return cls(name, case, level, adapter, quantity, quantity, None, None, None, None,
                   None, None, False, "failed", reason, message)

    @property
    def counts_as_failure(self) -> bool:
        """A missing baseline is reported but does not fail the run; everything else not
        passed does (an updated baseline passes by definition)."""
        return not self.passed and self.status != "missing"

    def as_flat_dict(self) -> dict:
        """The record as checks.json holds it (keys in ``FIELDS`` order)."""
        return asdict(self)


#: the keys of every record, in the order the reports show them
FIELDS = tuple(CheckRecord.__dataclass_fields__)


__all__ = ["FIELDS", "CheckRecord"]
