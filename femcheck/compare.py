"""Cross-checks between two Solutions of one Problem.

Two solvers given the identical Problem return displacements at the same nodes in the
same order, so they compare node by node. The measures here are normalised by the
reference field's largest nodal displacement, so "1e-12" means the same thing on a
cantilever in metres and on a unit square: the fraction of the response that differs.
Scalars (strain energy, external work, probes) compare by their relative difference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem
from femcheck.contracts.solution import Solution
from femcheck.probe_values import probe_value


@dataclass(frozen=True)
class FieldDifference:
    """How far a candidate nodal field is from a reference one.

    max_relative: max_i ‖d_i‖ / max_i ‖u_ref,i‖ with d = candidate − reference and ‖·‖ the
        Euclidean norm of the nodal vector.
    rms_relative: sqrt(mean_i ‖d_i‖²) / max_i ‖u_ref,i‖.
    max_absolute: max_i ‖d_i‖, in the field's units.
    scale: max_i ‖u_ref,i‖, the normaliser; when it is 0 the "relative" measures are
        absolute (``relative`` is then False), as in ``relative_difference``.
    worst_node: the node where ‖d_i‖ is largest (where to look first).
    """

    max_relative: float
    rms_relative: float
    max_absolute: float
    scale: float
    worst_node: int
    relative: bool = True


def require_finite_field(field: np.ndarray, name: str) -> None:
    """Raise ValueError naming the first node where ``field`` is not finite."""
    bad_rows = np.flatnonzero(~np.isfinite(field).all(axis=1))
    if bad_rows.size:
        raise ValueError(
            f"{name} is not finite at {bad_rows.size} node(s), first at node {bad_rows[0]}: "
            f"{field[bad_rows[0]]}"
        )


def as_nodal_field(field: np.ndarray, name: str) -> np.ndarray:
    """``field`` as a float (n_nodes, dim) array, rejecting other shapes and NaN/inf."""
    array = np.asarray(field, dtype=float)
    if array.ndim == 1:  # a 1D problem's displacement may come flat
        array = array[:, None]
    if array.ndim != 2:
        raise ValueError(f"{name} must be a (n_nodes, dim) array, got shape {array.shape}")
    require_finite_field(array, name)
    return array


def compare_fields(candidate: np.ndarray, reference: np.ndarray) -> FieldDifference:
    """Max and RMS nodal difference of two (n_nodes, dim) fields, relative to max ‖u_ref‖."""
    candidate = as_nodal_field(candidate, "candidate")
    reference = as_nodal_field(reference, "reference")
    if candidate.shape != reference.shape:
        raise ValueError(
            f"candidate shape {candidate.shape} differs from reference shape {reference.shape}"
        )
    if candidate.shape[0] == 0:
        raise ValueError("cannot compare empty fields (0 nodes)")
    nodal_difference = np.linalg.norm(candidate - reference, axis=1)
    scale = float(np.linalg.norm(reference, axis=1).max())
    divisor = scale if scale > 0.0 else 1.0
    return FieldDifference(
        max_relative=float(nodal_difference.max()) / divisor,
        rms_relative=float(np.sqrt(np.mean(nodal_difference**2))) / divisor,
        max_absolute=float(nodal_difference.max()),
        scale=scale,
        worst_node=int(np.argmax(nodal_difference)),
        relative=scale > 0.0,
    )


def relative_difference(a: float, b: float, name: str = "value") -> float:
    """|a − b| / |b|, or the absolute difference |a − b| when b == 0.

    b is the reference. The absolute fallback keeps the measure defined (and zero when
    both are zero) for quantities whose reference value vanishes, e.g. an unloaded problem.
    """
    a, b = float(a), float(b)
    if not (np.isfinite(a) and np.isfinite(b)):
        raise ValueError(f"{name}: cannot compare non-finite values {a!r} and {b!r}")
    difference = abs(a - b)
    return difference / abs(b) if b != 0.0 else difference


def max_norm_relative_difference(a, b) -> float:
    """max |a − b| / max |b| of two arrays or sparse matrices, b the reference; the absolute
    max |a − b| when b is zero. ``relative_difference`` in the max norm, for whole fields."""
    difference = abs(a - b)
    top = abs(b).max()
    largest = difference.max() if not sp.issparse(difference) or difference.nnz else 0.0
    return float(largest / top) if top > 0 else float(largest)


def usable_displacement(problem: Problem, solution: Solution, role: str) -> np.ndarray:
    """The displacement of an ok Solution of ``problem``, or a ValueError saying why not."""
    if not solution.ok or solution.displacement is None:
        raise ValueError(
            f"{role} {solution.adapter!r} has no displacement to compare "
            f"(status {solution.status!r}: {solution.reason or 'no reason given'})"
        )
    name = f"{role} {solution.adapter!r} displacement"
    displacement = as_nodal_field(solution.displacement, name)
    expected = (problem.mesh.n_nodes, problem.dim)
    if displacement.shape != expected:
        raise ValueError(
            f"{name} has shape {displacement.shape}, "
            f"the problem {problem.name!r} level {problem.level} needs {expected}"
        )
    return displacement


def compare_solutions(problem: Problem, candidate: Solution, reference: Solution) -> dict:
    """All the cross-checks of ``candidate`` against ``reference`` as a flat dict.

    Keys: ``candidate``, ``reference`` (adapter names), ``max_rel_displacement``,
    ``rms_rel_displacement``, ``max_abs_displacement``, ``worst_node``; then, when both
    Solutions have them, ``rel_strain_energy``, ``rel_external_work``; and
    ``rel_probe_<name>`` for each of the problem's probes. Scalars use
    ``relative_difference`` with the reference as the denominator.
    """
    u_candidate = usable_displacement(problem, candidate, "candidate")
    u_reference = usable_displacement(problem, reference, "reference")
    field = compare_fields(u_candidate, u_reference)
    result: dict = {
        "candidate": candidate.adapter,
        "reference": reference.adapter,
        "max_rel_displacement": field.max_relative,
        "rms_rel_displacement": field.rms_relative,
        "max_abs_displacement": field.max_absolute,
        "worst_node": field.worst_node,
    }
    for quantity in ("strain_energy", "external_work"):
        a, b = getattr(candidate, quantity), getattr(reference, quantity)
        if a is not None and b is not None:
            result[f"rel_{quantity}"] = relative_difference(a, b, quantity)
    for name, probe in problem.probes.items():
        if probe.node is not None and not 0 <= probe.node < problem.mesh.n_nodes:
            raise ValueError(f"probe {name!r} asks for node {probe.node}, outside the "
                             f"problem's {problem.mesh.n_nodes} nodes")
        result[f"rel_probe_{name}"] = relative_difference(
            probe_value(problem, probe, u_candidate),
            probe_value(problem, probe, u_reference),
            f"probe {name!r}",
        )
    return result


__all__ = ["FieldDifference", "compare_fields", "compare_solutions", "max_norm_relative_difference",
           "relative_difference"]
