"""One skip reason (adapters.skips.skip_reason) for the runner, the benchmark and the worker.

An adapter is skipped when its framework is missing or it lacks a capability; the reason
is never empty, since an empty reason once read as "not skipped" in the benchmark.
"""

from __future__ import annotations

from femcheck import cases
from femcheck.adapters.reference_adapter import ReferenceAdapter
from femcheck.adapters.skips import skip_reason
from femcheck.adapters.worker import run_job
from femcheck.runner import problem_spec
from femcheck.work_precision.measurement import _skip_reason


class SilentlyUnavailable(ReferenceAdapter):
    """Says it is not available and gives no reason (a user's adapter may)."""

    name = "silent"

    def available(self) -> tuple[bool, str]:
        return False, ""


class Unavailable(ReferenceAdapter):
    name = "absent"

    def available(self) -> tuple[bool, str]:
        return False, "framework absent is not installed"


class Incapable(ReferenceAdapter):
    name = "incapable"
    capabilities = frozenset()


def test_a_capable_available_adapter_is_not_skipped():
    assert skip_reason(ReferenceAdapter(), cases.build("square", 0)) is None


def test_unavailable_and_incapable_adapters_say_why():
    problem = cases.build("square", 0)
    assert skip_reason(Unavailable(), problem) == "framework absent is not installed"
    reason = skip_reason(Incapable(), problem)
    assert reason is not None and reason.startswith("incapable lacks ")
    # availability is asked first: a missing framework has no capabilities worth listing
    class UnavailableAndIncapable(Unavailable):
        capabilities = frozenset()
    assert skip_reason(UnavailableAndIncapable(), problem) == "framework absent is not installed"


def test_an_unavailable_adapter_without_a_reason_is_still_skipped():
    reason = skip_reason(SilentlyUnavailable(), cases.build("square", 0))
    assert reason and "silent is not available" in reason


def test_the_benchmark_skips_an_adapter_that_gives_no_reason():
    # it used to return the empty reason, which the benchmark reads as "run it"
    reason = _skip_reason(lambda name: SilentlyUnavailable(), "silent", "direct",
                          cases.build("square", 0))
    assert reason and "silent is not available" in reason


def test_the_worker_skips_with_the_same_reason():
    job = {"adapter": f"{__name__}:Incapable", "spec": problem_spec("square", 0, {})}
    solution = run_job(job)
    assert solution.status == "skipped"
    assert solution.reason == skip_reason(Incapable(), cases.build("square", 0))
    assert (solution.case, solution.level) == ("square", 0)
