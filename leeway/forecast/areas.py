"""Search areas from an ensemble: per output time, the polygon (lon/lat) of the ensemble's
containment ellipse for a given fraction (:mod:`leeway.containment`)."""

from __future__ import annotations

import numpy as np

from leeway.containment import area_m2, ellipses, outline
from leeway.geo import EARTH_RADIUS_M

LEVELS = (0.5, 0.9)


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
    (M,): the ensemble's Mahalanobis ellipse of :func:`leeway.containment.ellipses` (at least 1 m across)."""
    from shapely.geometry import Polygon
    from shapely.geometry.polygon import orient

    lat0, lon0 = float(np.median(lat)), float(np.median(lon))
    e, n = _local(lat, lon, lat0, lon0)
    region = ellipses(np.stack([e, n], 1)[None], fraction)
    if area_m2(region)[0] < np.pi * 0.25:           # members (nearly) on one point: a disc 1 m across
        region = (region[0], np.eye(2)[None] * 0.25, np.ones(1))
    ee, nn = outline(region)[0].T
    la, lo = _geodetic(ee, nn, lat0, lon0)
    return orient(Polygon(np.stack([lo, la], 1)), 1.0), float(area_m2(region)[0]) / 1e6


def with_areas(res):
    """``res`` (a :class:`leeway.forecast.result.ForecastResult`) with the 50 % and 90 % search areas
    of every output time after the fix."""
    res.areas = [{q: containment(res.lat[k], res.lon[k], q) for q in LEVELS} if k else {} for k in range(len(res.time))]
    return res
