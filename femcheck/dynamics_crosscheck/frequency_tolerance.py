"""How far two correct codes' natural frequencies may differ: the eigenproblem's round-off.

A frequency is ω² = φᵀKφ / φᵀMφ; if every entry of K and M moves by one rounding unit,
ω moves by ``rounding_sensitivity``. Two assemblies, or two eigen solvers, are allowed
twice that (``frequency_tolerance``), never below ``FREQUENCY_FLOOR``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femcheck.contracts.problem import Problem

#: Floor of the frequency tolerance: an eigenproblem solved to round-off by two codes.
FREQUENCY_FLOOR = 1e-10


def quadratic_form_rounding(A: sp.spmatrix, x: np.ndarray) -> float:
    """ε |x|ᵀ|A||x| / |xᵀAx|: the relative change of xᵀAx if every entry of A moves by one
    rounding unit ε (first order). Large when xᵀAx is a small difference of large terms."""
    x = np.asarray(x, dtype=float).ravel()
    value = abs(float(x @ (A @ x)))
    bound = float(np.abs(x) @ (abs(A) @ np.abs(x)))
    return np.finfo(float).eps * bound / value if value > 0 else 0.0


def rounding_sensitivity(problem: Problem, n_modes: int = 3, mass: str = "consistent"
                         ) -> np.ndarray:
    """|δω/ω| per mode if every entry of K and M moves by one rounding unit:
    ½(ε|φ|ᵀ|K||φ|/ω² + ε|φ|ᵀ|M||φ|) for M-orthonormal φ (as ω² = φᵀKφ / φᵀMφ).

    A slender beam's bending energy φᵀKφ is a small difference of large element terms, so
    two correct assemblies, rounded differently, legitimately give lowest ω that differ by
    about this much; so do two correct eigen solvers on the same matrices (a factorisation
    is backward stable: its error acts like a perturbation of K's entries of that size).
    """
    from femcheck.reference.dynamics import dynamic_system
    from femcheck.reference.modes import natural_frequencies

    modes = natural_frequencies(problem, n_modes, mass)
    system = dynamic_system(problem, mass)
    shapes = modes.shapes.reshape(n_modes, -1)
    return np.array([0.5 * (quadratic_form_rounding(system.K, phi)
                            + quadratic_form_rounding(system.M, phi)) for phi in shapes])


def frequency_tolerance(problem: Problem, n_modes: int = 3, mass: str = "consistent"
                        ) -> np.ndarray:
    """max(1e-10, 2·sensitivity) per mode: the assembly's rounding and the eigen solver's
    backward error each contribute up to one ``rounding_sensitivity``."""
    return np.maximum(FREQUENCY_FLOOR, 2.0 * rounding_sensitivity(problem, n_modes, mass))
