"""The oracle's name: the adapter every other adapter is compared with.

Its own module so that the runner, the verdict and the report can all name it without
importing one another (the runner used to hold it, which made verdict ↔ runner a cycle).
"""

from __future__ import annotations

#: the registered name of the hand-written reference solver (reference/), the oracle
ORACLE = "reference"

__all__ = ["ORACLE"]
