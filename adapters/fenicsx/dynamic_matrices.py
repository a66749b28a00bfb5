"""dolfinx's own K, M, C and f of a Problem as scipy matrices, and its natural frequencies by SLEPc.

The mesh, the elasticity form, the load vector and the Dirichlet dofs are the adapter's
(``FenicsxRun``: the same code that solves the static problem); the mass is the UFL form
∫ ρ h u·v (degree 2, exact for P1), and C is the adapter's elasticity form with the viscous
constants (c, ν_vis) in place of (E, ν). Assembly is serial (``MPI.COMM_SELF``): the PETSc
matrices are converted to scipy CSR and renumbered from dolfinx's dofs to the Problem's
node-major order through ``node_of_dof`` (dolfinx dof bs·b + c is node node_of_dof[b],
component c).

``natural_frequencies`` solves K φ = ω² M φ on the free dofs with SLEPc: Krylov–Schur on
the generalized Hermitian problem, shift-and-invert about the target 0 (LU by MUMPS), so
the lowest ω² converge first and keep their full relative precision.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.dynamic_system import DynamicSystem, check_mass_kind, damping_constants
from femcheck.contracts.problem import Problem

from ..lame import thickness
from ..node_major import constrained_in_node_major, in_node_major, row_sum_lumping, viscous_problem
from .adapter import FenicsxAdapter, FenicsxRun

#: SLEPc's relative residual tolerance ‖Kφ − ω²Mφ‖/(|ω²|‖φ‖): near round-off, so the
#: frequencies compare with other codes' at the eigenproblem's own round-off level.
EIGEN_TOLERANCE = 1e-13


def assembled_run(problem: Problem, comm=None) -> FenicsxRun:
    """The adapter's mesh, function space, forms, load vector and Dirichlet dofs (serial)."""
    from mpi4py import MPI

    run = FenicsxRun(problem, {}, MPI.COMM_SELF if comm is None else comm, FenicsxAdapter())
    run.build_mesh()
    run.assemble()
    return run


def petsc_to_csr(A) -> sp.csr_matrix:
    """A serial (assembled) PETSc AIJ matrix as scipy CSR."""
    indptr, indices, values = A.getValuesCSR()
    return sp.csr_matrix((values, indices, indptr), shape=A.getSize())


def mass_form(run: FenicsxRun):
    """The compiled consistent-mass form ∫ ρ h u·v dx on the run's space."""
    import dolfinx.fem
    import ufl
    from petsc4py import PETSc

    from . import compat

    material = run.problem.material
    density = dolfinx.fem.Constant(
        run.mesh, PETSc.ScalarType(material.rho * thickness(material, run.problem.dim)))
    u, v = ufl.TrialFunction(run.V), ufl.TestFunction(run.V)
    return compat.form(density * ufl.inner(u, v) * ufl.dx)


