"""Wind and current forecasts for `leeway forecast`: point time series (CSV or netCDF) or gridded
fields as the products come (:mod:`leeway.data.readers.products`: ERA5, CMEMS, GFS, HYCOM, MET Norway, any
CF netCDF, GRIB2 through :mod:`leeway.data.readers.grib`).

Every field becomes a :class:`leeway.data.fields.Field` on a regular (time, lat, lon) grid; a time series at a point is
a grid of one latitude and one longitude (it applies wherever the object drifts). Values are in m/s,
east/north; wind at a stated height is converted to 10 m by the power law of :mod:`leeway.wind`.
Errors name the file, the variable (or the names looked for) and what was expected.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from leeway.data.fields import MAX_SITE_DISTANCE_M, Field, Forcing, to_10m  # noqa: F401  (the forcing's types, re-exported)
from leeway.data.readers.products import MAX_SPEED_MPS, read_product
from leeway.errors import UsageError
from leeway.utc import parse_utc

CSV_COLUMNS = ("time", "wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")


FALLBACK = {"wind": (0.0, 0.0), "current": (0.0, 0.0)}   # m/s east, north: a field no file supplies


def read_forcing(*paths: str | Path | None, fallback: dict | None = None) -> Forcing:
    """Wind and current from one or more files (``--forcing FILE [FILE ...]``): each is looked for
    in every file; wind and current may come from different files and grids, but each from one.

    A field that no file supplies is the constant of ``fallback`` (default :data:`FALLBACK`, zero),
    stated in its source and note (so in the summary, the netCDF and the chart); ``fallback={}``
    refuses it instead. A file that supplies neither field is refused, naming it and what was looked
    for: it was given for a reason."""
    files = [Path(p) for p in paths if p is not None]
    if not files:
        raise UsageError("--forcing: no file given")
    fallback = FALLBACK if fallback is None else fallback
    found, refusals, used = {}, {}, set()
    for what in ("wind", "current"):
        hits = []
        for f in files:
            try:
                hits.append(read_field(f, what))
                used.add(f)
            except UsageError as exc:
                if f"no {what} variables" not in str(exc) and "header lacks" not in str(exc):
                    raise
                refusals.setdefault(f, []).append(str(exc))
        if len(hits) > 1:
            raise UsageError(f"--forcing: {what} in {hits[0].source} and {hits[1].source}; give each of wind and "
                             "current in one file")
        if hits:
            found[what] = hits[0]
    for f in files:
        if f not in used:           # its own messages: what was looked for
            raise UsageError(f"{f}: supplies neither wind nor current ({refusals[f][0].removeprefix(f'{f}: ')})"
                             if len(files) > 1 else refusals[f][0])
    for what in ("wind", "current"):
        if what not in found:
            if what not in fallback:
                raise UsageError(f"--forcing: no {what} in {', '.join(map(str, files))}")
            other = found["current" if what == "wind" else "wind"]
            found[what] = constant_field(what, fallback[what], other.time[[0, -1]], files)
    return Forcing(found["wind"], found["current"])


def constant_field(what: str, east_north: tuple, span: np.ndarray, files: list) -> Field:
    """A stated fallback: ``what`` constant at ``east_north`` m/s over ``span``, everywhere."""
    e, n = (float(x) for x in east_north)
    if not (np.isfinite(e) and np.isfinite(n) and np.hypot(e, n) <= MAX_SPEED_MPS[what]):
        raise UsageError(f"the {what} fallback {e:g}, {n:g} m/s: expected a finite speed of at most "
                         f"{MAX_SPEED_MPS[what]:g} m/s")
    t = np.asarray(span, float)
    source = f"fallback: no {what} in {', '.join(p.name for p in files)}, a constant {e:+g} E {n:+g} N m/s"
    return Field(what, source, t, np.zeros(1), np.zeros(1), np.full((2, 1, 1), e), np.full((2, 1, 1), n),
                 note=source, fallback=True)


def read_field(path: str | Path, what: str) -> Field:
    """The ``what`` ("wind" or "current") of one forcing file (CSV series or netCDF product)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such forcing file")
    if path.suffix.lower() == ".csv":
        return _read_csv(path, what)
    from leeway.data.readers.grib import is_grib

    if path.suffix.lower() in (".nc", ".nc4", ".netcdf", ".cdf") or is_grib(path):
        return read_product(path, what)
    raise UsageError(f"{path}: forcing must be a .csv time series, a netCDF (.nc) or a GRIB (.grib2) file")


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
    k = int(np.argmax(np.hypot(u, v)))
    if np.hypot(u[k], v[k]) > MAX_SPEED_MPS[what]:
        raise UsageError(f"{path}:{k + 2}: {what} speed {np.hypot(u[k], v[k]):.4g} m/s; expected at most "
                         f"{MAX_SPEED_MPS[what]:g} m/s (wrong units?)")
    return Field(what, str(path), np.asarray(t), np.zeros(1), np.zeros(1), u[:, None, None], v[:, None, None])
