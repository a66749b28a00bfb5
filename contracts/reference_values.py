"""Published reference values: what a benchmark's literature says a quantity should be.

A ``ReferenceValue`` is part of the Problem (so the cache key covers it) and is judged by
the harness as a "published" check, kept apart from the non-regression baselines: a
baseline says "as before", a reference value says "as the literature says", so a case can
fail for being inaccurate, not only for codes disagreeing. An ``ExpectedOrder`` is what
the theory says an error's convergence order is, checked like the built-in cases' orders
(an "analytic" check over the levels).
"""

from __future__ import annotations

from dataclasses import dataclass

# where a reference value is checked: a level (int), the finest level run, or the
# Richardson-extrapolated value of the levels run (three at least)
AT_FINEST, AT_EXTRAPOLATED = "finest", "extrapolated"


@dataclass(frozen=True)
class ReferenceValue:
    """quantity: a result column ("strain_energy", "probe:<name>"); passes iff
    |obtained − expected| ≤ atol + rtol·|expected|; source: where ``expected`` is
    published; at: a level, "finest" or "extrapolated"."""

    quantity: str
    expected: float
    atol: float
    rtol: float
    source: str
    at: int | str = AT_FINEST

    def __post_init__(self) -> None:
        if not (self.atol >= 0 and self.rtol >= 0 and self.atol + self.rtol > 0):
            raise ValueError(f"reference value of {self.quantity}: atol = {self.atol}, rtol = "
                             f"{self.rtol}; both must be ≥ 0 and one > 0")
        if not (isinstance(self.at, int) or self.at in (AT_FINEST, AT_EXTRAPOLATED)):
            raise ValueError(f"reference value of {self.quantity}: at = {self.at!r}; expected "
                             f"a level, {AT_FINEST!r} or {AT_EXTRAPOLATED!r}")


#: the rate band of an expected order when the case states none: ±0.1 separates order 2
#: from 1.5 and 1 from 0.5 (the built-in cases' band, cases/case_checks.py)
DEFAULT_ORDER_BAND = 0.1


@dataclass(frozen=True)
class ExpectedOrder:
    """An observed convergence order a case expects over its levels: ``quantity`` a row
    column that is an error ("l2_error", "h1_error", "energy_error", "probe:<name>:error"),
    fitted over the levels in the asymptotic range; passes iff |observed − order| ≤ band;
    ``reason`` says why that order (P1: 2 in L2, 1 in H1 and energy)."""

    quantity: str
    order: float
    band: float = DEFAULT_ORDER_BAND
    reason: str = ""

    def __post_init__(self) -> None:
        if not (self.order > 0 and self.band > 0):
            raise ValueError(f"expected order of {self.quantity}: order = {self.order}, band "
                             f"= {self.band}; both must be > 0")
