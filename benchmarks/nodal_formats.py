"""The nodal report files of one adapter at 1e6 dofs written each way they could be: seconds and MB.

Run (from the repository):  .venv/bin/python benchmarks/nodal_formats.py [--n0 10] [--repeat 3]

The arrays are the ones ``femcheck.run_report.nodal.write_nodal_level`` writes for one
adapter of cantilever3d (level 2; n0 = 10: 337,881 nodes, 1.92 million tetrahedra), from a
smooth bending-like displacement (benchmarks/parent_phases.py's). NPZ: ``np.savez``
(stored), ``np.savez_compressed`` (deflate, zlib's default level 6) and deflate at level 1
(``zipfile``, the same NPZ np.load reads); VTU: meshio 5's binary VTU without and with its
zlib compression (its level is not adjustable). Prints the median of each over the repeats,
and the size.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from parent_phases import smooth_displacement  # noqa: E402

from femcheck.contracts.problem import build_problem  # noqa: E402
from femcheck.runner import child_spec, problem_spec  # noqa: E402
from femcheck.strain_stress import (  # noqa: E402
    field_arrays,
    paraview_tensor,
    strain_stress_fields,
)


def savez_level(path: Path, level: int, **arrays: np.ndarray) -> None:
    """An NPZ deflated at zlib ``level`` (np.savez_compressed's layout, another level)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED,
                         compresslevel=level, allowZip64=True) as archive:
        for name, array in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as stream:
                np.lib.format.write_array(stream, np.asanyarray(array), allow_pickle=False)


def main(argv: list[str] | None = None) -> int:
    import meshio

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n0", type=int, default=10, help="cantilever3d's n0 parameter")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    problem = build_problem(child_spec(problem_spec("cantilever3d", 2, {"n0": args.n0})))
    mesh = problem.mesh
    u = smooth_displacement(mesh.points)
    fields = strain_stress_fields(mesh.points, mesh.cells, u, problem.material)
    arrays = dict(points=mesh.points, cells=mesh.cells, displacement=u, **field_arrays(fields))
    vtu = meshio.Mesh(mesh.points, [("tetra", mesh.cells)], point_data={
        "u_fenicsx": u,
        "stress_fenicsx": paraview_tensor(fields.nodal_stress, fields.components),
        "strain_fenicsx": paraview_tensor(fields.nodal_strain, fields.components),
        "von_mises_fenicsx": fields.nodal_von_mises},
        cell_data={"stress_fenicsx": [paraview_tensor(fields.element_stress, fields.components)],
                   "von_mises_fenicsx": [fields.element_von_mises]})
    writers = {
        "NPZ np.savez (stored)": (".npz", lambda path: np.savez(path, **arrays)),
        "NPZ deflate level 1 (zipfile)": (".npz", lambda path: savez_level(path, 1, **arrays)),
        "NPZ np.savez_compressed (level 6)": (".npz",
                                              lambda path: np.savez_compressed(path, **arrays)),
        "VTU meshio binary, no compression": (".vtu",
                                              lambda path: vtu.write(path, compression=None)),
        "VTU meshio binary, zlib (level 6)": (".vtu",
                                              lambda path: vtu.write(path, compression="zlib")),
    }
    seconds: dict[str, list[float]] = {name: [] for name in writers}
    sizes: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(args.repeat):  # interleaved: a load change hits every variant alike
            for name, (suffix, write) in writers.items():
                path = Path(folder) / f"nodal{suffix}"
                start = time.perf_counter()
                write(path)
                seconds[name].append(time.perf_counter() - start)
                sizes[name] = path.stat().st_size / 1e6
                if suffix == ".npz":  # what the report promises: np.load reads it back
                    with np.load(path) as data:
                        assert np.array_equal(data["nodal_stress"], arrays["nodal_stress"])
                path.unlink()
    print(f"cantilever3d n0={args.n0} level 2: {mesh.n_nodes:,} nodes, {mesh.n_cells:,} cells, "
          f"median of {args.repeat}")
    print("| file | s | MB |")
    print("|---|---|---|")
    for name in writers:
        print(f"| {name} | {statistics.median(seconds[name]):.2f} | {sizes[name]:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
