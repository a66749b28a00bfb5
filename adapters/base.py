"""The Adapter contract: how femcheck asks a framework to solve a Problem.

An adapter states what it can do (``capabilities``, in the vocabulary of
``Problem.needs()`` plus "mpi" and solver names), whether its framework can be imported
here (``available``), and solves a Problem into a Solution in the Problem's node order.

Conventions every adapter follows (the reference's): ``strain_energy`` = ½uᵀKu with the
framework's own unconstrained K; ``external_work`` = fᵀu with f the assembled applied
loads (tractions + body forces + point loads; reactions not included); ``reactions`` =
K u − f at the constrained dofs (zero elsewhere), again with the framework's own K and f.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import os
import subprocess
import sys
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution
from femcheck.contracts.solver_choice import prefers_direct

if TYPE_CHECKING:  # imported when used: a worker that solves statics never loads them
    import numpy as np

    from femcheck.contracts.dynamic_system import DynamicSystem

#: option "solver" values every adapter understands; specific solver names are also accepted.
GENERIC_SOLVERS = ("auto", "direct", "iterative")

#: the capabilities (``Problem.needs()``) every framework adapter here has: P1 elasticity
#: in 2D (plane strain and plane stress) and 3D, tractions, body forces, point loads and
#: non-zero Dirichlet values
LINEAR_ELASTICITY = frozenset({
    "dim2", "dim3", "plane_strain", "plane_stress", "traction", "body_force", "point_load",
    "nonzero_dirichlet",
})
#: the finite-strain laws of FORMULATION §6
HYPERELASTIC_LAWS = frozenset({"stvk", "neo_hookean"})


class Adapter(ABC):
    """A framework that solves femcheck Problems."""

    name: str = ""
    capabilities: frozenset[str] = frozenset()
    #: specific solver names this adapter understands (also listed in capabilities)
    direct_solvers: tuple[str, ...] = ()
    iterative_solvers: tuple[str, ...] = ()
    #: installed distributions (pip names) whose code shapes this adapter's results: the
    #: framework and the numerical libraries under it. Their versions are in the result
    #: cache key, so a framework upgrade re-solves instead of serving the old answer.
    distributions: tuple[str, ...] = ("numpy", "scipy")
    #: the Debian packages (frameworks installed by apt, without pip metadata) likewise
    debian_packages: tuple[str, ...] = ()

    @abstractmethod
    def available(self) -> tuple[bool, str]:
        """(True, "") when the framework imports here, else (False, why)."""

    @abstractmethod
    def solve(self, problem: Problem, options: dict) -> Solution:
        """Solve ``problem``; the Solution's displacement is in the Problem's node order."""

    def framework_versions(self) -> dict[str, str]:
        """Version of each declared distribution, from its metadata (cheap: nothing imported),
        and of each declared Debian package, from dpkg."""
        versions = {name: distribution_version(name) for name in self.distributions}
        return {**versions, **debian_package_versions(self.debian_packages)}

    def ranks(self, requested: int) -> int:
        """The MPI ranks one solve takes when ``requested`` are asked for: all of them for
        an adapter that runs under mpirun ("mpi" among its capabilities), else 1."""
        return requested if "mpi" in self.capabilities else 1

    def can_solve(self, problem: Problem) -> tuple[bool, str]:
        """(True, "") or (False, the capabilities this adapter lacks for ``problem``)."""
        missing = sorted(problem.needs() - self.capabilities)
        if missing:
            return False, f"{self.name} lacks {', '.join(missing)}"
        return True, ""

    def choose_solver(self, options: dict, n_dofs: int, dim: int) -> str:
        """The specific solver for option "solver" (auto: direct below a size, else iterative)."""
        requested = options.get("solver", "auto")
        known = self.direct_solvers + self.iterative_solvers
        if requested in known:
            return requested
        if requested == "direct":
            return self.direct_solvers[0]
        if requested == "iterative":
            return self.iterative_solvers[0]
        if requested == "auto":
            # one threshold for every framework and the oracle (contracts.solver_choice)
            direct = prefers_direct(n_dofs, dim)
            return self.direct_solvers[0] if direct else self.iterative_solvers[0]
        raise ValueError(
            f"{self.name}: unknown solver {requested!r}; "
            f"valid: {', '.join(GENERIC_SOLVERS + known)}"
        )

    def assemble_matrices(self, problem: Problem, damping=None) -> DynamicSystem:
        """K, M (consistent and lumped), C (if ``damping`` = (c, ν_vis)) and f of ``problem``
        by this framework, node-major (``contracts.dynamic_system``). The default: it cannot."""
        raise NotImplementedError(f"adapter {self.name!r} does not assemble its own K, M and C")

    def natural_frequencies(self, problem: Problem, n_modes: int = 3,
                            mass: str = "consistent") -> np.ndarray:
        """The ``n_modes`` lowest ω (ascending) of K φ = ω² M φ on the free dofs by this
        framework. The default: scipy's eigsh on the adapter's own matrices."""
        return shift_invert_frequencies(self.assemble_matrices(problem), n_modes, mass)


def shift_invert_frequencies(system: DynamicSystem, n_modes: int = 3,
                             mass: str = "consistent") -> np.ndarray:
    """The lowest ω of K φ = ω² M φ on the free dofs, scipy's eigsh in shift-invert about 0."""
    import numpy as np
    import scipy.sparse.linalg as spla

    free = system.free
    K = system.K[free][:, free].tocsc()
    M = system.mass(mass)[free][:, free].tocsc()
    values = spla.eigsh(K, k=n_modes, M=M, sigma=0.0, which="LM")[0]
    return np.sqrt(np.sort(values))


