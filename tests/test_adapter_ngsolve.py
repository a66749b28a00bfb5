"""The NGSolve adapter against the oracle: hand-built Problems, every case, patch tests,
node order, iterative solver, isolated path (see tests/framework_contract.py)."""

from __future__ import annotations

import pytest
from framework_contract import FrameworkContract
from hyperelastic_contract import HyperelasticContract
from test_adapters_crosscheck import problem_named, skip_unless_available

skip_unless_available("ngsolve")

from femcheck.adapters import ngsolve_adapter  # noqa: E402 (after the skip: nothing to test without NGSolve)


class TestNgsolve(FrameworkContract):
    adapter, module = "ngsolve", "ngsolve"
    mesh_builder = "femcheck.adapters.ngsolve_adapter:netgen_mesh"


def test_dirichlet_regions_must_match_the_problem():
    """Negative test: a space whose Dirichlet regions miss a component is rejected."""
    import numpy as np

    problem = problem_named("plate-strain")
    regions = ngsolve_adapter.region_names(problem)
    mesh = ngsolve_adapter.netgen_mesh(problem, regions)
    space = ngsolve_adapter.vector_space(problem, mesh, regions)
    dofs = np.flatnonzero(~np.array(list(space.FreeDofs()), dtype=bool))
    with pytest.raises(ValueError, match="Dirichlet dofs differ from the Problem's, first at dof"):
        ngsolve_adapter.check_free_dofs(space, dofs[1:])


class TestNgsolveHyperelastic(HyperelasticContract):
    """Newton on NGSolve's symbolic energy (adapters/ngsolve_nonlinear.py)."""

    adapter = "ngsolve"
