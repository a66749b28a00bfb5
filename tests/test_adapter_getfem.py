"""GetFEM adapter against the oracle: every hand-built Problem and registered case, direct
(MUMPS) to round-off and CG + ILDLᵀ within its rtol bound, the patch tests exact, node and
dof order checked; and the Debian SuperLU crash that keeps SuperLU out of its solvers."""

from __future__ import annotations

import subprocess
import sys

import pytest
from framework_contract import FrameworkContract, moved_node
from hyperelastic_contract import HyperelasticContract
from test_adapters_crosscheck import problem_named, skip_unless_available

from femcheck.adapters import get_adapter

ADAPTER = "getfem"
skip_unless_available(ADAPTER)


class TestGetfemContract(FrameworkContract):
    adapter, module = ADAPTER, "getfem"


@pytest.mark.parametrize("key", ["plate-strain", "box"])
def test_node_order_mismatch_is_an_error_naming_the_node(key):
    import getfem as gf

    from femcheck.adapters.getfem_adapter import dof_map

    problem = problem_named(key)
    mesh = gf.Mesh("ptND", problem.mesh.points.T, problem.mesh.cells.T)
    space = gf.MeshFem(mesh, problem.dim)
    space.set_classical_fem(1)
    assert dof_map(mesh, space, problem).shape == (problem.mesh.n_nodes, problem.dim)
    with pytest.raises(ValueError, match=r"getfem: node 5 is at .* expected"):
        dof_map(mesh, space, moved_node(problem, 5))


def test_facets_not_in_the_mesh_are_an_error_naming_the_group():
    """Negative: a boundary group whose facet is no mesh facet is refused, by group name."""
    from dataclasses import replace

    import numpy as np

    problem = problem_named("plate-strain")
    boundaries = {**problem.mesh.boundaries, "right": np.array([[0, 27]])}
    broken = replace(problem, mesh=replace(problem.mesh, boundaries=boundaries))
    with pytest.raises(ValueError, match="boundary group 'right'"):
        get_adapter(ADAPTER).solve(broken, {"solver": "direct"})


def test_superlu_is_not_offered():
    with pytest.raises(ValueError, match="unknown solver 'superlu'"):
        get_adapter(ADAPTER).choose_solver({"solver": "superlu"}, 10, 2)


SUPERLU_5X5 = """
import getfem as gf, numpy as np
gf.util('trace level', 0)
K = gf.Spmat('empty', 5, 5)
for i in range(5):
    K[i, i] = 2.5
    if i: K[i, i - 1] = K[i - 1, i] = -1.0
print(np.asarray(gf.linsolve('superlu', K, np.ones(5))[0]).ravel())
"""


def test_debian_getfem_superlu_still_crashes():
    """The finding that keeps SuperLU out: GetFEM 5.4.2 (Debian 12) dies with SIGSEGV in
    libsuperlu5's dgssvx on a 5 × 5 tridiagonal matrix. When this test fails, the Debian
    build is fixed: offer "superlu" again (and test it against the oracle)."""
    child = subprocess.run([sys.executable, "-c", SUPERLU_5X5],
                           capture_output=True, text=True, timeout=120)
    assert child.returncode == -11, (child.returncode, child.stdout, child.stderr)


def test_iterative_solver_reports_failure_when_it_cannot_converge():
    """Negative: CG capped at 2 iterations must say it failed, not return a wrong answer."""
    solution = get_adapter(ADAPTER).solve(problem_named("box"),
                                          {"solver": "iterative", "maxiter": 2})
    assert solution.status == "failed" and not solution.solver.converged
    assert solution.solver.iterations == 2


def test_framework_versions_name_the_debian_packages():
    """The cache key holds GetFEM's Debian versions (no pip metadata exists for it)."""
    versions = get_adapter(ADAPTER).framework_versions()
    assert versions["python3-getfem"].startswith("5.4")
    assert versions["libmumps-seq-5.5"] != "not installed"


class TestGetfemHyperelastic(HyperelasticContract):
    """Newton on GetFEM's own finite-strain potentials (adapters/getfem_nonlinear.py)."""

    adapter = "getfem"


def test_getfems_default_compressible_neo_hookean_is_not_ours(monkeypatch):
    """Negative test: GetFEM's default Compressible_Neo_Hookean potential, c₁(I₁ J^(−2/3) − 3)
    + (d₁/2)(J − 1)², put in place of the Bonet one (our [λ; μ] read as its [c₁; d₁], as a
    user taking it for "the" compressible Neo-Hookean would) is caught at one cell."""
    from hyperelastic_contract import deformation_3d, one_cell_at

    from femcheck.adapters import getfem_nonlinear

    problem = one_cell_at(deformation_3d(), "neo_hookean")
    ours = get_adapter("reference").solve(problem, {}).strain_energy
    monkeypatch.setitem(getfem_nonlinear.POTENTIALS, "neo_hookean",
                        "Compressible_Neo_Hookean_potential")
    default = get_adapter("getfem").solve(problem, {})
    assert default.status == "ok", default.reason
    assert abs(default.strain_energy - ours) > 0.1 * ours, (default.strain_energy, ours)