#: set in every isolated child (adapters/isolation.py): the child is already the sandbox
WORKER_FLAG = "FEMCHECK_WORKER"


@functools.lru_cache(maxsize=None)
def module_available(module: str, framework: str, timeout: float = 120.0) -> tuple[bool, str]:
    """Whether ``module`` imports, with the import error as the reason when it does not.

    In the harness the import is tried in a child process: a framework whose binary
    extension crashes or hangs on import (or that initialises MPI) must not take the
    harness down with it. Inside an isolated worker (which may be an MPI rank, whose
    children must not inherit its MPI state) it is imported directly. The answer is
    remembered for the life of the process.
    """
    if module in sys.modules:
        return True, ""
    if os.environ.get(WORKER_FLAG):
        try:
            importlib.import_module(module)
        except Exception as error:  # an ImportError, or a broken binary extension
            return False, f"{framework} not importable: {type(error).__name__}: {error}"
        return True, ""
    try:
        child = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True,
                               text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, (f"{framework} not importable: importing {module} took more than "
                       f"{timeout:.0f} s")
    if child.returncode != 0:
        lines = (child.stderr.strip().splitlines() or [f"exit status {child.returncode}"])
        return False, f"{framework} not importable: {lines[-1]}"
    return True, ""


def distribution_version(name: str) -> str:
    """The installed version of distribution ``name``, or "not installed"."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def debian_package_versions(packages: tuple[str, ...]) -> dict[str, str]:
    """Installed version of each Debian package from dpkg ("not installed" if absent): for
    frameworks installed by apt, which have no pip metadata."""
    versions = {}
    for package in packages:
        answer = subprocess.run(["dpkg-query", "-W", "-f=${Version}", package],
                                capture_output=True, text=True)
        versions[package] = answer.stdout.strip() if answer.returncode == 0 else "not installed"
    return versions


def library_versions(*modules: str) -> dict[str, str]:
    """Version strings of the named (already importable) modules."""
    versions = {}
    for module in modules:
        try:
            versions[module] = str(importlib.import_module(module).__version__)
        except Exception:
            versions[module] = "unknown"
    return versions
