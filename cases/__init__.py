"""cases: linear-elasticity problems as data.

A case is a function of a refinement level (and keyword parameters) returning a
``contracts.problem.Problem``; ``build(name, level, **params)`` makes it deterministically
and validates it, so every solver gets the identical, checked Problem.

Registered cases (``list_cases()``; ``CASES[name]`` holds each one's parameters):

- ``square``: the slides' 6-node, 4-triangle plate (plane strain), refined at levels ≥ 1;
- ``cantilever``: the Timoshenko–Goodier beam with its exact solution (plane stress);
- ``cantilever3d``: a tetrahedral box beam under end shear (beam theory as a bound only);
- ``tetrahedron``: the slides' single tetrahedron on rollers under pressure (exact);
- ``patch2d``, ``patch3d``: linear-field patch tests on perturbed meshes (exact);
- ``manufactured2d``, ``manufactured3d``: smooth manufactured solutions (exact);
- ``bending2d``, ``compression2d``, ``bending3d``: finite-strain (StVK, Neo-Hookean) cases
  solved in load steps (``cases.hyperelastic``);
- ``mesh_file``: a mesh file read by meshio plus a TOML/JSON description (``load_case``).
"""

# importing a case module registers its cases (dynamic_scenes: the dynamic scenes, which are
# not in the default suite)
from femcheck.cases import (  # noqa: F401
    cantilever,
    dynamic_scenes,
    hyperelastic,
    manufactured,
    mesh_file,
    patch,
    slide_tetrahedron,
    square,
)
from femcheck.cases.mesh_file import load_case
from femcheck.cases.registry import (
    CASES,
    CaseError,
    CaseInfo,
    UnknownCase,
    UnknownParameter,
    build,
    get,
    list_cases,
)

__all__ = ["CASES", "CaseError", "CaseInfo", "UnknownCase", "UnknownParameter", "build", "get",
           "list_cases", "load_case"]
