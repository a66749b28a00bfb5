"""The tests every added framework adapter (mfem, getfem, kratos) is held to.

Each test_adapter_<framework>.py subclasses ``FrameworkContract`` with its adapter's name
(pytest collects the subclass' inherited tests). The tolerances are those of
test_adapters_crosscheck: identical P1 discretisation and a direct solve leave only
round-off (1e-10, or ε·κ where the system is worse conditioned).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from test_adapters_crosscheck import (
    check_direct,
    check_iterative,
    check_renumbered,
    problem_keys,
    problem_named,
    solve_or_skip,
)

from adapters import get_adapter
from contracts.problem import Problem

#: P1 contains linear fields: a direct solve of the small, well-conditioned patch systems
#: reproduces the exact field to rounding (as test_reference_patch holds the oracle).
PATCH_ROUND_OFF = 1e-12


def skip_unless_available(adapter_name: str) -> None:
    """Skip the calling module, with the import error, when the framework is not here."""
    ok, reason = get_adapter(adapter_name).available()
    if not ok:
        pytest.skip(reason, allow_module_level=True)


def check_patch_exact(adapter_name: str, key: str) -> None:
    """The adapter's displacement equals the patch case's exact linear field at every node."""
    problem = problem_named(key)
    solution = solve_or_skip(adapter_name, problem, {"solver": "direct"})
    exact = problem.exact.displacement(problem.mesh.points)
    error = np.abs(solution.displacement - exact).max() / np.abs(exact).max()
    assert error <= PATCH_ROUND_OFF, (f"{adapter_name} on {key}: {error:.2e} "
                                      f"from the exact linear field")


def moved_node(problem: Problem, node: int) -> Problem:
    """The same Problem with one node's coordinates shifted: a stand-in for a mesh whose
    vertex ``node`` is not the Problem's node ``node``."""
    from dataclasses import replace

    points = problem.mesh.points.copy()
    points[node] += 0.01
    return replace(problem, mesh=replace(problem.mesh, points=points))


def check_import_free(module: str) -> None:
    """Importing ``adapters`` must not import the framework (each adapter imports it lazily)."""
    code = f"import sys, adapters; sys.exit(1 if {module!r} in sys.modules else 0)"
    child = subprocess.run([sys.executable, "-c", code])
    assert child.returncode == 0, f"importing adapters imported {module}"


class FrameworkContract:
    """The oracle comparisons for one adapter: ``adapter`` (its name),
    ``module`` (its framework's)."""

    adapter: str = ""
    module: str = ""
    #: key -> the finding that makes this framework's iterative solve fail there: the test
    #: then asserts it still fails (so a fixed framework shows up, instead of a skip)
    iterative_failures: dict[str, str] = {}

    @pytest.mark.parametrize("key", problem_keys())
    def test_direct_solve_equals_reference(self, key):
        check_direct(self.adapter, key)

    @pytest.mark.parametrize("key", problem_keys())
    def test_iterative_solve_within_rtol_bound(self, key):
        if key in self.iterative_failures:
            with pytest.raises(AssertionError):
                check_iterative(self.adapter, key)
            return
        check_iterative(self.adapter, key)

    @pytest.mark.parametrize("key", ["patch2d@0", "patch3d@0"])
    def test_patch_tests_are_exact(self, key):
        check_patch_exact(self.adapter, key)

    @pytest.mark.parametrize("key", ["plate-prescribed", "box-prescribed"])
    def test_renumbered_nodes_keep_their_displacements(self, key):
        check_renumbered(self.adapter, key)

    def test_importing_adapters_imports_no_framework(self):
        check_import_free(self.module)
