"""Each framework's trajectory of each scene against the oracle's, under the same integrator."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from femcheck.adapters.matrices import assemble_matrices
from femcheck.reference.dynamics import Trajectory

from .matrix_comparison import FRAMEWORKS
from .scenes import SCENES, Scene


def compare_trajectories(mine: Trajectory, theirs: Trajectory, probe: str) -> dict[str, float]:
    """Max-over-time differences: the probe relative to its largest |value|, the energies
    (T + U, the dissipation D) relative to the largest mechanical energy."""
    scale = float(np.abs(theirs.probes[probe]).max())
    energy_scale = float(np.abs(theirs.energy).max())
    return {
        "probe_max": scale,
        "probe_difference": float(np.abs(mine.probes[probe] - theirs.probes[probe]).max()) / scale,
        "energy_max": energy_scale,
        "energy_difference": float(np.abs(mine.energy - theirs.energy).max()) / energy_scale,
        "dissipation_difference":
            float(np.abs(mine.dissipated - theirs.dissipated).max()) / energy_scale,
        "balance_drift": float(np.abs(mine.balance - mine.balance[0]).max()) / energy_scale,
    }


def trajectory_comparison(scenes: tuple[str | Scene, ...] = tuple(SCENES),
                          frameworks: tuple[str, ...] = FRAMEWORKS) -> pd.DataFrame:
    """Each framework's trajectory against the oracle's matrices' under the same integrator.

    ``scenes``: names of built-in ``SCENES``, or Scene objects (a case file's).

    The row of framework "reference" compares ``simulate_matrices`` on the oracle's matrices
    with the oracle's own ``reference.dynamics.simulate`` (against = "simulate"): it shows
    the loop is the oracle's integrator.
    """
    rows = []
    for item in scenes:
        scene = item if isinstance(item, Scene) else SCENES[item]()
        baseline = scene.simulate(assemble_matrices("reference", scene.problem, scene.damping))
        tolerance = scene.tolerance()
        for name in frameworks:
            start = time.perf_counter()
            if name == "reference":
                mine, theirs, against = baseline, scene.simulate_reference(), "simulate"
            else:
                matrices = assemble_matrices(name, scene.problem, scene.damping)
                mine, theirs, against = scene.simulate(matrices), baseline, "reference"
            differences = compare_trajectories(mine, theirs, scene.probe)
            worst = max(differences[key] for key in
                        ("probe_difference", "energy_difference", "dissipation_difference"))
            rows.append({"case": scene.name, "level": scene.problem.level, "framework": name,
                         "against": against, "n_dofs": scene.problem.n_dofs,
                         "n_steps": len(mine.times) - 1, "method": scene.method,
                         "mass": scene.mass, "probe": scene.probe, **differences,
                         "tolerance": tolerance, "agrees": worst <= tolerance,
                         "seconds": time.perf_counter() - start})
    return pd.DataFrame(rows)