def node_major_order(run: FenicsxRun) -> np.ndarray:
    """order[k] = the dolfinx dof of node-major dof k (node k // dim, component k % dim)."""
    dim = run.problem.dim
    dofs = np.arange(run.node_of_dof.size * dim)
    node_major = run.node_of_dof[dofs // dim] * dim + dofs % dim
    if not np.array_equal(np.sort(node_major), np.arange(run.problem.n_dofs)):
        raise RuntimeError(f"dolfinx's dofs cover {np.unique(node_major).size} of the "
                           f"{run.problem.n_dofs} node-major dofs (a serial mesh holds all)")
    order = np.empty_like(node_major)
    order[node_major] = dofs
    return order


def assemble_matrices(problem: Problem, damping=None) -> DynamicSystem:
    """K, M, lumped M, C (if ``damping`` = (c, ν_vis)) and f assembled by dolfinx, node-major."""
    from . import compat

    damping = damping_constants(damping)
    run = assembled_run(problem)
    order = node_major_order(run)
    K = in_node_major(petsc_to_csr(compat.assemble_matrix(run.a)), order)
    M = in_node_major(petsc_to_csr(compat.assemble_matrix(mass_form(run))), order)
    C = None
    if damping is not None:
        viscous = assembled_run(viscous_problem(problem, damping))
        C = in_node_major(petsc_to_csr(compat.assemble_matrix(viscous.a)),
                          node_major_order(viscous))
    dofs, values = constrained_in_node_major(run.constrained,
                                             run.prescribed.x.array[run.constrained], order)
    return DynamicSystem(framework="fenicsx", dim=problem.dim, K=K, M=M,
                         M_lumped=row_sum_lumping(M), C=C, f=run.f.array[order].copy(),
                         constrained=dofs, prescribed=values)


def natural_frequencies(problem: Problem, n_modes: int = 3, mass: str = "consistent",
                        tolerance: float = EIGEN_TOLERANCE) -> np.ndarray:
    """The ``n_modes`` lowest ω (ascending) of K φ = ω² M φ with the Dirichlet dofs removed,
    by SLEPc on dolfinx's own matrices (``mass``: "consistent" or "lumped" row sums)."""
    from petsc4py import PETSc
    from slepc4py import SLEPc

    from . import compat

    check_mass_kind(mass)
    run = assembled_run(problem)
    K = compat.assemble_matrix(run.a)
    M = compat.assemble_matrix(mass_form(run))
    if mass == "lumped":
        diagonal = M.getRowSum()
        M = PETSc.Mat().createAIJ(M.getSize(), comm=M.getComm())
        M.setPreallocationNNZ(1)
        M.setDiagonal(diagonal)
        M.assemble()
    free = np.setdiff1d(np.arange(K.getSize()[0], dtype=np.int32), run.constrained)
    if not 1 <= n_modes < free.size:
        raise ValueError(f"n_modes = {n_modes!r} must be an integer in 1..{free.size - 1}")
    rows = PETSc.IS().createGeneral(free.astype(np.int32), comm=K.getComm())
    K_free, M_free = K.createSubMatrix(rows, rows), M.createSubMatrix(rows, rows)

    eps = SLEPc.EPS().create(K.getComm())
    eps.setOperators(K_free, M_free)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(n_modes)
    eps.setTolerances(tolerance, 1000)
    eps.setTarget(0.0)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
    transform = eps.getST()
    transform.setType(SLEPc.ST.Type.SINVERT)
    transform.setShift(0.0)
    ksp = transform.getKSP()
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    if PETSc.Sys.hasExternalPackage("mumps"):
        ksp.getPC().setFactorSolverType("mumps")
    eps.solve()
    n_converged = eps.getConverged()
    if n_converged < n_modes:
        raise RuntimeError(f"SLEPc converged {n_converged} of {n_modes} eigenpairs of "
                           f"{problem.name} (reason {eps.getConvergedReason()}); is the body "
                           "fixed against rigid motion?")
    values = np.sort([eps.getEigenvalue(i).real for i in range(n_converged)])[:n_modes]
    if values[0] < 0:
        raise FloatingPointError(f"negative eigenvalue ω² = {values[0]:.3g} from SLEPc: K is "
                                 "not positive definite on the free dofs")
    return np.sqrt(values)


class FenicsxMatrixAdapter(FenicsxAdapter):
    """FenicsxAdapter with its dynamics capabilities: its own K, M, C, f and SLEPc frequencies.

    These two methods belong on FenicsxAdapter itself (adapters/fenicsx/adapter.py), where
    they move when that file is free; until then ``adapters.matrices.matrix_adapter`` hands
    out this class for "fenicsx".
    """

    def assemble_matrices(self, problem: Problem, damping=None) -> DynamicSystem:
        return assemble_matrices(problem, damping)

    def natural_frequencies(self, problem: Problem, n_modes: int = 3,
                            mass: str = "consistent") -> np.ndarray:
        return natural_frequencies(problem, n_modes, mass)


__all__ = ["EIGEN_TOLERANCE", "FenicsxMatrixAdapter", "assemble_matrices", "natural_frequencies",
           "petsc_to_csr"]
