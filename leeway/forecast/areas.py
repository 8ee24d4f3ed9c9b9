"""Search areas from an ensemble: per output time, the smallest convex polygons that hold a given
fraction of the members nearest the ensemble's centre (Mahalanobis distance about the median)."""

from __future__ import annotations

import numpy as np

from leeway.forecast.ensemble import EARTH_RADIUS_M


def _local(lat, lon, lat0, lon0):
    """East/north metres about (lat0, lon0), equirectangular (errors << the areas at SAR scales)."""
    n = np.deg2rad(lat - lat0) * EARTH_RADIUS_M
    e = np.deg2rad(lon - lon0) * EARTH_RADIUS_M * np.cos(np.deg2rad(lat0))
    return e, n


def _geodetic(e, n, lat0, lon0):
    lat = lat0 + np.rad2deg(n / EARTH_RADIUS_M)
    lon = lon0 + np.rad2deg(e / (EARTH_RADIUS_M * np.cos(np.deg2rad(lat0))))
    return lat, lon


def containment(lat: np.ndarray, lon: np.ndarray, fraction: float):
    """(polygon in lon/lat as a shapely Polygon, its area in km2) holding ``fraction`` of the members
    (M,) nearest the median; a point spread too small for a polygon gives a tiny square."""
    from shapely.geometry import MultiPoint, Polygon
    from shapely.geometry.polygon import orient

    lat0, lon0 = float(np.median(lat)), float(np.median(lon))
    e, n = _local(lat, lon, lat0, lon0)
    x = np.stack([e, n], 1)
    cov = np.cov(x.T) + np.eye(2) * 1e-6
    d2 = np.einsum("ij,jk,ik->i", x, np.linalg.inv(cov), x)
    keep = x[d2 <= np.quantile(d2, fraction)]
    hull = MultiPoint([tuple(p) for p in keep]).convex_hull
    if not isinstance(hull, Polygon) or hull.area < 1.0:
        hull = MultiPoint([tuple(p) for p in keep]).buffer(1.0, quad_segs=1).convex_hull
    ee, nn = np.asarray(hull.exterior.coords).T
    la, lo = _geodetic(ee, nn, lat0, lon0)
    return orient(Polygon(np.stack([lo, la], 1)), 1.0), hull.area / 1e6
