"""``femcheck init``: a commented case file and its mesh family, for a user to edit.

Writes ``<folder>/case.toml`` (every kind of key, commented, pointing to
docs/case-files.md) and ``plate_0..2.msh`` (a 4 × 1 plate, groups "left" and "right", in
three levels), so that ``femcheck run --case-file <folder>/case.toml`` runs at once. An
existing file is never overwritten.
"""

from __future__ import annotations

import argparse
from pathlib import Path

TEMPLATE = '''\
# A femcheck case file: edit it, then run
#   femcheck run --case-file {case}
# Every key, its type and default: docs/case-files.md. Expressions (strings) may use x, y,
# z, the constants below, E, nu, pi, + - * / ** and sin cos tan exp log sqrt abs sinh cosh
# tanh asin acos atan atan2.

# The meshes: one per level (a pattern with {{level}} and its levels, or meshes = [...]).
# Any format meshio reads; boundary groups are gmsh physical groups or meshio cell sets.
mesh = "plate_{{level}}.msh"
levels = [0, 1, 2]

E = 200e9                 # Young's modulus
nu = 0.3                  # Poisson's ratio
plane = "stress"          # 2D only: "stress" or "strain"
thickness = 0.01          # 2D only
constants = {{ q = 1e6 }}   # names for the expressions
# body_force = [0.0, "-9.81*7850"]

[[dirichlet]]             # clamped on the left: both components zero
boundary = "left"
components = [0, 1]
# value = ["0", "1e-4*y"]  # prescribed values, numbers or expressions

[[tractions]]             # a shear on the right, parabolic over the depth
boundary = "right"
value = ["0", "-q*y*(1 - y)"]
# pressure = "q"          # instead of value: t = −p n (p > 0 pushes on the surface)

[probes.tip_uy]           # a named value: the displacement component at a node
point = [4.0, 1.0]
component = 1
# expected = -1.23e-4     # a published value: checked at "finest", a level, or
# rtol = 1e-2             #   "extrapolated" (Richardson, three levels at least)
# at = "extrapolated"
# source = "where the value is published"

# [exact]                 # an exact solution gives L2, H1 and energy errors and orders
# displacement = ["...", "..."]
'''


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``femcheck init``."""
    parser.add_argument("folder", nargs="?", type=Path, default=Path("my_case"),
                        help="the folder to write case.toml and its meshes into")


def write_starter_case(folder: Path) -> Path:
    """case.toml and plate_0..2.msh in ``folder``; FileExistsError if any of them exists."""
    from femcheck.cases.mesh_writer import write_gmsh
    from femcheck.cases.meshes import rectangle

    case = folder / "case.toml"
    meshes = [folder / f"plate_{level}.msh" for level in range(3)]
    existing = [str(path) for path in (case, *meshes) if path.exists()]
    if existing:
        raise FileExistsError(f"not overwriting {', '.join(existing)}")
    for level, path in enumerate(meshes):
        grid = rectangle(8 * 2**level, 2 * 2**level, 0.0, 4.0, 0.0, 1.0)
        write_gmsh(path, grid.points, grid.cells,
                   {"left": grid.boundaries["xmin"], "right": grid.boundaries["xmax"]})
    case.write_text(TEMPLATE.format(case=case))
    return case


def run(args: argparse.Namespace) -> int:
    from femcheck.usage import EXIT_PASS, UsageError

    try:
        case = write_starter_case(args.folder)
    except (FileExistsError, OSError) as error:
        raise UsageError(f"init: {error}") from None
    print(f"wrote {case} and its meshes; run: femcheck run --case-file {case}")
    return EXIT_PASS


__all__ = ["add_arguments", "run", "write_starter_case"]
