"""Search areas from an ensemble: per output time, the polygon (lon/lat) of the containment ellipse
of the members afloat for a given fraction (:mod:`leeway.containment`), clipped to the sea where the
forecast has land; and the stretches of coast the stranded members reached."""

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


MIN_AFLOAT = 3             # fewer members afloat than this: the area of all of them (the coast to search)
LAND_CELLS = 200           # the land raster under an area: at most this many cells per axis ...
LAND_CELL_M = 100.0        # ... and no finer than GSHHG's full resolution


def containment(lat: np.ndarray, lon: np.ndarray, fraction: float, sea: bool = False):
    """(polygon in lon/lat as a shapely geometry, its area in km2) holding ``fraction`` of the members
    (M,): the ensemble's Mahalanobis ellipse of :func:`leeway.containment.ellipses` (at least 1 m across);
    with ``sea``, the ellipse less the GSHHG land under it (a Polygon with holes or a MultiPolygon)
    and its km2 of sea only."""
    return _containment(lat, lon, (fraction,), sea)[fraction]


def _containment(lat, lon, fractions, sea):
    import shapely
    from shapely.geometry import MultiPolygon, Polygon
    from shapely.geometry.polygon import orient

    lat0, lon0 = float(np.median(lat)), float(np.median(lon))
    e, n = _local(lat, lon, lat0, lon0)
    regions, polys = {}, {}
    for q in fractions:
        region = ellipses(np.stack([e, n], 1)[None], q)
        if area_m2(region)[0] < np.pi * 0.25:           # members (nearly) on one point: a disc 1 m across
            region = (region[0], np.eye(2)[None] * 0.25, np.ones(1))
        regions[q], polys[q] = region, Polygon(outline(region)[0])
    land = _land_under(polys[max(fractions)].bounds, lat0, lon0) if sea else None
    out = {}
    for q in fractions:
        km2, geom = float(area_m2(regions[q])[0]) / 1e6, polys[q]
        if land is not None and geom.intersects(land):
            sea_part = geom.difference(land)
            km2 *= sea_part.area / geom.area               # the exact ellipse's km2 times its share at sea
            geom = sea_part
        geom = shapely.transform(geom, lambda xy: np.stack(_geodetic(xy[:, 0], xy[:, 1], lat0, lon0)[::-1], 1))
        if geom.geom_type == "MultiPolygon":
            geom = MultiPolygon([orient(g, 1.0) for g in geom.geoms])
        elif geom.geom_type != "Polygon":              # a sliver cut to lines and points by the land: its polygons
            geom = MultiPolygon([orient(g, 1.0) for g in getattr(geom, "geoms", []) if g.geom_type == "Polygon"])
        out[q] = (orient(geom, 1.0) if geom.geom_type == "Polygon" else geom, km2)
    return out


def _land_under(bounds, lat0, lon0):
    """The GSHHG land inside ``bounds`` (local east/north metres about lat0, lon0) as a shapely
    geometry in the same metres, from a raster of at most LAND_CELLS cells per axis (None: no land)."""
    from shapely import box, union_all

    from leeway.forecast.land import on_land

    e0, n0, e1, n1 = bounds
    pad = 0.02 * max(e1 - e0, n1 - n0, 1.0)
    e0, n0, e1, n1 = e0 - pad, n0 - pad, e1 + pad, n1 + pad
    nx = int(np.clip(np.ceil((e1 - e0) / LAND_CELL_M), 8, LAND_CELLS))
    ny = int(np.clip(np.ceil((n1 - n0) / LAND_CELL_M), 8, LAND_CELLS))
    de, dn = (e1 - e0) / nx, (n1 - n0) / ny
    E, N = np.meshgrid(e0 + (np.arange(nx) + 0.5) * de, n0 + (np.arange(ny) + 0.5) * dn)
    la, lo = _geodetic(E, N, lat0, lon0)
    wet = ~on_land(la, lo)
    if wet.all():
        return None
    boxes = []
    for i, row in enumerate(~wet):                  # each row's runs of land cells as one box
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            boxes.append(box(e0 + a * de, n0 + i * dn, e0 + b * de, n0 + (i + 1) * dn))
    return union_all(boxes).simplify(0.5 * max(de, dn))    # the raster's stairs cut to diagonals


def with_areas(res, sea: bool = False):
    """``res`` (a :class:`leeway.forecast.result.ForecastResult`) with the 50 % and 90 % search areas
    of every output time after the fix: from the members still afloat (stranded ones left out; all of
    them where fewer than :data:`MIN_AFLOAT` are afloat, marking the coast to search), and with
    ``sea`` (the forecast's land on) clipped to the sea, their km2 the sea's."""
    from leeway.forecast.land import STRANDED

    res.areas, res.area_basis = [{}], [""]
    for k in range(1, len(res.time)):
        afloat = res.status[k] != STRANDED
        if afloat.sum() >= MIN_AFLOAT:
            basis = f"{int(afloat.sum())} members afloat" + (", sea only" if sea else "")
            res.areas.append(_containment(res.lat[k, afloat], res.lon[k, afloat], LEVELS, sea))
        else:
            basis = f"all {res.members} members (only {int(afloat.sum())} afloat: the coast to search)"
            res.areas.append(_containment(res.lat[k], res.lon[k], LEVELS, False))
        res.area_basis.append(basis)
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
