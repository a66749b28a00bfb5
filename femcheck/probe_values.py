"""Probe values: a component of u, ε or σ at a node or at any point, from a nodal displacement.

The harness reads every adapter's probes here, from its displacement in the Problem's node
order, so that every code is judged by the same interpolation: at a point, the P1 shape
functions of the element holding it (``contracts.point_location``); ε and σ per element
(``femcheck.strain_stress``), at a point either that element's value or the interpolated
nodal averages (``Probe.average``). The exact value of a probe, when the Problem has an
exact solution, is the exact field at the same place.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.point_location import locate_point
from femcheck.contracts.problem import TENSOR_COMPONENTS, Probe, Problem
from femcheck.strain_stress import (
    element_strains,
    nodal_averages,
    strain_tensors,
    stress_tensors,
    von_mises,
)


def _place(problem: Problem, probe: Probe) -> tuple[np.ndarray, np.ndarray]:
    """(nodes, weights): the nodal field at the probe is Σ weights · field[nodes]."""
    if probe.node is not None:
        return np.array([probe.node]), np.array([1.0])
    location = locate_point(problem.mesh.points, problem.mesh.cells, probe.point)
    return problem.mesh.cells[location.cell], location.weights


def _tensor_component(tensor: np.ndarray, probe: Probe, dim: int) -> float:
    if probe.component == "von_mises":
        return float(von_mises(tensor))
    return float(tensor[TENSOR_COMPONENTS[dim].index(probe.component)])


def _tensor(problem: Problem, probe: Probe, strain: np.ndarray) -> np.ndarray:
    return stress_tensors(strain, problem.material) if probe.quantity == "stress" else strain


def probe_value(problem: Problem, probe: Probe, displacement: np.ndarray) -> float:
    """The probe's value in the nodal ``displacement`` (n_nodes, dim)."""
    points, cells, dim = problem.mesh.points, problem.mesh.cells, problem.dim
    if probe.is_nodal_displacement:  # one dof, read as is (the built-in cases' probes)
        return float(displacement[probe.node, probe.component])
    nodes, weights = _place(problem, probe)
    if probe.quantity == "displacement":
        return float(weights @ displacement[nodes, probe.component])
    if probe.average == "element":
        cell = locate_point(points, cells, probe.point).cell
        strain = element_strains(points, cells[[cell]], displacement, problem.material)[0]
        return _tensor_component(_tensor(problem, probe, strain), probe, dim)
    # nodal averages at the nodes involved need only the elements around those nodes
    patch = cells[np.isin(cells, nodes).any(axis=1)]
    values = _tensor(problem, probe, element_strains(points, patch, displacement,
                                                     problem.material))
    averaged = nodal_averages(points, patch, values, len(points))[nodes]
    return _tensor_component(weights @ averaged, probe, dim)


def exact_probe_value(problem: Problem, probe: Probe) -> float | None:
    """The exact solution's value at the probe's place, or None without an exact solution
    (or, for a strain or stress, without its gradient)."""
    exact = problem.exact
    if exact is None:
        return None
    x = (problem.mesh.points[[probe.node]] if probe.node is not None
         else np.asarray(probe.point, dtype=float)[None, :])
    if probe.quantity == "displacement":
        return float(exact.displacement(x)[0, probe.component])
    if getattr(exact, "gradient", None) is None:
        return None
    strain = strain_tensors(np.asarray(exact.gradient(x), dtype=float)[0], problem.material)
    return _tensor_component(_tensor(problem, probe, strain), probe, problem.dim)


def probe_values(problem: Problem, displacement: np.ndarray) -> dict[str, float]:
    """Every probe of ``problem`` read in ``displacement``: name -> value."""
    return {name: probe_value(problem, probe, displacement)
            for name, probe in problem.probes.items()}


__all__ = ["exact_probe_value", "probe_value", "probe_values"]
