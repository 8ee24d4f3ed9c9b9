"""The drifter input format: CF trajectory netCDF files, read and checked.

A directory of ``*.nc`` files, each either

* **one track** (CF ``featureType = "trajectory"``, one dimension along the track): ``time`` with CF
  epoch units (``seconds since 1970-01-01T00:00:00Z``, any unit and epoch), latitude and longitude
  (found by ``standard_name`` ``latitude`` / ``longitude``, else by the names ``lat`` / ``lon``), the
  global attribute ``object_type`` naming a catalogue type, and optionally ``trajectory_id``; or
* **many tracks** as a CF DSG contiguous ragged array: a ``trajectory`` dimension with ``rowSize``
  (``sample_dimension`` the obs dimension), a per-trajectory string variable ``object_type`` and
  optionally one with ``cf_role = "trajectory_id"``.

Forcing along the track is found by ``standard_name``: ``eastward_wind`` / ``northward_wind``
(10 m, or at the height of a ``height`` attribute such as ``"2 m"``, brought to 10 m by the power
law) and ``eastward_sea_water_velocity`` / ``northward_sea_water_velocity``; units ``m s-1``
(also ``m/s``, ``m s**-1``, ``cm s-1``, ``cm/s``, ``knots``).  It is optional: a track without
it takes the wind / current of the gridded CF fields in the directory's ``forcing/`` folder
(:func:`leeway.data.drifters.ingest.sample_fields`), sampled at its fixes.  A forecaster's forcing is
a model product, so the file carries what the forecaster had, not an instrument on the object.  A missing fix is a NaN latitude/longitude
(dropped); a fix with missing forcing takes the forcing interpolated between its neighbours.

Every problem raises :class:`~leeway.errors.LogError` ``file: problem`` (with the sample index).
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from leeway.errors import LogError

SPEED_UNITS = {"m s-1": 1.0, "m/s": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "m s^-1": 1.0, "meter second-1": 1.0,
               "meters per second": 1.0, "cm s-1": 0.01, "cm/s": 0.01, "knots": 0.514444, "knot": 0.514444,
               "kt": 0.514444, "kn": 0.514444}
MAX_WIND_MPS = 75.0        # plausibility: the strongest hurricanes' 10 m wind; more is a unit or file error
MAX_CURRENT_MPS = 5.0      # the fastest ocean currents are ~2.5 m/s
log = logging.getLogger("leeway.data.drifters")
FORCING = {"wind": ("eastward_wind", "northward_wind"),
           "current": ("eastward_sea_water_velocity", "northward_sea_water_velocity")}


@dataclass
class Track:
    """One track as read: times (s since 1970-01-01 UTC), fixes and forcing at the fixes."""

    source: str
    track_id: str
    object_type: str
    t: np.ndarray          # (N,) float64 s since 1970-01-01T00:00:00Z
    lat: np.ndarray        # (N,) deg
    lon: np.ndarray        # (N,) deg
    wind: np.ndarray | None     # (N, 2) m/s at 10 m, east/north; None: not in the file
    current: np.ndarray | None  # (N, 2) m/s, east/north; None: not in the file
    wind_height_m: float
    n_read: int = 0             # fixes in the file, with those that had no position (dropped, logged)


def _by_standard_name(ds, name: str, fallback: tuple[str, ...] = ()):
    for v in ds.variables:
        if ds[v].attrs.get("standard_name") == name:
            return v
    for v in fallback:
        if v in ds.variables:
            return v
    return None


def _height(var, src) -> float:
    h = var.attrs.get("height", 10.0)
    if isinstance(h, str):
        m = re.fullmatch(r"\s*([0-9.]+)\s*(m|meters?|metres?)?\s*", h)
        if not m:
            raise LogError(src, None, f"variable {var.name!r}: height attribute {h!r} is not a height in metres")
        h = float(m.group(1))
    h = float(np.asarray(h).ravel()[0])
    if not 0.1 <= h <= 200:
        raise LogError(src, None, f"variable {var.name!r}: height {h:g} m outside 0.1-200 m")
    return h


def _speed(ds, name: str, src) -> np.ndarray | None:
    v = _by_standard_name(ds, name)
    if v is None:
        return None
    units = str(ds[v].attrs.get("units", "")).strip()
    if units not in SPEED_UNITS:
        raise LogError(src, None, f"variable {v!r} ({name}): units {units!r} unknown; expected one of "
                                  "m s-1, m/s, cm s-1, knots")
    return np.asarray(ds[v].values, float) * SPEED_UNITS[units]


def _times(ds, src) -> np.ndarray:
    if "time" not in ds.variables:
        raise LogError(src, None, "no time variable")
    t = ds["time"].values
    if not np.issubdtype(t.dtype, np.datetime64):
        raise LogError(src, None, f"time: units {ds['time'].attrs.get('units', ds['time'].encoding.get('units'))!r} "
                                  "are not a CF epoch ('<unit> since <date>')")
    return (t.astype("datetime64[ns]") - np.datetime64("1970-01-01T00:00:00", "ns")) / np.timedelta64(1, "s")


def _fill_forcing(t, f, src, what):
    """Forcing missing at a fix takes the last value known by then (a zero-order hold: never an
    interpolation towards a later fix, which would put the future into the forcing at t0)."""
    ok = np.isfinite(f).all(axis=1)
    if not ok.any():
        raise LogError(src, None, f"{what}: no finite values")
    if ok.all():
        return f
    if not ok[0]:
        first = int(np.argmax(ok))
        raise LogError(src, 0, f"{what}: missing at the first {first} fix(es), with nothing earlier to hold; trim "
                               "the track to its first fix with forcing, or give the forcing there")
    last = np.maximum.accumulate(np.where(ok, np.arange(len(ok)), 0))
    log.info("%s: %s missing at %d of %d fixes: the last value known by then held", src, what, int((~ok).sum()), len(ok))
    return f[last]


def _track(src, tid, otype, t, lat, lon, wind, cur, height, beta) -> Track:
    if not otype:
        raise LogError(src, None, "no object type (global attribute object_type, or a per-trajectory "
                                  "variable object_type, naming a catalogue type)")
    bad = np.flatnonzero(np.isfinite(lat) & (np.abs(lat) > 90))
    if len(bad):
        raise LogError(src, int(bad[0]), f"track {tid}: latitude {lat[bad[0]]:g} outside [-90, 90] (sample {bad[0]})")
    bad = np.flatnonzero(np.isfinite(lon) & (np.abs(lon) > 360))
    if len(bad):
        raise LogError(src, int(bad[0]), f"track {tid}: longitude {lon[bad[0]]:g} outside [-360, 360] (sample {bad[0]})")
    if not np.isfinite(t).all():
        raise LogError(src, None, f"track {tid}: missing times")
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if len(bad):
        raise LogError(src, int(bad[0]) + 1, f"track {tid}: times not increasing at sample {bad[0] + 1} "
                                             f"({step[bad[0]]:g} s after the previous)")
    keep = np.isfinite(lat) & np.isfinite(lon)
    if keep.sum() < 2:
        raise LogError(src, None, f"track {tid}: fewer than 2 fixes with latitude and longitude")
    if not keep.all():
        log.info("%s: track %s: %d of %d fixes without a position dropped", Path(src).name, tid, int((~keep).sum()),
                 len(keep))
    for what, f, limit in (("wind", wind, MAX_WIND_MPS), ("current", cur, MAX_CURRENT_MPS)):
        if f is not None:
            sp = np.hypot(f[:, 0], f[:, 1])
            bad = np.flatnonzero(np.isfinite(sp) & (sp > limit))
            if len(bad):
                raise LogError(src, int(bad[0]), f"track {tid}: {what} of {sp[bad[0]]:.4g} m/s at sample {bad[0]}; "
                                                 f"expected at most {limit:g} m/s (wrong units?)")
    if wind is not None:
        wind = _fill_forcing(t, wind, src, "wind")
        if height != 10.0:
            from leeway.wind import power_law
            wind = power_law(wind, height, 10.0, beta)
        wind = wind[keep]
    if cur is not None:
        cur = _fill_forcing(t, cur, src, "current")[keep]
    lon = np.where(lon > 180, lon - 360, lon)
    return Track(str(src), str(tid), str(otype), t[keep], lat[keep], lon[keep], wind, cur, height, len(keep))


def read_tracks(path: str | Path, beta: float = 0.11) -> list[Track]:
    """Every track of one file (see the module docstring); :class:`LogError` ``file: problem``."""
    import xarray as xr

    src = Path(path)
    try:
        ds = xr.open_dataset(src, engine="netcdf4", decode_times=True).load()
    except Exception as exc:    # netCDF4 and xarray raise several kinds for a file that is not netCDF
        raise LogError(src, None, f"not a readable CF netCDF file ({type(exc).__name__}: {exc})") from None
    with ds:
        t = _times(ds, src)
        la, lo = _by_standard_name(ds, "latitude", ("lat",)), _by_standard_name(ds, "longitude", ("lon",))
        if la is None or lo is None:
            raise LogError(src, None, "no latitude/longitude (variables with standard_name latitude/longitude, "
                                      "or named lat/lon)")
        lat, lon = np.asarray(ds[la].values, float), np.asarray(ds[lo].values, float)
        if lat.shape != t.shape or lon.shape != t.shape:
            raise LogError(src, None, f"latitude {lat.shape}, longitude {lon.shape} and time {t.shape} differ in shape")
        found = {}
        for what, names in FORCING.items():
            comps = [_speed(ds, n, src) for n in names]
            if (comps[0] is None) != (comps[1] is None):
                raise LogError(src, None, f"{what}: {names[0]} and {names[1]} go together (one is missing)")
            found[what] = None if comps[0] is None else np.stack(comps, axis=1)
            if found[what] is not None and found[what].shape[0] != t.size:
                raise LogError(src, None, f"{what} does not run along the time dimension")
        wind, cur = found["wind"], found["current"]
        height = _height(ds[_by_standard_name(ds, "eastward_wind")], src) if wind is not None else 10.0
        if "rowSize" in ds.variables:           # CF DSG contiguous ragged array: many tracks
            rows = np.asarray(ds["rowSize"].values, int)
            if rows.sum() != t.size or (rows < 0).any():
                raise LogError(src, None, f"rowSize sums to {rows.sum()}, the obs dimension has {t.size}")
            if "object_type" not in ds.variables:
                raise LogError(src, None, "no object type (a per-trajectory variable object_type)")
            types = [str(x) for x in np.asarray(ds["object_type"].values).ravel()]
            if len(types) != len(rows):
                raise LogError(src, None, f"object_type has {len(types)} value(s) for {len(rows)} trajectories (rowSize); "
                                          "expected one per trajectory, along the trajectory dimension")
            idv = next((v for v in ds.variables if ds[v].attrs.get("cf_role") == "trajectory_id"), None)
            ids = [str(x) for x in ds[idv].values] if idv else [f"{src.stem}_{i}" for i in range(len(rows))]
            dup = next((i for i in ids if ids.count(i) > 1), None)
            if dup is not None:
                raise LogError(src, None, f"{ids.count(dup)} trajectories share the {idv} {dup!r}; expected one id per "
                                          "trajectory (cf_role trajectory_id)")
            edges = np.concatenate([[0], np.cumsum(rows)])
            part = lambda f, a, b: None if f is None else f[a:b]
            return [_track(src, ids[i], types[i], t[a:b], lat[a:b], lon[a:b], part(wind, a, b), part(cur, a, b),
                           height, beta)
                    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:]))]
        otype = ds.attrs.get("object_type") or (str(ds["object_type"].values) if "object_type" in ds.variables else "")
        tid = ds.attrs.get("trajectory_id") or src.stem
        return [_track(src, tid, otype, t, lat, lon, wind, cur, height, beta)]
