"""Geodetic <-> local east/north/up (ENU) about an origin, via pyproj.

Uses the PROJ pipeline ``+proj=cart`` (geodetic -> ECEF on WGS84) then
``+proj=topocentric`` about the origin's ECEF position (a CRS-to-CRS transformer to a
topocentric frame is not available), the same transform as MATLAB's ``geodetic2enu``
used in the paper (§II-A).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pyproj import Transformer

EARTH_RADIUS_M = 6371000.0          # mean Earth radius (the ensembles' local metric frame)


@dataclass(frozen=True)
class LocalFrame:
    """A local tangent plane: x = east, y = north, z = up, metres, about (lat, lon, h)."""

    lat_deg: float
    lon_deg: float
    height_m: float = 0.0

    @cached_property
    def _pipeline(self) -> Transformer:
        return Transformer.from_pipeline(
            "+proj=pipeline +step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={self.lat_deg!r} +lon_0={self.lon_deg!r} "
            f"+h_0={self.height_m!r}")

    def to_enu(self, lat_deg, lon_deg, height_m=None):
        """Geodetic (deg, deg, m) -> (east, north, up) in metres."""
        lat = np.asarray(lat_deg, dtype=float)
        lon = np.asarray(lon_deg, dtype=float)
        h = np.full_like(lat, self.height_m) if height_m is None else np.asarray(height_m, float)
        e, n, u = self._pipeline.transform(lon, lat, h)
        return np.asarray(e), np.asarray(n), np.asarray(u)

    def to_geodetic(self, east_m, north_m, up_m=None):
        """(east, north, up) in metres -> geodetic (lat deg, lon deg, height m)."""
        e = np.asarray(east_m, dtype=float)
        n = np.asarray(north_m, dtype=float)
        u = np.zeros_like(e) if up_m is None else np.asarray(up_m, float)
        lon, lat, h = self._pipeline.transform(e, n, u, direction="INVERSE")
        return np.asarray(lat), np.asarray(lon), np.asarray(h)


def bearing_to_vector(speed, bearing_deg):
    """Speed and compass bearing (clockwise from north, direction of travel) -> (east, north)."""
    b = np.deg2rad(bearing_deg)
    return speed * np.sin(b), speed * np.cos(b)


def vector_to_bearing(east, north):
    """(east, north) -> speed and bearing of travel in [0, 360) degrees clockwise from north."""
    return np.hypot(east, north), np.mod(np.rad2deg(np.arctan2(east, north)), 360.0)
