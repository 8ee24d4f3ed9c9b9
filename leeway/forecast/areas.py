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


def stranding_segments(lat: np.ndarray, lon: np.ndarray, t_strand: np.ndarray, members: int,
                       link_km: float = 1.0) -> list[dict]:
    """The stretches of coast where members stranded: stranded positions (S,) grouped into
    connected cells of ``link_km`` (8-neighbours; a stretch is cut where no member stranded for a
    cell's width), largest first. Each: its end points along the stretch (the extremes of its
    principal axis), length, centre (median), the distinct stranded positions (to 1e-5 degrees),
    members and share of the ensemble, and the first and
    median stranding time (POSIX s of the output time at which each member was first stranded)."""
    from scipy import ndimage

    lat, lon, t_strand = (np.asarray(a, float) for a in (lat, lon, t_strand))
    if lat.size == 0:
        return []
    lat0, lon0 = float(np.median(lat)), float(np.median(lon))
    e, n = _local(lat, lon, lat0, lon0)
    cell = link_km * 1e3
    ix, iy = np.floor(e / cell).astype(int), np.floor(n / cell).astype(int)
    ix, iy = ix - ix.min(), iy - iy.min()
    grid = np.zeros((iy.max() + 1, ix.max() + 1), bool)
    grid[iy, ix] = True
    labels, count = ndimage.label(grid, structure=np.ones((3, 3)))
    which = labels[iy, ix]
    out = []
    for k in range(1, count + 1):
        sel = which == k
        pts = np.stack([e[sel], n[sel]], 1)
        centre = np.median(pts, axis=0)
        if len(pts) > 1 and np.ptp(pts, axis=0).max() > 0:
            axis = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)[2][0]
            s = (pts - pts.mean(axis=0)) @ axis
            ends = pts[[int(np.argmin(s)), int(np.argmax(s))]]
        else:
            ends = pts[[0, 0]]
        la, lo = _geodetic(np.r_[ends[:, 0], centre[0]], np.r_[ends[:, 1], centre[1]], lat0, lon0)
        where = np.unique(np.round(np.stack([lat[sel], lon[sel]], 1), 5), axis=0)
        out.append({"members": int(sel.sum()), "share": float(sel.sum() / members),
                    "positions": [(float(a), float(b)) for a, b in where],
                    "start": (float(la[0]), float(lo[0])), "end": (float(la[1]), float(lo[1])),
                    "centre": (float(la[2]), float(lo[2])), "length_km": float(np.hypot(*(ends[1] - ends[0])) / 1e3),
                    "first_s": float(np.min(t_strand[sel])), "median_s": float(np.median(t_strand[sel]))})
    return sorted(out, key=lambda d: -d["members"])
