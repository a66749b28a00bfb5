"""Why an adapter is skipped for a Problem: the one answer the runner, the benchmark and the
isolated worker all give.

An adapter is skipped, not failed, when its framework is not available here or when it
lacks a capability the Problem needs. Either question may run user code: a DescribedAdapter
(adapters.isolation) answers available() from its describing child and raises
AdapterCallFailed when that child failed or timed out, which passes through to the caller.
"""

from __future__ import annotations

from femcheck.contracts.problem import Problem

from .base import Adapter


def skip_reason(adapter: Adapter, problem: Problem) -> str | None:
    """None when ``adapter`` can solve ``problem`` here, else why not (never empty).

    Availability is asked first: an adapter whose framework is missing has no capabilities
    worth listing.
    """
    available, why = adapter.available()
    if not available:
        return why or f"{adapter.name} is not available here (no reason given)"
    capable, why = adapter.can_solve(problem)
    if not capable:
        return why or f"{adapter.name} cannot solve {problem.name} (no reason given)"
    return None


__all__ = ["skip_reason"]
