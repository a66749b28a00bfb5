"""Each framework's own global matrices K, M, C and load f, in the Problem's dof order.

Every adapter that can hands out its own assembled ``DynamicSystem``
(``Adapter.assemble_matrices``: K, the consistent mass M, the lumped mass, the Kelvin–Voigt
damping C, f and the Dirichlet dofs, scipy CSR, node-major) and its own lowest natural
frequencies (``Adapter.natural_frequencies``); one that cannot says so. This module only
finds the adapter by name: "reference" (the oracle's assembly), "skfem" (scikit-fem
BilinearForms), "fenicsx" (UFL forms assembled by dolfinx, ``adapters.fenicsx.dynamic_matrices``).
"""

from __future__ import annotations

from femcheck.contracts.dynamic_system import DynamicSystem
from femcheck.contracts.problem import Problem

from . import ADAPTERS, get_adapter
from .base import Adapter


def matrix_adapter(name: str) -> Adapter:
    """The adapter ``name`` with its matrix capabilities."""
    if name == "fenicsx":  # until FenicsxAdapter carries the two methods itself (see there)
        from .fenicsx.dynamic_matrices import FenicsxMatrixAdapter

        return FenicsxMatrixAdapter()
    return get_adapter(name)


def assembles_matrices(adapter: Adapter) -> bool:
    """Whether ``adapter`` overrides ``Adapter.assemble_matrices`` (the default cannot)."""
    return type(adapter).assemble_matrices is not Adapter.assemble_matrices


def matrix_frameworks() -> tuple[str, ...]:
    """The registered adapters that assemble their own matrices."""
    return tuple(name for name in ADAPTERS if assembles_matrices(matrix_adapter(name)))


def assemble_matrices(adapter_name: str, problem: Problem, damping=None) -> DynamicSystem:
    """K, M (consistent and lumped), C (if ``damping`` = (c, ν_vis)) and f of ``problem``,
    assembled by the framework ``adapter_name``, in the Problem's node-major dof order."""
    frameworks = matrix_frameworks()
    if adapter_name not in frameworks:
        raise KeyError(f"no matrix assembly for adapter {adapter_name!r}; valid: "
                       f"{', '.join(frameworks)}")
    if problem.dim not in (2, 3):
        raise ValueError(f"{problem.name}: matrices are assembled in 2D and 3D only, "
                         f"got dim {problem.dim}")
    return matrix_adapter(adapter_name).assemble_matrices(problem, damping)


__all__ = ["assemble_matrices", "assembles_matrices", "matrix_adapter", "matrix_frameworks"]
