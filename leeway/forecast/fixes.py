"""The known positions a forecast starts from: a CSV ``time,lat,lon``, a CF trajectory netCDF, or
arrays. The last fix is the forecast's origin; the fixes before it are the recent track (the
recent-error and the learned models read it)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from leeway.errors import UsageError
from leeway.forecast.request import Fixes, RequestError, fld


def load_fixes(fixes) -> Fixes:
    """:class:`Fixes` of a file (:func:`read_fixes`) or of arrays ``(time, lat, lon)`` (POSIX s UTC,
    degrees), checked as a file's rows are (a refusal names the field and the fix's index)."""
    if isinstance(fixes, str | Path):
        return Fixes(*read_fixes(fixes))
    try:
        t, la, lo = (np.atleast_1d(np.asarray(a, float)) for a in fixes)
    except (TypeError, ValueError):
        raise RequestError("fixes", f"{fld('fixes')}: expected a file or arrays (time, lat, lon)") from None
    if not (t.ndim == la.ndim == lo.ndim == 1 and t.size == la.size == lo.size):
        raise RequestError("fixes", f"{fld('fixes')}: time, lat and lon must be 1-D arrays of one length "
                           f"(got {t.shape}, {la.shape}, {lo.shape})")
    if not t.size:
        raise RequestError("fixes", f"{fld('fixes')}: no fixes")
    for i in range(t.size):
        try:
            _check_fix(f"fix {i}", t[: i + 1].tolist(), la[: i + 1].tolist(), lo[: i + 1].tolist())
        except UsageError as exc:
            raise RequestError("fixes", f"{fld('fixes')}: {exc}") from None
    return Fixes(t, la, lo)


def read_fixes(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, lat, lon) of a CSV ``time,lat,lon`` (ISO UTC ...Z; UTF-8, an Excel BOM allowed) or a
    CF trajectory netCDF; the last row is the last known position. Positions must be latitudes in
    -90..90 and longitudes in -180..360, times must increase, and no fix may lack a position: a
    refusal names the row (CSV line or netCDF index)."""
    from leeway.utc import parse_utc

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such file of fixes")
    if path.suffix.lower() == ".csv":
        try:
            with path.open(newline="", encoding="utf-8-sig") as f:
                rows = [r for r in csv.reader(f) if any(x.strip() for x in r)]
        except UnicodeDecodeError as exc:
            raise UsageError(f"{path}: not a UTF-8 text CSV (byte {exc.start}); expected lines time,lat,lon") from None
        except csv.Error as exc:
            raise UsageError(f"{path}: not a CSV file ({exc}); expected lines time,lat,lon") from None
        if not rows or [h.strip().lower() for h in rows[0]][:3] != ["time", "lat", "lon"]:
            raise UsageError(f"{path}:1: expected the header time,lat,lon")
        t, la, lo = [], [], []
        for n, r in enumerate(rows[1:], 2):
            if len(r) < 3:
                raise UsageError(f"{path}:{n}: {len(r)} column(s); expected time,lat,lon")
            try:
                t.append(parse_utc(r[0].strip()))
                la.append(float(r[1]))
                lo.append(float(r[2]))
            except ValueError as exc:
                raise UsageError(f"{path}:{n}: {str(exc)[:120]}") from None
            _check_fix(f"{path}:{n}", t, la, lo)
        if not t:
            raise UsageError(f"{path}: no fixes")
        return np.asarray(t), np.asarray(la), np.asarray(lo)
    import xarray as xr
    try:
        with xr.open_dataset(path) as ds:
            lat = next(v for v in ds.variables.values() if v.attrs.get("standard_name") == "latitude")
            lon = next(v for v in ds.variables.values() if v.attrs.get("standard_name") == "longitude")
            tv = ds["time"].values
            if not np.issubdtype(tv.dtype, np.datetime64):
                raise ValueError("time has no CF epoch units")
            t = tv.astype("datetime64[ns]").astype(np.int64) / 1e9
            ids = [v for v in ds.variables.values() if v.attrs.get("cf_role") == "trajectory_id"]
            n_traj = ids[0].size if ids else lat.shape[0] if lat.ndim == 2 and min(lat.shape) > 1 else 1
            la, lo = np.asarray(lat.values, float).reshape(-1), np.asarray(lon.values, float).reshape(-1)
    except (StopIteration, KeyError, OSError, ValueError, TypeError) as exc:
        raise UsageError(f"{path}: expected a trajectory netCDF with time and latitude/longitude "
                         f"(standard_name) variables ({str(exc)[:80]})") from None
    if n_traj > 1:
        raise UsageError(f"{path}: holds {n_traj} trajectories; expected the fixes of one object (one trajectory: "
                         "split the file, or give the object's own)")
    t = np.broadcast_to(t, la.shape) if t.size != la.size else t.reshape(-1)
    if not la.size:
        raise UsageError(f"{path}: no fixes")
    tt, aa, oo = [], [], []
    for i in range(la.size):
        tt.append(float(t[i]))
        aa.append(float(la[i]))
        oo.append(float(lo[i]))
        _check_fix(f"{path}: fix {i}", tt, aa, oo)
    return np.asarray(tt), np.asarray(aa), np.asarray(oo)


def _check_fix(where: str, t: list, la: list, lo: list) -> None:
    """The newest fix of the lists: a position, in range, later than the one before."""
    if not (np.isfinite(la[-1]) and np.isfinite(lo[-1]) and np.isfinite(t[-1])):
        raise UsageError(f"{where}: the fix has no position or time (NaN); remove it or give it")
    if not (-90 <= la[-1] <= 90 and -180 <= lo[-1] <= 360):
        raise UsageError(f"{where}: position {la[-1]}, {lo[-1]} is not a latitude (-90..90), longitude (-180..360)")
    if len(t) > 1 and t[-1] <= t[-2]:
        raise UsageError(f"{where}: fix times must increase ({t[-1] - t[-2]:+g} s after the previous fix)")
