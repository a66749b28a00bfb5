"""The stress studies' plots: one PNG per study, drawn on one axes by a small drawing function."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd


def plot_to_file(path: Path, draw: Callable) -> Path:
    """One figure drawn by ``draw(axes)``, gridded, saved as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 4.5))
    draw(axes)
    axes.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def draw_lines(ax, table: pd.DataFrame, groups: list[str], *, x: str, y: str, xlabel: str,
               ylabel: str, xtransform=None, xlog=False, ylog=False, xname=None) -> None:
    """One line per group of ``groups``: y against (transformed) x, log axes on request."""
    for key, part in table.groupby(groups, sort=False):
        values = part[x].to_numpy(float)
        ax.plot(xtransform(values) if xtransform else values, part[y], "o-",
                label=" ".join(map(str, key if isinstance(key, tuple) else (key,))))
    ax.set_xscale("log" if xlog else "linear")
    ax.set_yscale("log" if ylog else "linear")
    ax.set_xlabel(xname or xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)


def draw_critical_steps(ax, table: pd.DataFrame) -> None:
    """Bars of the bound from ω_max beside the bisected critical step, per level and mass."""
    labels = [f"L{r.level} {r.mass}" for r in table.itertuples()]
    positions = np.arange(len(table))
    ax.bar(positions - 0.2, table["h_bound_omega_max"], 0.4, label="bound from ω_max")
    ax.bar(positions + 0.2, table["h_measured"], 0.4, label="bisected")
    ax.set_xticks(positions, labels)
    ax.set_yscale("log")
    ax.set_ylabel("explicit Euler critical step")
    ax.legend(fontsize=8)


def draw_scale_map(ax, summary: pd.DataFrame) -> None:
    """Each scaled run at (ℓ, E), its marker growing with the log of its largest difference."""
    for case, part in summary.groupby("case", sort=False):
        decades = np.log10(np.maximum(part["max_displacement_diff"], 1e-16) / 1e-16)
        ax.scatter(part["length_scale"], part["E"], s=80 + 40 * decades,
                   alpha=0.5, label=f"{case} (size ∝ log max difference)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("length scale ℓ")
    ax.set_ylabel("Young's modulus E")
    ax.legend(fontsize=7)


def draw_rotation_energies(ax, table: pd.DataFrame) -> None:
    """Strain energy against the rotation angle, one line per dim × law × adapter, log
    scale; energies at or below 1e-40 (exact zeros included) drawn at 1e-40."""
    floor = 1e-40
    for (dim, law, adapter), part in table.groupby(["dim", "law", "adapter"], sort=False):
        ax.plot(part["angle"], np.maximum(part["strain_energy"].abs(), floor),
                "o-" if law == "linear" else "s--", label=f"{dim}D {law} {adapter}")
    linear = table[table["law"] == "linear"]
    linear = linear[linear["dim"] == linear["dim"].min()].drop_duplicates("angle")
    if not linear.empty:  # the same closed form in 2D and 3D
        ax.plot(linear["angle"], linear["expected_energy"], "k:", lw=2,
                label="2(λ+μ)(1 − cos θ)²V")
    bound = table[table["law"] != "linear"].drop_duplicates("dim")
    for row in bound.itertuples():
        ax.axhline(row.round_off_bound, color="grey", lw=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("rigid rotation θ (degrees)")
    ax.set_ylabel("strain energy |U| (grey: round-off bound)")
    ax.legend(fontsize=5, ncol=3)


def draw_compression(ax, table: pd.DataFrame) -> None:
    """Top force against stretch per law and adapter (markers), the closed forms (lines) and
    StVK's analytic peak stretch 1/√3 (dotted)."""
    ok = table[table["status"] == "ok"]
    for (law, adapter), part in ok.groupby(["law", "adapter"], sort=False):
        ax.plot(part["stretch"], part["force"], "o" if law == "stvk" else "s", ms=3,
                label=f"{law} {adapter}")
    for law, part in ok.groupby("law", sort=False):
        first = part[part["adapter"] == part["adapter"].iloc[0]]
        ax.plot(first["stretch"], first["expected_force"], "-", lw=1, label=f"{law} closed form")
    ax.axvline(1.0 / np.sqrt(3.0), color="grey", ls=":", label="s = 1/√3")
    ax.invert_xaxis()
    ax.set_xlabel("stretch s (compression →)")
    ax.set_ylabel("top force P_yy × width")
    ax.legend(fontsize=6, ncol=2)
