"""The forcing a drift model reads: a horizontal vector field (wind at 10 m, or the surface current)
on a (time, lat, lon) grid, and the pair of them. The bottom of the forcing layer: the readers of
the products (:mod:`leeway.data.readers.products`) and of the series (:mod:`leeway.data.readers.forcing`) make these,
and import this module; it imports neither."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from leeway.errors import UsageError
from leeway.wind import power_law

MAX_SITE_DISTANCE_M = 100e3     # a one-cell field stands for the fix's area if it is this close


@dataclass(frozen=True)
class Field:
    """A horizontal vector field (east, north; m/s) on a (time, lat, lon) grid."""

    what: str                  # "wind" (10 m) or "current"
    source: str
    time: np.ndarray           # POSIX seconds, increasing
    lat: np.ndarray            # degrees north, increasing (one value: uniform in space)
    lon: np.ndarray            # degrees east, increasing (-180..180 as read; about the fix once centred)
    u: np.ndarray              # (T, Y, X)
    v: np.ndarray
    land: np.ndarray | None = None      # (Y, X) the product's own land (NaN/fill cells, filled from the sea)
    inside: np.ndarray | None = None    # (Y, X) False where a resampled projected grid has no data
    global_lon: bool = False            # the longitudes go round the globe
    note: str = ""                      # what was read: variables, level, rotation, resampling
    site: tuple | None = None           # (lat, lon) of a one-cell grid: a point series with a known place
    fallback: bool = False              # no file supplied it: a stated constant (leeway.data.readers.forcing.constant_field)

    @property
    def gridded(self) -> bool:
        return len(self.lat) > 1 or len(self.lon) > 1

    def centred(self, lon0: float) -> Field:
        """The same field with longitudes continuous about ``lon0`` (lon0 - 180 .. lon0 + 180), a
        global grid wrapped one cell past each end, so that a member crossing the seam or the
        antimeridian keeps interpolating."""
        if not self.gridded:
            return self
        lo, idx = normalise_lon(self.lon, lon0)
        pick = lambda a: None if a is None else a[..., idx]
        u, v, land, inside = pick(self.u), pick(self.v), pick(self.land), pick(self.inside)
        if self.global_lon:
            wrap = lambda a: None if a is None else np.concatenate([a[..., -1:], a, a[..., :1]], axis=-1)
            lo = np.concatenate([[lo[-1] - 360.0], lo, [lo[0] + 360.0]])
            u, v, land, inside = wrap(u), wrap(v), wrap(land), wrap(inside)
        return replace(self, lon=lo, u=u, v=v, land=land, inside=inside)

    def extent(self) -> str:
        from leeway.utc import format_utc

        span = f"{format_utc(self.time[0], 0)} .. {format_utc(self.time[-1], 0)}"
        if not self.gridded:
            return f"{self.what} {self.source}: point series, {span}"
        lon = "all longitudes" if self.global_lon else f"{self.lon[0]:.3f} .. {self.lon[-1]:.3f} E"
        return (f"{self.what} {self.source}: {self.lat[0]:.3f} .. {self.lat[-1]:.3f} N, {lon}, {span}"
                + (f" ({self.note})" if self.note else ""))

    def check_covers(self, t0: float, t1: float, lat: float, lon: float) -> None:
        """Refuse a forecast window or last fix the field does not cover (on a centred field)."""
        from leeway.utc import format_utc

        if not (self.time[0] <= t0 + 1e-6 and self.time[-1] >= t1 - 1e-6):
            raise UsageError(f"{self.source}: the {self.what} forecast covers {format_utc(self.time[0], 0)} .. "
                             f"{format_utc(self.time[-1], 0)}, not the forecast window {format_utc(t0, 0)} .. "
                             f"{format_utc(t1, 0)}")
        if not self.gridded:
            if self.site is not None:
                from leeway.geo import EARTH_RADIUS_M

                k = np.cos(np.deg2rad(lat))
                d = EARTH_RADIUS_M * np.deg2rad(np.hypot(self.site[0] - lat,
                                                         k * (np.mod(self.site[1] - lon + 180, 360) - 180)))
                if d > MAX_SITE_DISTANCE_M:
                    raise UsageError(f"{self.source}: a single-cell {self.what} field at {self.site[0]:.3f} N, "
                                     f"{self.site[1]:.3f} E, {d / 1000:.0f} km from the last fix {lat:.4f} N, {lon:.4f} E; "
                                     f"expected a field covering the fix (within {MAX_SITE_DISTANCE_M / 1000:g} km)")
            return
        inside = self.lat[0] <= lat <= self.lat[-1] and (self.global_lon or self.lon[0] <= lon <= self.lon[-1])
        if inside and self.inside is not None:
            i = int(np.argmin(np.abs(self.lat - lat)))
            j = int(np.argmin(np.abs(self.lon - lon)))
            inside = bool(self.inside[i, j])
        if not inside:
            raise UsageError(f"{self.source}: the last fix {lat:.4f} N, {lon:.4f} E lies outside the {self.what} grid "
                             f"({self.lat[0]:.3f} .. {self.lat[-1]:.3f} N, {self.lon[0]:.3f} .. {self.lon[-1]:.3f} E"
                             f"{'' if self.inside is None else ', projected domain'}); is the fix latitude, longitude?")


@dataclass(frozen=True)
class Forcing:
    wind: Field
    current: Field

    def centred(self, lon0: float) -> Forcing:
        return Forcing(self.wind.centred(lon0), self.current.centred(lon0))


def normalise_lon(lon: np.ndarray, centre: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Longitudes in [centre - 180, centre + 180), sorted, duplicates (0 and 360) dropped; and the
    index of each kept one in ``lon``."""
    wrapped = centre + np.mod(np.asarray(lon, float) - centre + 180.0, 360.0) - 180.0
    uniq, idx = np.unique(np.round(wrapped, 9), return_index=True)
    return wrapped[idx], idx


def to_10m(u, v, height, where: str):
    height = np.asarray(height, float)
    if not np.all(height > 0):
        raise UsageError(f"{where}: wind height must be positive metres")
    levels = np.unique(height)
    scale = np.asarray(power_law(1.0, float(levels[0]), 10.0)) if len(levels) == 1 else \
        np.array([float(power_law(1.0, float(h), 10.0)) for h in np.broadcast_to(height, np.shape(u)[:1])])
    scale = scale.reshape((-1,) + (1,) * (np.ndim(u) - 1)) if scale.ndim else scale
    return u * scale, v * scale
