"""Strains and stresses of a P1 displacement field, computed by the harness for every code.

Each adapter reports only its nodal displacement; the harness derives ε and σ from it with
one formula (the oracle's element gradients, ``reference.postprocess``), so every framework
is judged the same way. Per element (constant for P1), averaged at the nodes (each node's
elements weighted by their measure), and the von Mises stress.

Tensor components, not engineering shear, in the order of
``contracts.problem.TENSOR_COMPONENTS``. In 2D the out-of-plane component is kept:
plane strain has ε_zz = 0 and σ_zz = λ(ε_xx + ε_yy); plane stress has σ_zz = 0 and
ε_zz = −λ/(λ+2μ)(ε_xx + ε_yy) (3D λ). The thickness does not enter: a 2D traction is a
force per unit area (FORMULATION §1), so u, ε and σ do not depend on it. In 1D σ = Eε.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.geometry import signed_measures
from femcheck.contracts.problem import TENSOR_COMPONENTS, Material
from femcheck.reference.elements import gradients_and_measures
from femcheck.reference.material import lame_parameters, plane_stress_lambda
from femcheck.reference.postprocess import displacement_gradients

# (row, column) of each tensor component in a 3×3 tensor, per dimension
_INDEX = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "yz": (1, 2), "xz": (0, 2), "xy": (0, 1)}


def strain_tensors(gradient: np.ndarray, material: Material) -> np.ndarray:
    """ε = ½(∇u + ∇uᵀ) from displacement gradients (…, dim, dim), as (…, n_components);
    in 2D with the out-of-plane ε_zz of the material's plane mode."""
    dim = gradient.shape[-1]
    # only the components kept: ½(∂u_i/∂x_j + ∂u_j/∂x_i), the same bits as the whole tensor
    components = [0.5 * (gradient[..., i, j] + gradient[..., j, i]) if max(i, j) < dim else None
                  for i, j in (_INDEX[c] for c in TENSOR_COMPONENTS[dim])]
    if dim == 2:
        lam, mu = lame_parameters(material.E, material.nu)
        in_plane = components[0] + components[1]
        components[2] = (-lam / (lam + 2.0 * mu) * in_plane if material.plane == "stress"
                         else np.zeros_like(in_plane))
    return np.stack(components, axis=-1)


def stress_tensors(strain: np.ndarray, material: Material) -> np.ndarray:
    """σ = λ tr(ε) I + 2μ ε (Hooke), same layout as ``strain`` (…, n_components).

    2D plane stress uses λ* = 2λμ/(λ+2μ) in the plane and σ_zz = 0; plane strain uses the
    3D λ, with σ_zz = λ(ε_xx + ε_yy). 1D: σ = Eε.
    """
    n_components = strain.shape[-1]
    if n_components == 1:
        return material.E * strain
    lam, mu = lame_parameters(material.E, material.nu)
    dim = 2 if n_components == 4 else 3
    stress = 2.0 * mu * strain
    if dim == 2:
        trace = strain[..., 0] + strain[..., 1]  # ε_zz is 0 (strain) or eliminated (stress)
        lam_plane = plane_stress_lambda(lam, mu) if material.plane == "stress" else lam
        stress[..., 0] += lam_plane * trace
        stress[..., 1] += lam_plane * trace
        stress[..., 2] = 0.0 if material.plane == "stress" else lam * trace
    else:
        trace = strain[..., 0] + strain[..., 1] + strain[..., 2]
        stress[..., :3] += lam * trace[..., None]
    return stress


def von_mises(stress: np.ndarray) -> np.ndarray:
    """σ_vM = √(½[(σxx−σyy)² + (σyy−σzz)² + (σzz−σxx)²] + 3(σyz² + σxz² + σxy²)); |σ| in 1D."""
    if stress.shape[-1] == 1:
        return np.abs(stress[..., 0])
    xx, yy, zz = stress[..., 0], stress[..., 1], stress[..., 2]
    shear = stress[..., 3:]
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2)
                   + 3.0 * np.sum(shear**2, axis=-1))


def element_strains(points: np.ndarray, cells: np.ndarray, displacement: np.ndarray,
                    material: Material) -> np.ndarray:
    """The constant strain tensor of each element, (n_cells, n_components)."""
    return strain_tensors(displacement_gradients(points, cells, displacement), material)


