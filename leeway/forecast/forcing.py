"""Wind and current forecasts for `leeway forecast`: point time series (CSV or netCDF) or gridded
CF netCDF fields found by ``standard_name``, as OpenDrift's readers find them.

Every field becomes a :class:`Field` on a rectilinear (time, lat, lon) grid; a time series at a
point is a grid of one latitude and one longitude (it applies wherever the object drifts). Values
are converted to m/s; wind at a stated height to 10 m by the power law of :mod:`leeway.wind`.
Errors name the file, the variable (or the standard names looked for) and what was expected.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from leeway.errors import UsageError
from leeway.lake.formats import parse_utc
from leeway.wind import power_law

WIND_NAMES = (("eastward_wind", "x_wind"), ("northward_wind", "y_wind"))
CURRENT_NAMES = (("eastward_sea_water_velocity", "x_sea_water_velocity", "surface_eastward_sea_water_velocity"),
                 ("northward_sea_water_velocity", "y_sea_water_velocity", "surface_northward_sea_water_velocity"))
TO_MPS = {"m s-1": 1.0, "m/s": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "meter second-1": 1.0, "meters/second": 1.0,
          "cm s-1": 0.01, "cm/s": 0.01, "knots": 0.514444, "knot": 0.514444, "kt": 0.514444, "kn": 0.514444,
          "km h-1": 1 / 3.6, "km/h": 1 / 3.6}
CSV_COLUMNS = ("time", "wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")


@dataclass(frozen=True)
class Field:
    """A horizontal vector field (east, north; m/s) on a (time, lat, lon) grid."""

    what: str                  # "wind" (10 m) or "current"
    source: str
    time: np.ndarray           # POSIX seconds, increasing
    lat: np.ndarray            # degrees north, increasing (one value: uniform in space)
    lon: np.ndarray            # degrees east, increasing
    u: np.ndarray              # (T, Y, X)
    v: np.ndarray

    @property
    def gridded(self) -> bool:
        return len(self.lat) > 1 or len(self.lon) > 1

    def check_covers(self, t0: float, t1: float, lat: float, lon: float) -> None:
        from leeway.lake.formats import format_utc

        if not (self.time[0] <= t0 + 1e-6 and self.time[-1] >= t1 - 1e-6):
            raise UsageError(f"{self.source}: the {self.what} forecast covers {format_utc(self.time[0], 0)} .. "
                             f"{format_utc(self.time[-1], 0)}, not the forecast window {format_utc(t0, 0)} .. "
                             f"{format_utc(t1, 0)}")
        if self.gridded and not (self.lat[0] <= lat <= self.lat[-1] and self.lon[0] <= lon <= self.lon[-1]):
            raise UsageError(f"{self.source}: the last fix {lat:.4f} N, {lon:.4f} E lies outside the {self.what} grid "
                             f"({self.lat[0]:.3f} .. {self.lat[-1]:.3f} N, {self.lon[0]:.3f} .. {self.lon[-1]:.3f} E)")


@dataclass(frozen=True)
class Forcing:
    wind: Field
    current: Field


def read_forcing(path: str | Path, current_path: str | Path | None = None) -> Forcing:
    """Wind (and current, unless ``current_path`` gives it) from ``path``."""
    path = Path(path)
    wind = _read(path, "wind")
    current = _read(Path(current_path) if current_path else path, "current")
    return Forcing(wind, current)


def _read(path: Path, what: str) -> Field:
    if not path.is_file():
        raise UsageError(f"{path}: no such forcing file")
    if path.suffix.lower() == ".csv":
        return _read_csv(path, what)
    if path.suffix.lower() in (".nc", ".nc4", ".netcdf"):
        return _read_netcdf(path, what)
    raise UsageError(f"{path}: forcing must be a .csv time series or a CF netCDF (.nc) file")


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
        u, v = _to_10m(u, v, np.asarray(z), f"{path}: wind_height_m")
    return Field(what, str(path), np.asarray(t), np.zeros(1), np.zeros(1), u[:, None, None], v[:, None, None])


def _to_10m(u, v, height, where: str):
    height = np.asarray(height, float)
    if not np.all(height > 0):
        raise UsageError(f"{where}: wind height must be positive metres")
    levels = np.unique(height)
    scale = np.asarray(power_law(1.0, float(levels[0]), 10.0)) if len(levels) == 1 else \
        np.array([float(power_law(1.0, float(h), 10.0)) for h in np.broadcast_to(height, np.shape(u)[:1])])
    scale = scale.reshape((-1,) + (1,) * (np.ndim(u) - 1)) if scale.ndim else scale
    return u * scale, v * scale


def _find(ds, names: tuple[str, ...]):
    for var in ds.data_vars.values():
        if var.attrs.get("standard_name") in names:
            return var
    return None


_AXES = {"lat": ("latitude", ("lat", "latitude")), "lon": ("longitude", ("lon", "longitude"))}


def _axis(var, kind: str):
    """The latitude or longitude coordinate of ``var``, by standard_name or by its usual names."""
    standard, names = _AXES[kind]
    return next((c for c in var.coords.values() if c.attrs.get("standard_name") == standard or c.name in names), None)


def _read_netcdf(path: Path, what: str) -> Field:
    import xarray as xr

    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        raise UsageError(f"{path}: not a readable netCDF file ({str(exc)[:120]})") from None
    with ds:
        names = WIND_NAMES if what == "wind" else CURRENT_NAMES
        uv = [_find(ds, n) for n in names]
        if any(x is None for x in uv):
            looked = " and ".join("/".join(n) for n in names)
            raise UsageError(f"{path}: no {what} variables: looked for standard_name {looked}")
        u, v = uv
        if "time" not in u.dims:
            raise UsageError(f"{path}: {u.name} has no time dimension (dims {u.dims})")
        t = u["time"].values
        if np.issubdtype(t.dtype, np.datetime64):
            t = t.astype("datetime64[ns]").astype(np.int64) / 1e9
        else:
            raise UsageError(f"{path}: time of {u.name} has no CF epoch (units 'seconds since ...')")
        lat, lon = _axis(u, "lat"), _axis(u, "lon")
        factors = []
        for var in (u, v):
            units = str(var.attrs.get("units", "")).strip()
            if units not in TO_MPS:
                raise UsageError(f"{path}: {var.name} has units {units!r}; expected one of {sorted(set(TO_MPS))}")
            factors.append(TO_MPS[units])
        spatial = [d for d in u.dims if d != "time"]
        if spatial and (lat is None or lon is None or lat.ndim != 1 or lon.ndim != 1):
            raise UsageError(f"{path}: {u.name} varies over {spatial} but has no 1-D latitude/longitude coordinates")
        order = ["time"] + ([lat.dims[0], lon.dims[0]] if spatial else [])
        uu = u.transpose(*order).values * factors[0]
        vv = v.transpose(*order).values * factors[1]
        if not spatial:
            uu, vv = uu[:, None, None], vv[:, None, None]
            la, lo = np.zeros(1), np.zeros(1)
        else:
            la, lo = lat.values.astype(float), lon.values.astype(float)
            if la[0] > la[-1]:
                la, uu, vv = la[::-1], uu[:, ::-1], vv[:, ::-1]
            if lo[0] > lo[-1]:
                lo, uu, vv = lo[::-1], uu[:, :, ::-1], vv[:, :, ::-1]
        if what == "wind" and "height" in u.coords:
            uu, vv = _to_10m(uu, vv, float(u["height"].values), f"{path}: height of {u.name}")
    if not (np.all(np.isfinite(uu)) and np.all(np.isfinite(vv))):
        raise UsageError(f"{path}: the {what} fields hold NaN or Inf (masked land or missing data)")
    if np.any(np.diff(t) <= 0):
        raise UsageError(f"{path}: times of the {what} fields must increase")
    return Field(what, str(path), np.asarray(t, float), la, lo, np.asarray(uu, float), np.asarray(vv, float))
