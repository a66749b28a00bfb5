"""When two frameworks disagree, say what the difference looks like.

``diagnose`` takes the difference d = candidate − reference of two displacement fields of
one Problem and tests it against the shapes that the usual set-up mistakes leave behind:

- rigid-body motion (d is a translation plus a rotation): a boundary condition that does
  not hold the body the same way in both codes;
- a uniform scale (candidate ≈ s · reference): a material, thickness or plane-mode
  mismatch, with the factors that plane stress versus plane strain or an ignored
  thickness would produce recognised by name;
- concentration at one boundary group: a load or condition put on the wrong facets;
  given the stiffness matrix K, also where the nodal force difference K·d sits, which
  finds a load distributed differently even when its effect on u spreads over the body;
- a difference that shrinks with h at the discretisation's order (given several levels):
  two consistent but different discretisations, which is not a bug.

Each Finding carries a measure (the fraction of ‖d‖² it explains) and a sentence. All
hypotheses are returned, the ones that hold ("flagged") first, each group ranked by how
much of d it explains; when none holds the verdict is "unexplained".
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg

from femcheck.compare import as_nodal_field
from femcheck.contracts.problem import Problem
from femcheck.contracts.rigid_modes import rigid_body_modes
from femcheck.convergence import observed_order

FindingKind = Literal[
    "identical", "rigid_body", "scale", "boundary", "load", "discretisation", "unexplained"
]

# A fit "explains" d when what it leaves is below this fraction of ‖d‖ (the brief's 5%).
RESIDUAL_FRACTION = 0.05
# A boundary group "carries" d when its layer holds this share of ‖d‖² …
BOUNDARY_SHARE = 0.9
# … while holding at most this share of the nodes (otherwise it is most of the mesh).
BOUNDARY_NODE_SHARE = 0.5
# Prescribed displacements up to this fraction of max ‖u_ref‖ leave a problem force-driven.
FORCE_DRIVEN_PRESCRIBED = 0.05
# Slopes of the level sequence within this band of the expected order count as matching.
ORDER_BAND = 0.25
# A slope below this means the difference does not shrink with refinement.
NO_SHRINK_SLOPE = 0.25


@dataclass(frozen=True)
class Finding:
    """One hypothesis about the difference and how well it fits.

    explained: the fraction of ‖d‖² the hypothesis accounts for (1 − ‖residual‖²/‖d‖²
        for the fits; for a boundary group, the share of ‖d‖² (or of ‖K·d‖² for "load")
        beyond the group's share of the nodes; the R² of the log-log fit for a level
        sequence).
    flagged: whether the hypothesis holds by the thresholds above.
    measure: the numbers behind the sentence (fitted translation, scale, shares, slope…).
    """

    kind: FindingKind
    explained: float
    flagged: bool
    sentence: str
    measure: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Diagnosis:
    """All findings for one candidate/reference pair, flagged first, by ``explained``."""

    findings: tuple[Finding, ...]
    difference_norm: float
    max_relative_difference: float

    @property
    def flagged(self) -> tuple[Finding, ...]:
        """The findings that hold."""
        return tuple(f for f in self.findings if f.flagged)

    @property
    def verdict(self) -> Finding:
        """The best-explaining finding that holds, or the "unexplained" finding."""
        return self.findings[0]

    @property
    def summary(self) -> str:
        """One line for a report: the holding findings' sentences, or the verdict's."""
        flagged = self.flagged
        return "; ".join(f.sentence for f in flagged) if flagged else self.verdict.sentence

    def kinds(self) -> set[str]:
        """The kinds of the flagged findings."""
        return {f.kind for f in self.flagged}


def explained_fraction(residual: np.ndarray, difference: np.ndarray) -> float:
    """1 − ‖residual‖²/‖difference‖², the share of ‖d‖² a fit accounts for."""
    return float(1.0 - np.sum(residual**2) / np.sum(difference**2))


def fits_closely(residual: np.ndarray, difference: np.ndarray) -> bool:
    """Whether a fit leaves less than RESIDUAL_FRACTION of ‖d‖."""
    return bool(np.linalg.norm(residual) < RESIDUAL_FRACTION * np.linalg.norm(difference))


def rigid_body_finding(points: np.ndarray, d: np.ndarray) -> Finding:
    """Least-squares fit of d by the rigid-body modes."""
    dim = points.shape[1]
    modes = rigid_body_modes(points)
    coefficients, *_ = np.linalg.lstsq(modes, d.ravel(), rcond=None)
    residual = d.ravel() - modes @ coefficients
    translation = coefficients[:dim]
    rotation = coefficients[dim:]
    measure = {"translation": translation.tolist(), "rotation": rotation.tolist(),
               "residual_fraction": float(np.linalg.norm(residual) / np.linalg.norm(d))}
    rotation_text = (
        f", rotation {format_vector(rotation)} rad about the centroid" if rotation.size else ""
    )
    flagged = fits_closely(residual, d)
    explained = explained_fraction(residual, d)
    if flagged:
        sentence = (f"rigid-body motion: translation {format_vector(translation)}{rotation_text} "
                    "(the body is held differently: a boundary-condition mismatch)")
    else:
        sentence = (f"not rigid-body motion: the best rigid fit explains {percent(explained)} "
                    "of ‖d‖²")
    return Finding(
        kind="rigid_body",
        explained=explained,
        flagged=flagged,
        sentence=sentence,
        measure=measure,
    )


def prescribed_fraction(problem: Problem, reference: np.ndarray) -> float:
    """The largest prescribed nodal displacement over the largest reference displacement."""
    largest = 0.0
    for condition in problem.dirichlet:
        if condition.values is None:
            continue
        nodes = problem.mesh.boundary_nodes(condition.boundary)
        values = np.asarray(condition.values, dtype=float)[np.ix_(nodes, condition.components)]
        largest = max(largest, float(np.abs(values).max(initial=0.0)))
    scale = float(np.linalg.norm(reference, axis=1).max())
    return largest / scale if scale > 0 else 0.0


def named_scale_factors(problem: Problem, reference: np.ndarray) -> dict[str, float]:
    """Scale factors that a known set-up mistake would produce, by the mistake's name.

    Plane strain vs plane stress: plane strain is plane stress with E' = E/(1−ν²) and
    ν' = ν/(1−ν), so for loads that are forces (no prescribed non-zero displacement) in
    bending or uniaxial stress, where E' dominates, u_strain ≈ (1−ν²) u_stress. (For stubby
    bodies ν' matters too and the difference is no longer a uniform scale.) "Force-driven"
    allows prescribed displacements up to FORCE_DRIVEN_PRESCRIBED of the response, such as
    the small exact values a weakly clamped cantilever prescribes at its support. A
    thickness h that one code ignores (or applies twice) scales a force-loaded 2D problem
    by h or 1/h.
    """
    factors: dict[str, float] = {}
    force_driven = prescribed_fraction(problem, reference) <= FORCE_DRIVEN_PRESCRIBED
    if problem.dim == 2 and force_driven:
        nu = problem.material.nu
        factors["plane strain vs plane stress (candidate plane strain)"] = 1.0 - nu**2
        factors["plane stress vs plane strain (candidate plane stress)"] = 1.0 / (1.0 - nu**2)
        h = problem.material.thickness
        if h != 1.0:
            factors["thickness h applied by the reference only"] = h
            factors["thickness h applied by the candidate only"] = 1.0 / h
    factors["sign flip"] = -1.0
    return factors


def match_tolerance(problem: Problem) -> float:
    """How close s must be to a named factor: 2%, or less when 1−ν² is itself near 1.

    ν also enters through the Poisson coupling, so the plane-mode ratio is not exactly
    1−ν²; 2% covers that for beams, and a quarter of ν² keeps 1−ν² distinguishable from 1.
    """
    return min(0.02, 0.25 * problem.material.nu**2) if problem.material.nu > 0 else 0.02


def scale_finding(problem: Problem, candidate: np.ndarray, reference: np.ndarray,
                  d: np.ndarray) -> Finding:
    """Least-squares fit of candidate ≈ s · reference, naming s when a mistake explains it."""
    norm_reference = float(np.sum(reference**2))
    if norm_reference == 0.0:
        return Finding("scale", 0.0, False, "uniform scale: the reference field is zero",
                       {"scale": None})
    s = float(np.sum(candidate * reference) / norm_reference)
    residual = candidate - s * reference
    flagged = fits_closely(residual, d)
    tolerance = match_tolerance(problem)
    names = [name for name, factor in named_scale_factors(problem, reference).items()
             if abs(s - factor) <= tolerance * abs(factor)]
    explained = explained_fraction(residual, d)
    if not flagged:
        sentence = (f"not a uniform scale: the best s = {s:.6g} explains {percent(explained)} "
                    "of ‖d‖²")
    elif names:
        sentence = f"uniform scale s = {s:.6g}: looks like " + " or ".join(names)
    else:
        sentence = (f"uniform scale s = {s:.6g}: material or thickness scaling (a ratio of E "
                    "or of h between the runs)")
    return Finding(
        kind="scale",
        explained=explained,
        flagged=flagged,
        sentence=sentence,
        measure={"scale": s, "named": names,
                 "residual_fraction": float(np.linalg.norm(residual) / np.linalg.norm(d))},
    )


def boundary_layer_nodes(cells: np.ndarray, group_nodes: np.ndarray) -> np.ndarray:
    """The nodes of every cell that touches the group: the group plus one element layer."""
    touching = np.isin(cells, group_nodes).any(axis=1)
    return np.union1d(group_nodes, cells[touching].ravel())


def boundary_findings(problem: Problem, d: np.ndarray) -> list[Finding]:
    """For each boundary group, the share of ‖d‖² carried by its one-element layer.

    ``explained`` is the share beyond what an evenly spread difference would put there,
    (share − node share)/(1 − node share): 1 when the layer carries all of d, about 0 for
    noise.
    """
    nodal_energy = np.sum(d**2, axis=1)
    total = float(nodal_energy.sum())
    findings = []
    for name in problem.mesh.boundaries:
        layer = boundary_layer_nodes(problem.mesh.cells, problem.mesh.boundary_nodes(name))
        share = float(nodal_energy[layer].sum() / total)
        node_share = layer.size / problem.mesh.n_nodes
        excess = (share - node_share) / (1.0 - node_share) if node_share < 1.0 else 0.0
        flagged = share >= BOUNDARY_SHARE and node_share <= BOUNDARY_NODE_SHARE
        where = f"{percent(share)} of ‖d‖² on {percent(node_share)} of the nodes"
        findings.append(Finding(
            kind="boundary",
            explained=max(excess, 0.0),
            flagged=flagged,
            sentence=(
                f"difference concentrated at group {name!r}: {where} (load or condition on "
                "the wrong facets)" if flagged
                else f"not concentrated at group {name!r}: {where}"
            ),
            measure={"group": name, "share": share, "node_share": node_share},
        ))
    return findings


def load_findings(problem: Problem, stiffness: sp.spmatrix, reference: np.ndarray,
                  d: np.ndarray) -> list[Finding]:
    """Where the nodal force difference Δf = K·d sits, by boundary group.

    With one K for both fields, Δf is the difference of the applied loads (free dofs) and
    of the reactions (fixed dofs): a load put elsewhere shows up exactly where it went,
    though its effect on u spreads. Nothing is reported when Δf vanishes (d is rigid) or
    is a multiple of the reference forces K·u_ref (a material or scale difference).
    """
    force_difference = (stiffness @ d.ravel()).reshape(d.shape)
    reference_force = (stiffness @ reference.ravel()).reshape(d.shape)
    size = np.linalg.norm(force_difference)
    if size <= 1e-10 * scipy.sparse.linalg.norm(stiffness, np.inf) * np.linalg.norm(d):
        return []
    norm_reference = np.sum(reference_force**2)
    if norm_reference > 0.0:
        c = np.sum(force_difference * reference_force) / norm_reference
        if fits_closely(force_difference - c * reference_force, force_difference):
            return []
    nodal = np.sum(force_difference**2, axis=1)
    findings = []
    for name in problem.mesh.boundaries:
        nodes = problem.mesh.boundary_nodes(name)
        share, node_share = float(nodal[nodes].sum() / nodal.sum()), nodes.size / nodal.size
        flagged = share >= BOUNDARY_SHARE and node_share <= BOUNDARY_NODE_SHARE
        where = f"{percent(share)} of ‖K·d‖² on {percent(node_share)} of the nodes"
        findings.append(Finding(
            kind="load",
            explained=max((share - node_share) / (1.0 - node_share), 0.0),
            flagged=flagged,
            sentence=(f"nodal force difference K·d concentrated at group {name!r}: {where} "
                      "(a load on the wrong facets or distributed differently)" if flagged
                      else f"force difference not concentrated at group {name!r}: {where}"),
            measure={"group": name, "share": share, "node_share": node_share},
        ))
    return findings


def overruled(finding: Finding) -> Finding:
    """A scale finding set aside by a localised force difference."""
    return replace(finding, flagged=False, sentence=(
        f"{finding.sentence}; set aside: the force difference K·d is localised, not a "
        "multiple of the reference forces"))


def level_finding(levels: Sequence[tuple[float, float]], expected_order: float) -> Finding:
    """How the max relative difference behaves over mesh levels (h, difference)."""
    h = np.array([level[0] for level in levels], dtype=float)
    difference = np.array([level[1] for level in levels], dtype=float)
    if h.size < 3:
        return Finding("discretisation", 0.0, False,
                       f"level sequence: {h.size} level(s) given, three are needed for a trend",
                       {"levels": h.size})
    if np.any(difference <= 0.0):
        return Finding("discretisation", 0.0, False,
                       "level sequence: the difference vanishes on some level",
                       {"levels": h.size})
    slope = observed_order(h, difference)
    fit = np.polyval(np.polyfit(np.log(h), np.log(difference), 1), np.log(h))
    spread = np.sum((np.log(difference) - np.log(difference).mean()) ** 2)
    r_squared = float(1.0 - np.sum((np.log(difference) - fit) ** 2) / spread) if spread > 0 else 0.0
    matches = abs(slope - expected_order) <= ORDER_BAND and r_squared >= 0.9
    if matches:
        sentence = (f"shrinks with h at order {slope:.2f} (expected {expected_order:g}): two "
                    "consistent but different discretisations")
    elif slope < NO_SHRINK_SLOPE:
        sentence = (f"does not shrink with refinement (slope {slope:.2f}): a modelling "
                    "difference, not discretisation")
    else:
        sentence = (f"shrinks with h at order {slope:.2f}, not the expected {expected_order:g} "
                    f"(fit R² = {r_squared:.2f})")
    return Finding("discretisation", r_squared if matches else 0.0, matches, sentence,
                   {"slope": slope, "r_squared": r_squared, "expected_order": expected_order})


def percent(fraction: float) -> str:
    """A fraction as a percentage with one decimal."""
    return f"{100 * fraction:.1f}%"


def format_vector(values: np.ndarray) -> str:
    """A short readable vector (a scalar stays a scalar)."""
    values = np.atleast_1d(values)
    text = ", ".join(f"{v:.4g}" for v in values)
    return text if values.size == 1 else f"({text})"


def diagnose(
    problem: Problem,
    candidate_u: np.ndarray,
    reference_u: np.ndarray,
    *,
    levels: Sequence[tuple[float, float]] | None = None,
    expected_order: float = 2.0,
    stiffness: sp.spmatrix | None = None,
) -> Diagnosis:
    """Findings about d = candidate_u − reference_u, the holding ones first.

    levels: optional (h, max relative difference) over mesh levels, for the
    discretisation test; expected_order is the order two consistent discretisations'
    difference shrinks at (2 for P1 nodal displacements).
    stiffness: optionally the (n_nodes·dim)² stiffness matrix of the reference
    discretisation, dofs node-major (node·dim + component), unconstrained; enables the
    force-difference test (``load_findings``).
    """
    shape = (problem.mesh.n_nodes, problem.dim)
    candidate = as_nodal_field(candidate_u, "candidate displacement")
    reference = as_nodal_field(reference_u, "reference displacement")
    for name, field_ in (("candidate", candidate), ("reference", reference)):
        if field_.shape != shape:
            raise ValueError(
                f"{name} displacement has shape {field_.shape}, the problem needs {shape}")
    d = candidate - reference
    norm_d = float(np.linalg.norm(d))
    scale = float(np.linalg.norm(reference, axis=1).max())
    max_relative = float(np.linalg.norm(d, axis=1).max() / scale) if scale > 0 else float(
        np.linalg.norm(d, axis=1).max())
    if max_relative <= 64 * np.finfo(float).eps:
        identical = Finding("identical", 1.0, True,
                            f"no difference beyond round-off (max {max_relative:.2g} of "
                            "max |u_ref|)",
                            {"max_relative": max_relative})
        return Diagnosis((identical,), norm_d, max_relative)

    findings = [rigid_body_finding(problem.mesh.points, d),
                scale_finding(problem, candidate, reference, d),
                *boundary_findings(problem, d)]
    if stiffness is not None:
        if stiffness.shape != (d.size, d.size):
            raise ValueError(
                f"stiffness has shape {stiffness.shape}, the problem has {d.size} dofs")
        loads = load_findings(problem, stiffness, reference, d)
        if any(f.flagged for f in loads):
            # A material or thickness scale changes K·u in proportion to the reference
            # forces; a localised force difference rules it out, however well s fits.
            findings = [overruled(f) if f.kind == "scale" and f.flagged else f for f in findings]
        findings += loads
    if levels is not None:
        findings.append(level_finding(levels, expected_order))
    findings.sort(key=lambda f: (not f.flagged, -f.explained))
    if not findings[0].flagged:
        tried = "; ".join(f"{f.kind} {percent(max(f.explained, 0.0))}" for f in findings[:3])
        unexplained = Finding(
            "unexplained", 0.0, False,
            f"unexplained: max difference {max_relative:.3g} of max |u_ref| fits none of the "
            f"known patterns (best: {tried})",
            {"max_relative": max_relative},
        )
        findings.insert(0, unexplained)
    return Diagnosis(tuple(findings), norm_d, max_relative)


__all__ = ["Diagnosis", "Finding", "diagnose"]