def nodal_averages(points: np.ndarray, cells: np.ndarray, values: np.ndarray,
                   n_nodes: int) -> np.ndarray:
    """Σ_T |T| v_T / Σ_T |T| over the elements T around each node, (n_nodes, …).

    ``cells`` may be a subset of the mesh's: a node's average is exact when all of its
    elements are among them; a node in none of them gets NaN.
    """
    return _averaged(_spread(np.abs(signed_measures(points, cells)), cells, n_nodes), values)


def _spread(measures: np.ndarray, cells: np.ndarray, n_nodes: int) -> sp.csr_matrix:
    """The (n_nodes, n_cells) matrix of |T| at (node of T, T): built column by column (each
    element's nodes one column), then transposed into rows; half the time of sorting the
    same entries as a COO matrix at two million cells, and the same matrix."""
    n_cells, n_vertices = cells.shape
    return sp.csc_matrix((np.repeat(measures, n_vertices), cells.ravel(),
                          np.arange(0, n_cells * n_vertices + 1, n_vertices)),
                         shape=(n_nodes, n_cells)).tocsr()


def _averaged(spread: sp.csr_matrix, values: np.ndarray) -> np.ndarray:
    """Σ_T |T| v_T / Σ_T |T| at every node, given ``_spread`` of the cells of ``values``."""
    total = np.asarray(spread.sum(axis=1)).ravel()
    flat = values.reshape(spread.shape[1], -1)
    with np.errstate(invalid="ignore", divide="ignore"):
        averaged = (spread @ flat) / total[:, None]
    return averaged.reshape((spread.shape[0], *values.shape[1:]))


@dataclass(frozen=True)
class ElementGeometry:
    """One mesh's shape-function gradients and measure-weighted averaging, made once for
    the strains and stresses of every displacement on it (each adapter's at a level)."""

    cells: np.ndarray
    gradients: np.ndarray  # G[q, i, e] = ∂N_i/∂x_q (reference.elements)
    spread: sp.csr_matrix  # ``_spread``: |T| at (node of T, T)

    @classmethod
    def of(cls, points: np.ndarray, cells: np.ndarray) -> "ElementGeometry":
        dim, n_cells = points.shape[1], len(cells)
        gradients = np.empty((dim, cells.shape[1], n_cells))
        measures = np.empty(n_cells)

        def on(chunk: slice) -> None:
            gradients_and_measures(points, cells[chunk], out=(gradients[..., chunk],
                                                              measures[chunk]))

        by_chunks(n_cells, on)
        return cls(cells, gradients, _spread(measures, cells, len(points)))

    def displacement_gradients(self, displacement: np.ndarray) -> np.ndarray:
        """∂u_p/∂x_q = Σ_i u_p(node i) ∂N_i/∂x_q per element, (n_cells, dim, dim): the sum
        of ``reference.postprocess.displacement_gradients``, vertex by vertex on
        contiguous columns (the same values, ~5x faster than its einsum at 2e6 cells)."""
        dim, n_vertices = self.gradients.shape[:2]
        gradient = np.empty((len(self.cells), dim, dim))
        columns = [np.ascontiguousarray(displacement[:, p]) for p in range(dim)]

        def on(chunk: slice) -> None:
            vertices = [np.ascontiguousarray(self.cells[chunk, i]) for i in range(n_vertices)]
            shape = self.gradients[:, :, chunk]
            for p in range(dim):
                at_vertex = [columns[p][nodes] for nodes in vertices]
                for q in range(dim):
                    total = at_vertex[0] * shape[q, 0]
                    for i in range(1, n_vertices):
                        total += at_vertex[i] * shape[q, i]
                    gradient[chunk, p, q] = total

        by_chunks(len(self.cells), on)
        return gradient


#: from this many cells the per-element work is split between threads (numpy releases the
#: GIL in its array loops): the gradients of 1.9e6 tets took 0.84-0.99 s in one thread,
#: 0.45-0.57 s in two. Each element's values are computed alone, so the bits are the same.
PARALLEL_MIN_CELLS = 200_000


