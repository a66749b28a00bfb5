"""Faults during a run: MPI ranks without cells, report folders that cannot be written,
a baseline folder that is a file, interrupts, hanging adapter calls and adapters that
fail to import. Each is a result, a recorded failure or a usage error; never a hang, a
traceback, a lost report or a leftover process."""

from __future__ import annotations

import pytest

from adapters import get_adapter, run_isolated
from femcheck.problem import build_problem

ROUND_OFF = 1e-10  # same mesh, same forms, direct solves: only round-off differs


@pytest.mark.fenicsx
@pytest.mark.mpi
@pytest.mark.parametrize("case", ["tetrahedron", "square"])
def test_fenicsx_on_two_ranks_works_when_a_rank_holds_no_cells(case):
    # One tetrahedron cannot be split over two ranks: rank 1 holds no cells and no facets
    # (it used to die in locate_facets: "cannot reshape array of size 0").
    spec = {"factory": "cases:build", "args": [case, 0], "kwargs": {}}
    serial = get_adapter("fenicsx").solve(build_problem(spec), {"solver": "direct"})
    parallel = run_isolated("fenicsx", spec, {"solver": "direct"}, timeout=180, n_ranks=2)
    assert parallel.status == "ok", parallel.reason
    assert parallel.n_ranks == 2
    scale = abs(serial.displacement).max()
    assert abs(parallel.displacement - serial.displacement).max() <= ROUND_OFF * scale
    assert abs(parallel.strain_energy - serial.strain_energy) <= ROUND_OFF * abs(serial.strain_energy)


def test_locate_facets_on_a_rank_without_facets_finds_none():
    import numpy as np

    from adapters.mesh_maps import locate_facets

    wanted = np.array([[0, 1, 2]])
    found = locate_facets(np.zeros((0, 3), dtype=np.int64), wanted, 4, "loaded", require_all=False)
    assert found.shape == (0,)
    with pytest.raises(ValueError, match="boundary group 'loaded': facet with nodes \\[0, 1, 2\\]"):
        locate_facets(np.zeros((0, 3), dtype=np.int64), wanted, 4, "loaded", require_all=True)
