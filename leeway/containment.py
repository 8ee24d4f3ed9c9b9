"""Search areas of an ensemble in a local metric frame (metres): for each set of member positions,
the Mahalanobis ellipse (the members' mean and covariance) through the member of rank
``ceil(fraction (M + 1))`` in distance from the mean.

Why an ellipse and that rank: if the true position is exchangeable with the members (the ensemble's
spread is right), it falls inside with probability ``fraction`` whatever the ensemble's shape (the
conformal-prediction argument, up to the estimated mean and covariance). The convex hull of the
``fraction`` nearest members, the first choice here, holds markedly less than ``fraction`` of the
truth: its boundary runs inside the members that span it (measured on Gaussian clouds of 100
members: 36 % and 78 % for nominal 50 % and 90 %; tests/test_calibration.py). A bimodal ensemble
(members on both crosswind sides) gets one larger ellipse, which still holds its share.
"""

from __future__ import annotations

import numpy as np


def ellipses(x: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre (N, 2), covariance (N, 2, 2), squared radius (N,)) of the ``fraction`` areas of each
    set of positions ``x`` (N, M, 2)."""
    x = np.asarray(x, float)
    if x.ndim != 3 or x.shape[-1] != 2 or x.shape[1] < 3:
        raise ValueError(f"expected positions (sets, members >= 3, 2), got {x.shape}")
    if not 0 < fraction < 1:
        raise ValueError(f"containment fraction {fraction} is not in (0, 1)")
    m = x.shape[1]
    centre = x.mean(axis=1)
    d = x - centre[:, None]
    scale = np.maximum(np.einsum("nmi,nmi->n", d, d) / (m - 1), 1e-6)        # keeps degenerate sets invertible
    cov = np.einsum("nmi,nmj->nij", d, d) / (m - 1) + np.eye(2) * 1e-9 * scale[:, None, None] + np.eye(2) * 1e-12
    d2 = mahalanobis2(centre, cov, x)
    k = min(int(np.ceil(fraction * (m + 1))), m)
    return centre, cov, np.sort(d2, axis=1)[:, k - 1]


def mahalanobis2(centre: np.ndarray, cov: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of ``y`` ((N, 2) or (N, M, 2)) from each set's centre."""
    d = (y - centre) if y.ndim == 2 else (y - centre[:, None])
    inv = np.linalg.inv(cov)
    return np.einsum("ni,nij,nj->n", d, inv, d) if y.ndim == 2 else np.einsum("nmi,nij,nmj->nm", d, inv, d)


def inside(area: tuple, y: np.ndarray) -> np.ndarray:
    """(N,) bool: position y (N, 2) lies in (or on) its area."""
    centre, cov, r2 = area
    return mahalanobis2(centre, cov, y) <= r2 * (1 + 1e-12)


def area_m2(area: tuple) -> np.ndarray:
    """(N,) the ellipses' areas, pi r^2 sqrt(det C)."""
    _, cov, r2 = area
    return np.pi * r2 * np.sqrt(np.maximum(np.linalg.det(cov), 0.0))


def outline(area: tuple, n: int = 72) -> np.ndarray:
    """(N, n + 1, 2) closed counter-clockwise polygons of the ellipses (vertices on the boundary)."""
    centre, cov, r2 = area
    w, v = np.linalg.eigh(cov)
    v = v.copy()
    v[..., 1] *= np.where(np.linalg.det(v) < 0, -1.0, 1.0)[:, None]         # a rotation: keeps the turning sense
    a = np.linspace(0, 2 * np.pi, n + 1)
    circle = np.stack([np.cos(a), np.sin(a)], 1)                            # (n + 1, 2)
    axes = v * np.sqrt(np.maximum(w, 0) * r2[:, None])[:, None, :]           # (N, 2, 2): columns scaled
    return centre[:, None] + np.einsum("nij,kj->nki", axes, circle)
