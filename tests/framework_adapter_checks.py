"""The tests every added framework adapter (mfem, getfem, kratos) is held to.

Each test_adapter_<framework>.py subclasses ``FrameworkContract`` with its adapter's name
(pytest collects the subclass' inherited tests). The tolerances are those of
test_adapters_crosscheck: identical P1 discretisation and a direct solve leave only
round-off (1e-10, or ε·κ where the system is worse conditioned).
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from test_adapters_crosscheck import (
    check_direct,
    check_iterative,
    check_patch_exact,
    check_renumbered,
    problem_keys,
)

from contracts.problem import Problem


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
