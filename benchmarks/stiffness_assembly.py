"""Time the stiffness assembly of P1 elasticity side by side: the oracle, scikit-fem, dolfinx.

Run (from /work/main):  .venv/bin/python benchmarks/stiffness_assembly.py [--n 40] [--repeats 3]

The mesh is the unit cube of n³ cubes × 6 Kuhn tetrahedra (cases.meshes.box; n = 40 gives
384,000 tetrahedra and 206,763 dofs), built once; every framework assembles K of the same
arrays (E = 1, ν = 0.3). Each time is the median of ``repeats`` runs:

- oracle, first assembly: the sparsity cache is cleared before each run, so the pattern
  (node pairs, CSR structure) is built as part of it, like dolfinx's first assembly;
- oracle, pattern cached: later assemblies on the same mesh (J^λ, J^μ, M, K again);
- scikit-fem: ``asm(linear_elasticity(λ, μ), basis)`` (building MeshTet + Basis is timed
  apart as its setup; one run of asm is not repeated more than ``repeats`` times);
- dolfinx: ``dolfinx.fem.petsc.assemble_matrix`` of the UFL form + ``A.assemble()``, into a
  new matrix (sparsity included) and into the existing one, and the FEniCSx adapter's
  route (``compat.assemble_matrix``: a new block-AIJ matrix converted to AIJ); the form's
  JIT compilation (cached in .cache/fenicsx) and the mesh/space construction are timed
  apart, once each, after which one warm-up assembly runs.

Memory: tracemalloc's peak of numpy allocations during one oracle assembly (a separate,
untimed run, since tracing slows allocation), which covers its arrays, the pattern it
caches and the returned matrix; plus the process's peak RSS (getrusage) at the end.
The three matrices are cross-checked (Frobenius norms, and entry by entry for scikit-fem).
"""

from __future__ import annotations

import argparse
import gc
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Callable

import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from femcheck.cases.meshes import box  # noqa: E402
from femcheck.compare import max_norm_relative_difference  # noqa: E402
from femcheck.contracts.problem import Material, Mesh, Problem  # noqa: E402
from femcheck.reference import sparsity  # noqa: E402
from femcheck.reference.assembly import stiffness_matrix  # noqa: E402
from femcheck.reference.material import lame_parameters  # noqa: E402

MATERIAL = Material(E=1.0, nu=0.3)


def timed(step: Callable[[], object]) -> tuple[float, object]:
    """(wall seconds, result) of one call."""
    start = time.perf_counter()
    result = step()
    return time.perf_counter() - start, result


def median_seconds(step: Callable[[], object], repeats: int,
                   before: Callable[[], None] = lambda: None) -> tuple[float, list[float], object]:
    """(median, all times, last result) of ``repeats`` calls; ``before`` runs untimed ahead."""
    times, result = [], None
    for _ in range(repeats):
        before()
        result = None  # free the previous matrix before timing the next
        gc.collect()
        seconds, result = timed(step)
        times.append(seconds)
    return statistics.median(times), times, result


def traced_peak_mb(step: Callable[[], object]) -> float:
    """tracemalloc's peak (MiB) of the allocations made during one call."""
    gc.collect()
    tracemalloc.start()
    try:
        step()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def oracle(problem: Problem, repeats: int) -> dict:
    """Oracle K: first assembly (pattern built) and with the pattern cached; memory of each."""
    cold, cold_runs, K = median_seconds(lambda: stiffness_matrix(problem), repeats,
                                        before=sparsity.clear_cache)
    warm, warm_runs, K = median_seconds(lambda: stiffness_matrix(problem), repeats)
    sparsity.clear_cache()
    peak_cold = traced_peak_mb(lambda: stiffness_matrix(problem))
    peak_warm = traced_peak_mb(lambda: stiffness_matrix(problem))
    pattern = sparsity.node_pair_pattern(problem.mesh.cells, problem.mesh.n_nodes, problem.dim)
    pattern_mb = sum(getattr(value, "nbytes", 0) for value in vars(pattern).values()) / 2**20
    return {"cold": (cold, cold_runs), "warm": (warm, warm_runs), "K": K,
            "peak_cold_mb": peak_cold, "peak_warm_mb": peak_warm, "pattern_mb": pattern_mb}


