"""The adapter contract: registry, capabilities, lazy imports, facet matching, serialisation."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from adapter_problems import box, plate

from femcheck.adapters import ADAPTERS, get_adapter
from femcheck.adapters.lame import lame_parameters
from femcheck.adapters.mesh_maps import locate_facets
from femcheck.contracts.problem import Material
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.contracts.solution import Solution, SolverInfo, load_solution, save_solution

REPO = Path(__file__).resolve().parents[1]


def test_registry_names_and_unknown_name_lists_valid_ones():
    # a superset: the optional frameworks' adapters are registered after these
    assert {"reference", "skfem", "fenicsx", "ngsolve", "felupe", "nutils",
            "mfem", "getfem", "kratos"} <= set(ADAPTERS)
    with pytest.raises(KeyError, match="valid: reference, skfem, fenicsx, "):
        get_adapter("abaqus")


def test_importing_adapters_imports_no_framework():
    frameworks = ("dolfinx", "skfem", "petsc4py", "reference", "ngsolve", "netgen", "felupe",
                  "nutils")
    code = f"import sys, adapters; print(sorted(m for m in {frameworks!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_can_solve_names_missing_capabilities():
    adapter = get_adapter("skfem")
    ok, reason = adapter.can_solve(plate())
    assert ok and reason == ""
    capabilities = frozenset({"dim2", "plane_stress"})
    limited = type("Limited", (type(adapter),), {"capabilities": capabilities})()
    ok, reason = limited.can_solve(plate())
    assert not ok
    assert reason == "skfem lacks body_force, point_load, traction"


@pytest.mark.parametrize("name", sorted(ADAPTERS))
def test_every_adapter_is_available_here_and_declares_its_solvers(name):
    adapter = get_adapter(name)
    assert adapter.available() == (True, "")
    assert set(adapter.direct_solvers + adapter.iterative_solvers) <= adapter.capabilities
    assert adapter.choose_solver({"solver": "direct"}, 10, 2) == adapter.direct_solvers[0]
    assert adapter.choose_solver({"solver": "iterative"}, 10, 2) == adapter.iterative_solvers[0]
    assert adapter.choose_solver({}, 10**7, 3) == adapter.iterative_solvers[0]
    with pytest.raises(ValueError, match="unknown solver 'gauss'"):
        adapter.choose_solver({"solver": "gauss"}, 10, 2)


def test_plane_stress_lambda_is_nu_E_over_one_minus_nu_squared():
    E, nu = 1000.0, 0.3
    lam_stress, mu = lame_parameters(Material(E, nu, "stress"), 2)
    lam_strain, _ = lame_parameters(Material(E, nu, "strain"), 2)
    assert lam_stress == pytest.approx(nu * E / (1 - nu**2), rel=1e-14)  # exact algebra
    assert lam_strain == pytest.approx(nu * E / ((1 + nu) * (1 - 2 * nu)), rel=1e-14)
    assert mu == pytest.approx(E / (2 * (1 + nu)), rel=1e-14)
    with pytest.raises(ValueError, match="plane='strain' or 'stress'"):
        lame_parameters(Material(E, nu, None), 2)


def test_locate_facets_ignores_orientation_and_names_a_foreign_facet():
    candidates = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    assert locate_facets(candidates, np.array([[2, 1], [0, 3]]), 4, "g").tolist() == [1, 3]
    with pytest.raises(ValueError, match=r"boundary group 'g': facet with nodes \[0, 2\]"):
        locate_facets(candidates, np.array([[0, 2]]), 4, "g")
    assert locate_facets(candidates, np.array([[0, 2]]), 4, "g", require_all=False).size == 0


def test_rigid_body_modes_have_zero_strain_energy():
    problem = box(2)
    from femcheck.adapters.skfem_adapter import assemble

    system = assemble(problem)
    modes = np.zeros((problem.n_dofs, 6))
    modes[system.dof_of_node.ravel()] = rigid_body_modes(problem.mesh.points)
    energy = np.einsum("ij,ij->j", modes, system.K @ modes)
    scale = np.abs(system.K).max() * np.abs(modes).max() ** 2
    assert np.all(np.abs(energy) <= 1e-12 * scale)  # exact zero up to round-off


def test_solution_round_trips_through_a_file(tmp_path):
    solution = Solution(adapter="a", case="c", level=2, displacement=np.arange(6.0).reshape(3, 2),
                        strain_energy=1.5, solver=SolverInfo("cg", 3, 1e-11, True, 1e-10),
                        timings={"solve": 0.1}, versions={"x": "1"}, extra={"k": [1, 2]})
    save_solution(tmp_path / "s.npz", solution)
    back = load_solution(tmp_path / "s.npz")
    assert back.summary() == solution.summary()
    assert np.array_equal(back.displacement, solution.displacement) and back.reactions is None


@pytest.mark.fenicsx
def test_fenicsx_jit_cache_is_inside_the_repository():
    from femcheck.adapters.fenicsx import compat

    get_adapter("fenicsx").solve(plate(), {"solver": "direct"})
    assert compat.JIT_CACHE_DIR == REPO / ".cache" / "fenicsx"
    assert any(compat.JIT_CACHE_DIR.glob("libffcx_forms_*.so"))


@pytest.mark.parametrize("dim, n_dofs", [(2, 150_000), (2, 200_000), (2, 200_001),
                                         (3, 25_000), (3, 30_000), (3, 30_001)])
def test_auto_picks_the_same_kind_of_solver_in_every_adapter_and_the_oracle(dim, n_dofs):
    # one threshold (contracts.solver_choice): the oracle used to go iterative from 100k
    # (2D) / 20k (3D) dofs while the adapters stayed direct up to 200k / 30k
    from femcheck.reference.solve import _choose_solver

    direct = n_dofs <= {2: 200_000, 3: 30_000}[dim]
    oracle = _choose_solver("auto", "elimination", n_dofs, dim)
    assert oracle == ("superlu" if direct else "cg+pyamg-sa")
    for name in sorted(ADAPTERS):
        adapter = get_adapter(name)
        kinds = adapter.direct_solvers if direct else adapter.iterative_solvers
        assert adapter.choose_solver({"solver": "auto"}, n_dofs, dim) == kinds[0]


def test_an_adapter_takes_the_ranks_asked_for_only_if_it_runs_under_mpirun():
    from femcheck.adapters.isolation import AdapterDescription, DescribedAdapter

    assert get_adapter("fenicsx").ranks(2) == 2
    assert get_adapter("reference").ranks(2) == 1 and get_adapter("skfem").ranks(4) == 1
    # a user's adapter: its capabilities are the description's, set on the instance
    described = DescribedAdapter.__new__(DescribedAdapter)
    described.description = AdapterDescription(imported=True, name="mine",
                                                capabilities=frozenset({"dim3", "mpi"}))
    described.capabilities = described.description.capabilities
    assert described.ranks(3) == 3
