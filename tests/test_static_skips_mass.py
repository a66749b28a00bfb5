"""Skip what a case does not need: a static solve never assembles a mass matrix.

Every Python function called during a static solve through each adapter is recorded
(sys.setprofile); none may be a mass (inertia) assembly. The positive control shows the
probe does see a mass assembly when one is made.
"""

import sys

import pytest

from femcheck import cases
from femcheck.adapters import get_adapter


def called_functions(action) -> set[str]:
    seen: set[str] = set()

    def profiler(frame, event, arg):
        if event == "call":
            seen.add(f"{frame.f_code.co_filename}:{frame.f_code.co_name}")

    sys.setprofile(profiler)
    try:
        action()
    finally:
        sys.setprofile(None)
    return seen


# The global mass (inertia) assemblies: the oracle's, scikit-fem's mass form, the
# frameworks' matrix assembly for dynamics. (The local ∫NᵢNⱼ of a facet, simplex.scalar_mass,
# is how tractions are integrated and is rightly called by a static solve.)
MASS_ASSEMBLIES = {"mass_matrix", "lumped_mass_matrix", "mass", "assemble_matrices",
                   "dynamic_system"}


def mass_calls(names: set[str]) -> set[str]:
    return {n for n in names if n.rsplit(":", 1)[1] in MASS_ASSEMBLIES}


@pytest.mark.parametrize("adapter", ["reference", "skfem",
                                     pytest.param("fenicsx", marks=pytest.mark.fenicsx)])
@pytest.mark.parametrize("case", ["cantilever", "cantilever3d"])
def test_a_static_solve_assembles_no_mass_matrix(adapter, case):
    problem = cases.build(case, 0)
    solver = get_adapter(adapter)
    if not solver.available()[0]:
        pytest.skip(solver.available()[1])
    calls = called_functions(lambda: solver.solve(problem, {"solver": "direct"}))
    assert any("solve" in name for name in calls)  # the probe saw the solve itself
    assert not mass_calls(calls), sorted(mass_calls(calls))


def test_the_probe_sees_a_mass_assembly_when_there_is_one():
    from femcheck.reference import mass_matrix

    calls = called_functions(lambda: mass_matrix(cases.build("cantilever", 0)))
    assert mass_calls(calls)
