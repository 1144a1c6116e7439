"""Reusable validators for arrays and physical values.

Each raises :class:`~ur5_hd.errors.ConfigError` (a ``ValueError``) naming the key, the
value and what is allowed.
"""

from __future__ import annotations

import numpy as np

from ur5_hd.errors import ConfigError


def as_array(key: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float array of exactly ``shape`` or raise ConfigError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(key, value, f"numbers of shape {shape}") from None
    if arr.shape != shape:
        raise ConfigError(key, value, f"an array of shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(key, value, "finite numbers")
    return arr


def inertia_matrix(key: str, value, *, definite: bool = True) -> np.ndarray:
    """Check a 3x3 inertia: symmetric, positive definite (semi-definite when ``definite``
    is False: a point mass has zero inertia about its centre), principal moments obey the
    triangle inequality (I1 + I2 >= I3 for every permutation)."""
    inertia = as_array(key, value, (3, 3))
    if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
        raise ConfigError(key, value, "a symmetric 3x3 matrix")
    eig = np.linalg.eigvalsh(inertia)
    if eig.min() <= 0 and (definite or eig.min() < -1e-12 * max(1.0, eig.max())):
        kind = "positive definite" if definite else "positive semi-definite"
        raise ConfigError(key, value, f"a {kind} matrix (eigenvalues {eig.tolist()})")
    tol = 1e-12 * eig.max()
    if eig[0] + eig[1] < eig[2] - tol:
        raise ConfigError(
            key, value,
            f"principal moments satisfying the triangle inequality (got {eig.tolist()})")
    return inertia
