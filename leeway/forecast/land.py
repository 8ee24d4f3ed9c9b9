"""Land and domain for the forecast ensemble: the GSHHG coastline (through ``roaring-landmask``, the
mask OpenDrift uses) and the edges of the forcing grids, as one raster of member status codes.

The ensemble cannot call the landmask inside its jitted steps, so before a run the area a member can
reach is rasterised once (:func:`status_grid`): about the fix, as far as the fastest member could
drift (:func:`reach_m`: the largest current plus the largest leeway of the category at the largest
wind, with 6-sigma forcing errors, times the duration, times 1.5), at ~100 m cells or finer (at most
:data:`MAX_CELLS` per axis). A cell's code is :data:`STRANDED` where the GSHHG coastline says land
at its centre, :data:`OUTSIDE` where it lies outside the domain of a resampled projected grid or
outside the raster, else :data:`ACTIVE`; the latitude/longitude range of the gridded fields is
checked exactly (:attr:`StatusGrid.box`), not to a cell.
A member whose step ends in a land cell strands at the coastline crossing (found by bisection along
its step, the first point on land as OpenDrift's ``coastline_action = stranding`` places it) and
stays there; a member whose step would leave the domain stays at its last position inside and is
flagged; neither moves again.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

ACTIVE, STRANDED, OUTSIDE = 0, 1, 2
STATUS_MEANINGS = "active stranded outside_domain"
MAX_CELLS = 1200
FINEST_DEG = 0.0009        # ~100 m: the GSHHG full-resolution coast is not finer than that


@lru_cache(maxsize=1)
def landmask():
    """The GSHHG landmask (roaring-landmask; loaded once per process, ~6 s)."""
    from roaring_landmask import RoaringLandmask

    return RoaringLandmask.new()


def on_land(lat, lon) -> np.ndarray:
    """Whether each point is on land (GSHHG full resolution)."""
    lat = np.atleast_1d(np.asarray(lat, float))
    lon = np.mod(np.atleast_1d(np.asarray(lon, float)) + 180.0, 360.0) - 180.0
    return np.asarray(landmask().contains_many_par(lon.ravel(), lat.ravel()), bool).reshape(lat.shape)


@dataclass(frozen=True)
class StatusGrid:
    """Member status codes on a regular lat/lon raster (cell centres ``lat[0] + i dlat``, ...)."""

    lat: np.ndarray            # (Y,) cell centres
    lon: np.ndarray            # (X,) continuous about the fix
    codes: np.ndarray          # (Y, X) uint8
    box: tuple = (-90.0, 90.0, -np.inf, np.inf)   # the gridded fields' common lat/lon extent (exact edges)

    @property
    def spacing(self) -> tuple[float, float]:
        return float(self.lat[1] - self.lat[0]), float(self.lon[1] - self.lon[0])

    def lookup(self, lat, lon) -> np.ndarray:
        """Codes at points (numpy; the ensemble does the same in JAX)."""
        dlat, dlon = self.spacing
        i = np.rint((np.asarray(lat) - self.lat[0]) / dlat).astype(int)
        j = np.rint((np.asarray(lon) - self.lon[0]) / dlon).astype(int)
        ok = (i >= 0) & (i < len(self.lat)) & (j >= 0) & (j < len(self.lon))
        out = np.full(np.shape(i), OUTSIDE, np.uint8)
        out[ok] = self.codes[i[ok], j[ok]]
        b = self.box
        out[(np.asarray(lat) < b[0]) | (np.asarray(lat) > b[1]) | (np.asarray(lon) < b[2]) | (np.asarray(lon) > b[3])] = OUTSIDE
        return out


def reach_m(forcing, cat, settings, duration_s: float) -> float:
    """A bound on how far any member drifts in ``duration_s`` (metres)."""
    c = np.asarray(cat.coefficients(), float)            # (3, 4): downwind, right, left: slope, offset, std, std
    wind = float(np.max(np.hypot(forcing.wind.u, forcing.wind.v))) + 6 * settings.wind_error_mps * np.sqrt(2)
    cur = float(np.max(np.hypot(forcing.current.u, forcing.current.v))) + 6 * settings.current_error_mps * np.sqrt(2)
    leeway = np.hypot(*(np.abs(row[0]) * wind + np.abs(row[1]) + 6 * (np.abs(row[2]) * wind + np.abs(row[3]))
                        for row in (c[0], np.maximum(np.abs(c[1]), np.abs(c[2])))))
    return 1.5 * (cur + float(leeway)) * duration_s + 2000.0


def status_grid(forcing, lat0: float, lon0: float, reach: float, land: bool = True,
                max_cells: int = MAX_CELLS) -> StatusGrid:
    """The status raster about (lat0, lon0) out to ``reach`` metres (see the module docstring);
    ``forcing`` centred on ``lon0``."""
    from leeway.geo import EARTH_RADIUS_M

    half_lat = np.rad2deg(reach / EARTH_RADIUS_M)
    la_lo, la_hi = max(lat0 - half_lat, -89.99), min(lat0 + half_lat, 89.99)
    widest = np.cos(np.deg2rad(min(max(abs(la_lo), abs(la_hi)), 89.9)))
    half_lon = min(half_lat / max(widest, 1e-3), 179.99)
    ny = int(np.clip(np.ceil((la_hi - la_lo) / FINEST_DEG) + 1, 3, max_cells))
    nx = int(np.clip(np.ceil(2 * half_lon * np.cos(np.deg2rad(lat0)) / FINEST_DEG) + 1, 3, max_cells))
    lat = np.linspace(la_lo, la_hi, ny)
    lon = np.linspace(lon0 - half_lon, lon0 + half_lon, nx)
    codes = np.zeros((ny, nx), np.uint8)
    box = [-90.0, 90.0, -np.inf, np.inf]
    for f in (forcing.wind, forcing.current):
        if not f.gridded:
            continue
        # the lat/lon range is checked exactly against the box (not to a cell); the raster holds the rest
        box[0], box[1] = max(box[0], float(f.lat[0])), min(box[1], float(f.lat[-1]))
        if not f.global_lon:
            box[2], box[3] = max(box[2], float(f.lon[0])), min(box[3], float(f.lon[-1]))
        if f.inside is not None:
            i = np.clip(np.searchsorted(f.lat, lat), 0, len(f.lat) - 1)
            j = np.clip(np.searchsorted(f.lon, lon), 0, len(f.lon) - 1)
            codes[~f.inside[np.ix_(i, j)]] = OUTSIDE
    if land:
        LO, LA = np.meshgrid(lon, lat)
        codes[on_land(LA, LO)] = STRANDED           # land wins: a domain that ends at the coast strands
    return StatusGrid(lat, lon, codes, tuple(box))
