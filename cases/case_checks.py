"""What each built-in case asks femcheck to check, per quantity, and why.

Every case gets the common checks (``COMMON_CHECKS``: agreement with the oracle, global
equilibrium, and the stored non-regression baselines of its energies and probes); a case
adds its own (``CASE_CHECKS``): exactness for patch tests, convergence orders for cases
with a smooth exact solution. A quantity names a column of the result rows (one per
case × level × adapter) or, with the prefix ``order:``, an observed convergence order of
that column over the levels. ``expected`` is a number or the name of the row column that
holds the expected value.
"""

from __future__ import annotations

from dataclasses import dataclass

from femcheck.contracts.checks import Source


@dataclass(frozen=True)
class CaseCheck:
    """One declared check: a quantity, its expected value, tolerance and source."""

    quantity: str
    expected: float
    source: Source
    atol: float
    rtol: float
    reason: str
    finest: int | None = None  # for "order:" checks: fit the finest N levels only
    oracle_too: bool = True  # False: not applied to the oracle's own rows

    @property
    def is_order(self) -> bool:
        return self.quantity.startswith("order:")


def _patch_exact(dim: int) -> CaseCheck:
    return CaseCheck(
        "l2_relative_error", 0.0, "analytic", atol=1e-10, rtol=0.0,
        reason=f"P1 contains every linear field: the {dim}D patch test is exact up to round-off",
    )


def _orders() -> list[CaseCheck]:
    """L2, H1 and energy orders, each fitted over the levels in the asymptotic range."""
    band = ("rate band ±0.1: separates order 2 from 1.5 and 1 from 0.5; fitted over the "
            "levels in the asymptotic range")
    return [
        CaseCheck("order:l2_error", 2.0, "analytic", 0.1, 0.0, f"P1: O(h²) in L2; {band}"),
        CaseCheck("order:h1_error", 1.0, "analytic", 0.1, 0.0,
                  f"P1: O(h) in the H1 seminorm; {band}"),
        CaseCheck("order:energy_error", 1.0, "analytic", 0.1, 0.0,
                  f"P1: O(h) in the energy norm; {band}"),
    ]


# Agreement with the oracle is checked on every non-oracle row; the tolerance depends on
# the solver (see femcheck.verdict.oracle_tolerance).
COMMON_CHECKS = (
    CaseCheck("equilibrium", 0.0, "analytic", atol=1e-10, rtol=0.0,
              reason="Σ reactions + Σ applied loads = 0 holds to round-off after a direct solve"),
)

CASE_CHECKS: dict[str, list[CaseCheck]] = {
    "patch2d": [_patch_exact(2)],
    "patch3d": [_patch_exact(3)],
    "tetrahedron": [
        CaseCheck("l2_relative_error", 0.0, "analytic", atol=1e-10, rtol=0.0,
                  reason="the rollers-and-pressure tetrahedron has a linear exact field: "
                         "exact up to round-off"),
    ],
    # Orders are fitted over the levels whose rates settled (femcheck.convergence
    # .asymptotic_order), not a fixed count: measured oracle L2 rates, coarse to fine, are
    # 1.67, 1.89, 1.97, 1.99 (manufactured2d, levels 2-4 fitted), 1.16, 1.75, 1.93
    # (manufactured3d: the finest pair only) and 1.39, 1.79, 1.94, 1.98 (cantilever: 2-4).
    "manufactured2d": _orders(),
    "manufactured3d": _orders(),
    "cantilever": [
        CaseCheck("order:l2_error", 2.0, "analytic", 0.1, 0.0,
                  "P1: O(h²) in L2; rate band ±0.1; fitted over the levels in the asymptotic "
                  "range"),
        CaseCheck("order:probe:tip_uy:error", 2.0, "analytic", 0.1, 0.0,
                  "the tip deflection (a nodal value) converges at the L2 order 2 to "
                  "PL³/(3EI) + (4+5ν)PD²L/(24EI); rate band ±0.1; fitted over the levels in "
                  "the asymptotic range"),
    ],
}

# Quantities stored as non-regression baselines for every case, level and adapter.
BASELINE_QUANTITIES = ("strain_energy",)  # plus every probe of the case