def scikit_fem(mesh: Mesh, repeats: int) -> dict:
    """scikit-fem K on MeshTet of the same arrays; K returned in the oracle's dof order."""
    import skfem
    from skfem.models.elasticity import linear_elasticity

    lam, mu = lame_parameters(MATERIAL.E, MATERIAL.nu)
    setup, basis = timed(lambda: skfem.Basis(
        skfem.MeshTet(mesh.points.T.copy(), mesh.cells.T.copy()),
        skfem.ElementVector(skfem.ElementTetP1())))
    seconds, runs, K = median_seconds(lambda: skfem.asm(linear_elasticity(lam, mu), basis),
                                      repeats)
    # skfem's dof of (node i, component p) is nodal_dofs[p, i]; the oracle's is i*dim + p.
    order = basis.nodal_dofs.T.ravel()
    K = sp.csr_matrix(K)[order][:, order]
    return {"setup": setup, "asm": (seconds, runs), "K": K,
            "peak_mb": traced_peak_mb(lambda: skfem.asm(linear_elasticity(lam, mu), basis))}


def dolfinx_assembly(mesh: Mesh, repeats: int, n_create_box: int | None = None) -> dict:
    """dolfinx K: form compilation, new-matrix and existing-matrix assembly.

    On the same arrays, or (n_create_box given) on dolfinx.mesh.create_box's n³ × 6 tets.
    """
    import dolfinx.fem
    import dolfinx.fem.petsc
    import dolfinx.mesh
    import ufl
    from mpi4py import MPI
    from petsc4py import PETSc

    from femcheck.adapters.fenicsx import compat

    lam, mu = lame_parameters(MATERIAL.E, MATERIAL.nu)

    def space():
        if n_create_box:
            domain = dolfinx.mesh.create_box(MPI.COMM_WORLD, [[0.0] * 3, [1.0] * 3],
                                             [n_create_box] * 3, dolfinx.mesh.CellType.tetrahedron)
        else:
            domain = compat.create_mesh(MPI.COMM_WORLD, mesh.cells, mesh.points)
        return domain, compat.vector_p1_space(domain)

    setup, (domain, V) = timed(space)
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    strain = lambda w: ufl.sym(ufl.grad(w))  # noqa: E731
    lam_c, mu_c = (dolfinx.fem.Constant(domain, PETSc.ScalarType(x)) for x in (lam, mu))
    stress = lambda w: (lam_c * ufl.tr(strain(w)) * ufl.Identity(3)  # noqa: E731
                        + 2.0 * mu_c * strain(w))
    compile_seconds, a = timed(lambda: compat.form(ufl.inner(stress(u), strain(v)) * ufl.dx))

    def new_matrix():
        A = dolfinx.fem.petsc.assemble_matrix(a)
        A.assemble()
        return A

    A = new_matrix()  # warm-up
    seconds, runs, A = median_seconds(new_matrix, repeats)

    def into_existing():
        A.zeroEntries()
        dolfinx.fem.petsc.assemble_matrix(A, a)
        A.assemble()
        return A

    existing, existing_runs, A = median_seconds(into_existing, repeats)
    # the FEniCSx adapter's route: into block AIJ, converted to AIJ (compat.assemble_matrix)
    blocked, blocked_runs, B = median_seconds(lambda: compat.assemble_matrix(a), repeats)
    B.axpy(-1.0, A, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
    return {"setup": setup, "compile": compile_seconds, "new": (seconds, runs),
            "existing": (existing, existing_runs), "blocked": (blocked, blocked_runs),
            "blocked_difference": B.norm(PETSc.NormType.FROBENIUS),
            "frobenius": A.norm(PETSc.NormType.FROBENIUS), "nnz": int(A.getInfo()["nz_used"])}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=40, help="cubes per side (6 tets each)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per entry (median)")
    parser.add_argument("--skip", nargs="*", default=[], choices=["skfem", "dolfinx"])
    parser.add_argument("--dolfinx-mesh", choices=["arrays", "create_box"], default="arrays",
                        help="dolfinx on the same arrays (default) or on its own create_box")
    args = parser.parse_args(argv)

    mesh_seconds, mesh = timed(lambda: box(args.n, args.n, args.n))
    problem = Problem("assembly-benchmark", args.n, mesh, MATERIAL)
    mega_tets = mesh.n_cells / 1e6
    print(f"unit cube, n = {args.n}: {mesh.n_cells} tetrahedra, {problem.n_dofs} dofs "
          f"(mesh built in {mesh_seconds:.2f} s); median of {args.repeats} runs")

    results = {"oracle": oracle(problem, args.repeats)}
    K = results["oracle"]["K"]
    if "skfem" not in args.skip:
        results["skfem"] = scikit_fem(mesh, args.repeats)
    if "dolfinx" not in args.skip:
        results["dolfinx"] = dolfinx_assembly(
            mesh, args.repeats, args.n if args.dolfinx_mesh == "create_box" else None)

    rows = [("oracle K, first assembly (pattern built)", results["oracle"]["cold"]),
            ("oracle K, pattern cached", results["oracle"]["warm"])]
    if "skfem" in results:
        rows.append(("scikit-fem asm(linear_elasticity)", results["skfem"]["asm"]))
    if "dolfinx" in results:
        rows += [("dolfinx assemble_matrix, new matrix", results["dolfinx"]["new"]),
                 ("dolfinx assemble_matrix, existing matrix", results["dolfinx"]["existing"]),
                 ("dolfinx new BAIJ matrix → AIJ (the adapter's)", results["dolfinx"]["blocked"])]
    reference_seconds = results["dolfinx"]["new"][0] if "dolfinx" in results else None
    print(f"\n{'assembly of K':44s} {'median s':>9s} {'/ dolfinx new':>14s}   runs (s)")
    for name, (seconds, runs) in rows:
        ratio = f"{seconds / reference_seconds:14.2f}" if reference_seconds else f"{'-':>14s}"
        print(f"{name:44s} {seconds:9.3f} {ratio}   " + ", ".join(f"{t:.3f}" for t in runs))
    if "skfem" in results and "dolfinx" in results:
        print(f"\noracle first assembly / scikit-fem: "
              f"{results['oracle']['cold'][0] / results['skfem']['asm'][0]:.3f}")
    print("\nset-up, timed once (not in the table):")
    if "skfem" in results:
        print(f"  scikit-fem MeshTet + Basis: {results['skfem']['setup']:.2f} s")
    if "dolfinx" in results:
        print(f"  dolfinx mesh ({args.dolfinx_mesh}) + space: {results['dolfinx']['setup']:.2f} s, "
              f"form compilation "
              f"(JIT cache in .cache/fenicsx): {results['dolfinx']['compile']:.2f} s")

    oracle_result = results["oracle"]
    print("\nmemory (tracemalloc peak of numpy allocations during one assembly):")
    print(f"  oracle, first assembly: {oracle_result['peak_cold_mb']:.0f} MiB "
          f"({oracle_result['peak_cold_mb'] / mega_tets:.0f} MiB per million tets), of which "
          f"the cached pattern {oracle_result['pattern_mb']:.0f} MiB and K "
          f"{(K.data.nbytes + K.indices.nbytes + K.indptr.nbytes) / 2**20:.0f} MiB")
    print(f"  oracle, pattern cached: {oracle_result['peak_warm_mb']:.0f} MiB "
          f"({oracle_result['peak_warm_mb'] / mega_tets:.0f} MiB per million tets)")
    if "skfem" in results:
        print(f"  scikit-fem asm: {results['skfem']['peak_mb']:.0f} MiB "
              f"({results['skfem']['peak_mb'] / mega_tets:.0f} MiB per million tets)")
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  process peak RSS (getrusage, all frameworks and the mesh): {peak_rss:.0f} MiB")

    print(f"\ncross-check: oracle nnz(K) = {K.nnz}")
    if "skfem" in results:
        print(f"  max|K_oracle − K_skfem| / max|K_skfem| = "
              f"{max_norm_relative_difference(K, results['skfem']['K']):.2e}")
    if "dolfinx" in results:
        frobenius = spla.norm(K)
        print(f"  dolfinx nnz = {results['dolfinx']['nnz']}, ‖K‖_F: oracle {frobenius:.12e}, "
              f"dolfinx {results['dolfinx']['frobenius']:.12e} (relative difference "
              f"{abs(frobenius - results['dolfinx']['frobenius']) / frobenius:.1e}); "
              f"the adapter's BAIJ → AIJ matrix differs from it by "
              f"{results['dolfinx']['blocked_difference'] / frobenius:.1e} of ‖K‖_F")


if __name__ == "__main__":
    main()
