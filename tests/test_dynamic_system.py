"""The one dynamic-system record (contracts.dynamic_system) and the matrix capability on the
Adapter: every assembler returns the same record, checks damping the same way, and an
adapter that cannot assemble says so by name."""

from __future__ import annotations

import numpy as np
import pytest

from femcheck import cases
from femcheck.adapters.base import Adapter, shift_invert_frequencies
from femcheck.adapters.matrices import assemble_matrices, assembles_matrices, matrix_adapter
from femcheck.contracts.dynamic_system import DynamicSystem, damping_constants
from femcheck.reference.dynamics import dynamic_system
from femcheck.reference.modes import natural_frequencies


class StaticOnly(Adapter):
    """An adapter that solves statics and nothing else (the default capabilities)."""

    name = "static_only"

    def available(self):
        return True, ""

    def solve(self, problem, options):
        raise AssertionError("not called")


@pytest.fixture(scope="module")
def block():
    return cases.build("report5_block", 0)


def test_the_oracle_and_the_adapters_return_one_record(block):
    oracle = dynamic_system(block)
    skfem = assemble_matrices("skfem", block)
    assert type(oracle) is type(skfem) is DynamicSystem
    assert (oracle.framework, skfem.framework) == ("reference", "skfem")
    assert oracle.n_nodes == block.mesh.n_nodes and skfem.n_dofs == block.n_dofs
    assert np.array_equal(oracle.constrained, skfem.constrained)


def test_with_mass_switches_what_the_integrators_see(block):
    system = assemble_matrices("reference", block)
    lumped = system.with_mass("lumped")
    assert lumped.mass_kind == "lumped" and lumped.M is system.M_lumped
    assert system.with_mass("consistent") is system
    # a system assembled with one mass cannot hand out the other: never a silent substitute
    with pytest.raises(ValueError, match="reference: this system holds a lumped mass only"):
        dynamic_system(block, "lumped").mass("consistent")


def test_damping_is_checked_in_one_place_with_one_message(block):
    for bad in [(-1.0, 0.3), (20.0, 0.5), 20.0, (np.nan, 0.3)]:
        with pytest.raises(ValueError) as expected:
            damping_constants(bad)
        for assemble in (lambda: dynamic_system(block, damping=bad),
                         lambda: assemble_matrices("skfem", block, bad),
                         lambda: assemble_matrices("reference", block, bad)):
            with pytest.raises(ValueError) as raised:
                assemble()
            assert str(raised.value) == str(expected.value)
    assert damping_constants(None) is None
    assert damping_constants([20, 0.35]) == (20.0, 0.35)


def test_an_adapter_without_matrices_says_so():
    adapter = StaticOnly()
    assert not assembles_matrices(adapter)
    with pytest.raises(NotImplementedError, match="'static_only' does not assemble"):
        adapter.assemble_matrices(cases.build("square", 0))
    with pytest.raises(NotImplementedError, match="'static_only'"):
        adapter.natural_frequencies(cases.build("square", 0))


def test_frequencies_are_each_adapters_own():
    """The oracle answers with reference.modes, scikit-fem with eigsh on its own matrices:
    two routes to one eigenproblem, equal within its round-off (``frequency_tolerance``;
    ARPACK's random start vector makes even one route differ by that much between calls)."""
    from femcheck.dynamics_crosscheck.frequency_tolerance import frequency_tolerance

    problem = cases.build("slender_cantilever", 0)
    tolerance = frequency_tolerance(problem, 3)
    oracle = matrix_adapter("reference").natural_frequencies(problem, 3)
    assert np.all(np.abs(oracle / natural_frequencies(problem, 3).omega - 1) <= tolerance)
    skfem = matrix_adapter("skfem").natural_frequencies(problem, 3)
    assert np.all(np.abs(skfem / oracle - 1) <= tolerance)
    # and a wrong mass is not within it: ρ 1 % high lowers every ω by 0.5 %
    heavy = assemble_matrices("skfem", problem)
    heavy = DynamicSystem(heavy.dim, heavy.K, 1.01 * heavy.M, None, heavy.f, heavy.constrained,
                          heavy.prescribed)
    assert np.all(np.abs(shift_invert_frequencies(heavy, 3) / oracle - 1) > 100 * tolerance)