def by_chunks(n_cells: int, work: Callable[[slice], None]) -> None:
    """``work(chunk)`` over consecutive slices covering range(n_cells): one per core side by
    side from PARALLEL_MIN_CELLS cells, else a single one here."""
    n_chunks = min(os.cpu_count() or 1, max(1, n_cells // PARALLEL_MIN_CELLS))
    bounds = np.linspace(0, n_cells, n_chunks + 1).astype(int)
    chunks = [slice(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:])]
    if len(chunks) == 1:
        work(chunks[0])
        return
    with ThreadPoolExecutor(len(chunks), thread_name_prefix="femcheck-elements") as pool:
        for done in [pool.submit(work, chunk) for chunk in chunks]:
            done.result()  # an error in a chunk is raised here


@dataclass(frozen=True)
class StrainStressFields:
    """ε and σ of one displacement field: per element, averaged at the nodes, von Mises."""

    components: tuple[str, ...]
    element_strain: np.ndarray  # (n_cells, n_components)
    element_stress: np.ndarray
    element_von_mises: np.ndarray  # (n_cells,)
    nodal_strain: np.ndarray  # (n_nodes, n_components)
    nodal_stress: np.ndarray
    nodal_von_mises: np.ndarray  # (n_nodes,): of the averaged stress


def strain_stress_fields(points: np.ndarray, cells: np.ndarray, displacement: np.ndarray,
                         material: Material, geometry: ElementGeometry | None = None
                         ) -> StrainStressFields:
    """Every strain and stress field the reports write, from a nodal displacement
    (``geometry``: the mesh's ``ElementGeometry``, when several fields share it)."""
    geometry = ElementGeometry.of(points, cells) if geometry is None else geometry
    gradient = geometry.displacement_gradients(displacement)
    components = TENSOR_COMPONENTS[points.shape[1]]
    n_cells, n_components = len(cells), len(components)
    # strain | stress side by side: both averaged in one product (each column as alone)
    element = np.empty((n_cells, 2 * n_components))
    element_von_mises = np.empty(n_cells)

    def on(chunk: slice) -> None:
        element[chunk, :n_components] = strain_tensors(gradient[chunk], material)
        element[chunk, n_components:] = stress_tensors(element[chunk, :n_components], material)
        element_von_mises[chunk] = von_mises(element[chunk, n_components:])

    by_chunks(n_cells, on)
    nodal = _averaged(geometry.spread, element)
    nodal_strain, nodal_stress = np.split(nodal, 2, axis=1)
    return StrainStressFields(
        components=components, element_strain=element[:, :n_components],
        element_stress=element[:, n_components:], element_von_mises=element_von_mises,
        nodal_strain=nodal_strain, nodal_stress=nodal_stress,
        nodal_von_mises=von_mises(nodal_stress),
    )


# ParaView reads a 6-component point or cell array as a symmetric tensor in this order
PARAVIEW_TENSOR_ORDER = ("xx", "yy", "zz", "xy", "yz", "xz")


def paraview_tensor(values: np.ndarray, components: tuple[str, ...]) -> np.ndarray:
    """(n, n_components) tensor components as ParaView's (n, 6) symmetric tensor (absent
    components, the out-of-plane shears of 2D, are 0)."""
    tensor = np.zeros((values.shape[0], 6))
    for k, name in enumerate(PARAVIEW_TENSOR_ORDER):
        if name in components:
            tensor[:, k] = values[:, components.index(name)]
    return tensor


def field_arrays(fields: StrainStressFields) -> dict[str, np.ndarray]:
    """The fields as named arrays (the NPZ's keys); ``tensor_components`` names the
    columns of the tensor arrays."""
    return {"tensor_components": np.array(fields.components),
            "element_strain": fields.element_strain, "element_stress": fields.element_stress,
            "element_von_mises": fields.element_von_mises,
            "nodal_strain": fields.nodal_strain, "nodal_stress": fields.nodal_stress,
            "nodal_von_mises": fields.nodal_von_mises}


__all__ = ["PARAVIEW_TENSOR_ORDER", "ElementGeometry", "StrainStressFields", "element_strains",
           "field_arrays", "nodal_averages", "paraview_tensor", "strain_stress_fields",
           "strain_tensors", "stress_tensors", "von_mises"]
