"""The names of what a run measures, shared by every table, plot and report.

NORMS: the error norms of a displacement against the exact solution, in the order
``reference.errors.error_norms`` reports them (columns ``<norm>_error``,
``<norm>_relative_error``). PHASES: the timed phases of one solve, in the order they run
(columns ``time_<phase>``).
"""

from __future__ import annotations

NORMS = ("l2", "h1", "energy")
PHASES = ("mesh", "assembly", "solve", "postprocess")

__all__ = ["NORMS", "PHASES"]
