"""Object silhouettes rasterised exactly like the CFD geometries (paper §IV-A, Fig. boat-pred)."""

from __future__ import annotations

import numpy as np

from leeway.cfd.geometry import polygon_centroid, rasterise
from leeway.data.catalogue import CatalogueObject, check_polygon


def characteristic_length(polygon: np.ndarray) -> float:
    """Longest chord of a polygon (its largest vertex-to-vertex distance)."""
    d = polygon[:, None, :] - polygon[None, :, :]
    return float(np.sqrt((d ** 2).sum(-1)).max())


def normalised_silhouette(polygon, size_lref: float = 1.0, angle_deg: float = 0.0) -> np.ndarray:
    """Centre a polygon on its area centroid, scale its longest chord to ``size_lref`` and
    rotate it by ``angle_deg`` to the flow (the CFD images' conventions)."""
    pts = np.asarray(polygon, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise ValueError(f"a silhouette is a list of at least 3 (x, y) points, got shape {pts.shape}")
    check_polygon(pts)
    pts = pts - polygon_centroid(pts)
    pts = pts * (size_lref / characteristic_length(pts))
    th = np.deg2rad(angle_deg)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return pts @ rot.T


def object_image(obj: CatalogueObject, size_lref: float = 1.0, angle_deg: float = 0.0,
                 pixels: int = 128, extent: float = 2.5) -> np.ndarray:
    return rasterise(normalised_silhouette(obj.silhouette_m, size_lref, angle_deg), pixels, extent)
