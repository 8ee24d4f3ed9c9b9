"""Wind and current forecasts for `leeway forecast`: point time series (CSV or netCDF) or gridded
fields as the products come (:mod:`leeway.data.readers`: ERA5, CMEMS, GFS, HYCOM, MET Norway, any
CF netCDF).

Every field becomes a :class:`Field` on a regular (time, lat, lon) grid; a time series at a point is
a grid of one latitude and one longitude (it applies wherever the object drifts). Values are in m/s,
east/north; wind at a stated height is converted to 10 m by the power law of :mod:`leeway.wind`.
Errors name the file, the variable (or the names looked for) and what was expected.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from leeway.errors import UsageError
from leeway.utc import parse_utc
from leeway.wind import power_law

MAX_SITE_DISTANCE_M = 100e3     # a one-cell field stands for the fix's area if it is this close
CSV_COLUMNS = ("time", "wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")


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

    @property
    def gridded(self) -> bool:
        return len(self.lat) > 1 or len(self.lon) > 1

    def centred(self, lon0: float) -> Field:
        """The same field with longitudes continuous about ``lon0`` (lon0 - 180 .. lon0 + 180), a
        global grid wrapped one cell past each end, so that a member crossing the seam or the
        antimeridian keeps interpolating."""
        from leeway.data.readers import normalise_lon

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


def read_forcing(*paths: str | Path | None) -> Forcing:
    """Wind and current from one or more files (``--forcing FILE [FILE ...]``): each is looked for
    in every file; wind and current may come from different files and grids, but each from one."""
    files = [Path(p) for p in paths if p is not None]
    if not files:
        raise UsageError("--forcing: no file given")
    found = {}
    for what in ("wind", "current"):
        hits = []
        for f in files:
            try:
                hits.append(read_field(f, what))
            except UsageError as exc:
                if f"no {what} variables" not in str(exc) and "header lacks" not in str(exc):
                    raise
        if not hits:
            if len(files) == 1:
                read_field(files[0], what)          # its own message: what was looked for
            raise UsageError(f"--forcing: no {what} in {', '.join(map(str, files))}")
        if len(hits) > 1:
            raise UsageError(f"--forcing: {what} in {hits[0].source} and {hits[1].source}; give each of wind and "
                             "current in one file")
        found[what] = hits[0]
    return Forcing(found["wind"], found["current"])


def read_field(path: str | Path, what: str) -> Field:
    """The ``what`` ("wind" or "current") of one forcing file (CSV series or netCDF product)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such forcing file")
    if path.suffix.lower() == ".csv":
        return _read_csv(path, what)
    if path.suffix.lower() in (".nc", ".nc4", ".netcdf", ".cdf"):
        from leeway.data.readers import read_product

        return read_product(path, what)
    raise UsageError(f"{path}: forcing must be a .csv time series or a netCDF (.nc) file")


def _read_csv(path: Path, what: str) -> Field:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise UsageError(f"{path}: empty file; expected a header {','.join(CSV_COLUMNS)}[,wind_height_m]")
    head = [h.strip() for h in rows[0]]
    cols = ("wind_east_mps", "wind_north_mps") if what == "wind" else ("current_east_mps", "current_north_mps")
    missing = [c for c in ("time", *cols) if c not in head]
    if missing:
        raise UsageError(f"{path}:1: header lacks {missing}; expected {','.join(CSV_COLUMNS)}[,wind_height_m]")
    idx = {c: head.index(c) for c in head}
    t, u, v, z = [], [], [], []
    for n, row in enumerate(rows[1:], start=2):
        if not any(x.strip() for x in row):
            continue
        try:
            t.append(parse_utc(row[idx["time"]]))
            u.append(float(row[idx[cols[0]]]))
            v.append(float(row[idx[cols[1]]]))
            if what == "wind" and "wind_height_m" in idx:
                z.append(float(row[idx["wind_height_m"]]))
        except (ValueError, IndexError) as exc:
            raise UsageError(f"{path}:{n}: {str(exc)[:120]}") from None
        if not (np.isfinite(u[-1]) and np.isfinite(v[-1])):
            raise UsageError(f"{path}:{n}: {what} velocity is not finite")
        if len(t) > 1 and t[-1] <= t[-2]:
            raise UsageError(f"{path}:{n}: times must increase")
    if len(t) < 2:
        raise UsageError(f"{path}: {len(t)} data rows; a forecast needs at least 2 times")
    u, v = np.asarray(u), np.asarray(v)
    if z:
        u, v = to_10m(u, v, np.asarray(z), f"{path}: wind_height_m")
    from leeway.data.readers import MAX_SPEED_MPS

    k = int(np.argmax(np.hypot(u, v)))
    if np.hypot(u[k], v[k]) > MAX_SPEED_MPS[what]:
        raise UsageError(f"{path}:{k + 2}: {what} speed {np.hypot(u[k], v[k]):.4g} m/s; expected at most "
                         f"{MAX_SPEED_MPS[what]:g} m/s (wrong units?)")
    return Field(what, str(path), np.asarray(t), np.zeros(1), np.zeros(1), u[:, None, None], v[:, None, None])


def to_10m(u, v, height, where: str):
    height = np.asarray(height, float)
    if not np.all(height > 0):
        raise UsageError(f"{where}: wind height must be positive metres")
    levels = np.unique(height)
    scale = np.asarray(power_law(1.0, float(levels[0]), 10.0)) if len(levels) == 1 else \
        np.array([float(power_law(1.0, float(h), 10.0)) for h in np.broadcast_to(height, np.shape(u)[:1])])
    scale = scale.reshape((-1,) + (1,) * (np.ndim(u) - 1)) if scale.ndim else scale
    return u * scale, v * scale
