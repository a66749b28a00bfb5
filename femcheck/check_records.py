"""Check records: one flat dict per evaluated check, as the reports and the JUnit file read it.

A record is a ``contracts.checks.CheckResult`` labelled with its name, case, level and
adapter; a check that could not be evaluated at all (a failed run, an unreadable baseline)
is a failed record with no numbers. ``counts_as_failure`` says which records fail a run.
The runner's ``RunResult.failures`` and the verdict both import it from here, which keeps
the runner from importing the verdict.
"""

from __future__ import annotations

from contracts.checks import CheckResult

#: the keys of every record, in the order the reports show them
FIELDS = ("name", "case", "level", "adapter", "quantity", "source", "expected", "obtained",
          "difference", "tolerance", "atol", "rtol", "passed", "status", "reason", "message")


def check_record(result: CheckResult, name: str, case: str, level, adapter: str) -> dict:
    """The record of an evaluated check (``level`` is "all" for a check over every level)."""
    return {"name": name, "case": case, "level": level, "adapter": adapter} | result.as_dict()


def failed_record(name: str, case: str, level, adapter: str, quantity: str, reason: str,
                  message: str) -> dict:
    """The record of a check that failed before any number could be compared.

    ``quantity`` is also its source ("run", "baseline"); ``reason`` says what was required.
    """
    return {"name": name, "case": case, "level": level, "adapter": adapter,
            "quantity": quantity, "source": quantity, "expected": None, "obtained": None,
            "difference": None, "tolerance": None, "atol": None, "rtol": None,
            "passed": False, "status": "failed", "reason": reason, "message": message}


def counts_as_failure(record: dict) -> bool:
    """A missing baseline is reported but does not fail the run; everything else not
    passed does (an updated baseline passes by definition)."""
    return not record["passed"] and record["status"] != "missing"


__all__ = ["FIELDS", "check_record", "counts_as_failure", "failed_record"]
