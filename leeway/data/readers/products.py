"""Wind and current as the products come: ERA5 (old and new CDS netCDF), CMEMS, GFS through NCSS,
HYCOM, MET Norway's projected grids, ROMS output (:mod:`leeway.data.readers.roms`), any CF netCDF,
or GRIB2 (ECMWF open data, GFS pgrb2: through :mod:`leeway.data.readers.grib`, then as a netCDF
file) -- read into one :class:`~leeway.data.fields.Field`
on a regular (time, lat, lon) grid in m/s, east/north.

What is found how (as OpenDrift's readers and cf_xarray find it):

* **variables**: the CF ``standard_name`` pair first (``eastward_wind``/``northward_wind``,
  ``x_wind``/``y_wind``, ``eastward_sea_water_velocity``/..., ``x_sea_water_velocity``/...), then the
  names the products use (:data:`WIND_NAMES`, :data:`CURRENT_NAMES`: ``u10``/``v10``, ``x_wind_10m``,
  ``u-component_of_wind_height_above_ground``, ``uo``/``vo``, ``water_u``/``water_v``, ...); a
  ``standard_name`` of ``unknown`` (new CDS) counts as none;
* **time**: the dimension whose coordinate has ``standard_name = time``, ``axis = T`` or units
  ``<unit> since <epoch>`` (any name: ``time``, ``valid_time``, ``time1``; ``Hour since 2024-...Z``
  and ``hours since 1900-01-01 00:00:00.0`` alike), decoded here (standard calendars only);
* **packing and missing values**: ``scale_factor``/``add_offset``/``_FillValue``/``missing_value``
  by xarray's CF decoding;
* **vertical**: a dimension with ``axis = Z``, ``positive``, a depth/height ``standard_name`` or
  name; the current takes its level nearest the surface (``depth`` 0.49 m of CMEMS, 0 m of HYCOM),
  the wind its 10 m level, or the level nearest 10 m scaled by the power law from its real height
  (a GFS 100 m level is not 10 m wind); pressure levels are refused;
* **longitudes**: any convention (0..360 or -180..180, any order), normalised to -180..180 and
  sorted; a grid that spans the globe is marked so (:attr:`Field.global_lon`) and wraps across its
  seam when the forecast centres it on the fix (:meth:`Field.centred`);
* **projected grids** (2-D latitude/longitude, e.g. MET Norway's Lambert grid): components that are
  grid-relative (``x_wind``/``y_wind``, ``x_sea_water_velocity``...) are rotated to east/north by
  the local angle of the grid's x axis, then the field is resampled bilinearly onto a regular
  lat/lon grid at the native spacing, exactly through the file's CF ``grid_mapping`` (pyproj) or, with
  none, by triangulation; cells outside the native domain are marked outside (:attr:`Field.inside`);
* **land**: NaN/fill cells are the product's land (:attr:`Field.land`), not an error: their values
  are filled from the nearest sea cell (OpenDrift's readers extrapolate into land the same way), so
  a member near the coast keeps the coastal current; members strand on the GSHHG coastline
  (:mod:`leeway.forecast.land`).

Every refusal names the file, the variable and what was expected.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from leeway.data.fields import Field, normalise_lon, to_10m
from leeway.errors import UsageError

STANDARD = {
    "wind": (("eastward_wind", "x_wind", "grid_eastward_wind"), ("northward_wind", "y_wind", "grid_northward_wind")),
    "current": (("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity", "x_sea_water_velocity",
                 "sea_water_x_velocity"),
                ("northward_sea_water_velocity", "surface_northward_sea_water_velocity", "y_sea_water_velocity",
                 "sea_water_y_velocity")),
}
WIND_NAMES = (("u10", "U10", "10u", "u10m", "U10M", "x_wind_10m", "eastward_wind_10m",
               "u-component_of_wind_height_above_ground", "UGRD_10maboveground", "ugrd10m", "UGRD", "uwnd",
               "wind_u", "x_wind", "eastward_wind"),
              ("v10", "V10", "10v", "v10m", "V10M", "y_wind_10m", "northward_wind_10m",
               "v-component_of_wind_height_above_ground", "VGRD_10maboveground", "vgrd10m", "VGRD", "vwnd",
               "wind_v", "y_wind", "northward_wind"))
CURRENT_NAMES = (("uo", "water_u", "uoe", "ucur", "u_current", "utotal", "uos", "u_velocity", "surface_u"),
                 ("vo", "water_v", "von", "vcur", "v_current", "vtotal", "vos", "v_velocity", "surface_v"))
NAMES = {"wind": WIND_NAMES, "current": CURRENT_NAMES}
# names that say "along the grid's x/y axes" (rotated on a projected grid)
GRID_RELATIVE = {"x_wind", "y_wind", "grid_eastward_wind", "grid_northward_wind", "x_sea_water_velocity",
                 "y_sea_water_velocity", "sea_water_x_velocity", "sea_water_y_velocity", "x_wind_10m", "y_wind_10m"}
TO_MPS = {"m s-1": 1.0, "m/s": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "m s^-1": 1.0, "ms-1": 1.0, "meter second-1": 1.0,
          "meters/second": 1.0, "meter/second": 1.0, "meters second-1": 1.0, "metre/second": 1.0, "m sec-1": 1.0,
          "cm s-1": 0.01, "cm/s": 0.01, "knots": 0.514444, "knot": 0.514444, "kt": 0.514444, "kn": 0.514444,
          "km h-1": 1 / 3.6, "km/h": 1 / 3.6}
# plausibility: nothing on the sea surface blows or flows faster (the lake ingest refuses the same way)
MAX_SPEED_MPS = {"wind": 100.0, "current": 10.0}
TIME_UNITS = {"s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0, "seconds": 1.0, "min": 60.0, "mins": 60.0,
              "minute": 60.0, "minutes": 60.0, "h": 3600.0, "hr": 3600.0, "hrs": 3600.0, "hour": 3600.0,
              "hours": 3600.0, "d": 86400.0, "day": 86400.0, "days": 86400.0}
CALENDARS = {"", "standard", "gregorian", "proleptic_gregorian"}
LAT_UNITS = {"degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn"}
LON_UNITS = {"degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese"}
LENGTH_TO_M = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0, "cm": 0.01, "km": 1000.0}
MAX_REGRID = 1000          # a projected grid is resampled onto at most this many cells per axis


def decode_time(values, units: str, calendar: str, where: str) -> np.ndarray:
    """POSIX seconds of CF times ``values`` in ``units`` (``<unit> since <epoch>``)."""
    import pandas as pd

    m = re.match(r"^\s*([A-Za-z]+)\s+since\s+(.+?)\s*$", str(units))
    if not m or m.group(1).lower() not in TIME_UNITS:
        raise UsageError(f"{where}: time units {units!r}; expected '<seconds|minutes|hours|days> since <epoch>'")
    if str(calendar or "").lower() not in CALENDARS:
        raise UsageError(f"{where}: calendar {calendar!r}; expected a standard (Gregorian) calendar")
    try:
        epoch = pd.Timestamp(m.group(2).replace("UTC", "").strip())
    except (ValueError, TypeError):
        raise UsageError(f"{where}: time units {units!r}: the epoch {m.group(2)!r} is not a date") from None
    epoch = epoch.tz_convert("UTC").tz_localize(None) if epoch.tzinfo is not None else epoch
    return np.asarray(values, float) * TIME_UNITS[m.group(1).lower()] + epoch.value / 1e9


def _standard(var) -> str:
    s = str(var.attrs.get("standard_name", "")).strip()
    return "" if s.lower() in ("", "unknown", "none") else s


def find_components(ds, what: str):
    """(u, v, grid_relative) of ``what`` in ``ds``, or None: by standard_name, then by name."""
    for us, vs in zip(*STANDARD[what]):
        u = next((v for v in ds.data_vars.values() if _standard(v) == us), None)
        v = next((x for x in ds.data_vars.values() if _standard(x) == vs), None)
        if u is not None and v is not None:
            return u, v, us in GRID_RELATIVE
    for un, vn in zip(*NAMES[what]):
        if un in ds.data_vars and vn in ds.data_vars:
            return ds[un], ds[vn], un in GRID_RELATIVE
    return None


def _looked_for(what: str) -> str:
    sn = " and ".join("/".join(n) for n in STANDARD[what])
    return f"looked for standard_name {sn}, then the names {'/'.join(NAMES[what][0][:8])}... and their v pairs"


def _time_dim(ds, u, where):
    for d in u.dims:
        c = ds[d] if d in ds.variables else None
        if c is None:
            continue
        if c.attrs.get("standard_name") == "time" or str(c.attrs.get("axis", "")).upper() == "T" \
                or re.match(r"^\s*[A-Za-z]+\s+since\s", str(c.attrs.get("units", ""))):
            return d
    raise UsageError(f"{where}: {u.name} has no time dimension (dims {u.dims}; expected one whose coordinate has "
                     "standard_name time, axis T or units '<unit> since <epoch>')")


def _is_lat(c) -> bool:
    return c.attrs.get("standard_name") == "latitude" or str(c.attrs.get("units", "")).lower() in LAT_UNITS \
        or c.name in ("lat", "latitude", "nav_lat", "Latitude")


def _is_lon(c) -> bool:
    return c.attrs.get("standard_name") == "longitude" or str(c.attrs.get("units", "")).lower() in LON_UNITS \
        or c.name in ("lon", "longitude", "nav_lon", "Longitude")


def _is_vertical(c) -> bool:
    sn = str(c.attrs.get("standard_name", ""))
    return str(c.attrs.get("axis", "")).upper() == "Z" or "positive" in c.attrs \
        or sn in ("depth", "height", "altitude", "height_above_ground", "air_pressure", "model_level_number") \
        or bool(re.search(r"depth|height|^lev|level|^z$|^deptht|pressure|isobaric", str(c.name), re.I))


def _scalar_level(u, what: str) -> str | None:
    """The scalar vertical coordinate of variable ``u`` (a squeezed level), or None. xarray hands every
    variable the file's scalar coordinates, so a wind variable may carry the current's depth and a
    current the wind's height: the ones ``u`` names itself (its CF ``coordinates``) come first, and a
    depth is never the wind's level, nor a height the current's."""
    named = str(u.encoding.get("coordinates", u.attrs.get("coordinates", ""))).split()

    def kind(n, c) -> str:
        sn, pos = str(c.attrs.get("standard_name", "")).lower(), str(c.attrs.get("positive", "")).lower()
        if pos == "down" or "depth" in sn or "depth" in str(n).lower():
            return "depth"
        if pos == "up" or any(w in sn or w in str(n).lower() for w in ("height", "altitude")):
            return "height"
        return ""

    wrong = "depth" if what == "wind" else "height"
    cands = [n for n, c in u.coords.items() if c.ndim == 0 and _is_vertical(c) and kind(n, c) != wrong]
    own = [n for n in cands if n in named]
    return (own or cands or [None])[0]


def _level(ds, u, dim: str, what: str, where: str) -> tuple[int, float, str]:
    """(index, height in m positive up, note) of the level a forecast uses on vertical ``dim``."""
    c = ds[dim] if dim in ds.variables else None
    vals = np.atleast_1d(np.asarray(c.values if c is not None else np.arange(ds.sizes[dim]), float))
    units = str(c.attrs.get("units", "")).strip().lower() if c is not None else ""
    standard = str(c.attrs.get("standard_name", "")) if c is not None else ""
    if units in ("pa", "hpa", "mbar", "millibar", "bar", "atm") or "pressure" in standard:
        raise UsageError(f"{where}: {u.name} is on pressure levels ({dim}, {units}); expected a 10 m wind or a "
                         "surface current")
    if units not in LENGTH_TO_M:
        if vals.size == 1:
            return 0, np.nan, f"single level {dim}"
        raise UsageError(f"{where}: vertical axis {dim} of {u.name} has units {units!r}; expected metres")
    z = vals * LENGTH_TO_M[units]
    positive = str(c.attrs.get("positive", "")).lower()
    down = positive == "down" or (positive == "" and (what == "current" or "depth" in dim.lower()))
    height = -z if down else z
    if what == "current":
        k = int(np.argmax(height))               # nearest the surface
        if height[k] < -20.0:
            raise UsageError(f"{where}: the shallowest level of {u.name} ({dim}) is {-height[k]:g} m deep; expected "
                             "a surface current (a level within 20 m of the surface)")
        return k, float(height[k]), f"{dim} level {k} ({-height[k]:g} m deep)"
    k = int(np.argmin(np.abs(height - 10.0)))
    return k, float(height[k]), f"{dim} level {k} ({height[k]:g} m)"


def read_product(path: str | Path, what: str):
    """The ``what`` ("wind" at 10 m, or "current" at the surface) of a netCDF product (or a GRIB
    file, :mod:`leeway.data.readers.grib`) as a Field, or a UsageError naming the file and what was expected."""
    import xarray as xr

    from leeway.data.readers.grib import is_grib, open_grib

    path = Path(path)
    where = str(path)
    first_note = None
    if is_grib(path):               # GRIB2/GRIB1: the field's messages in a netCDF product's layout
        ds = open_grib(path, what)
    else:
        try:
            ds = xr.open_dataset(path, decode_times=False, mask_and_scale=True)
        except (OSError, ValueError) as exc:
            raise UsageError(f"{path}: not a readable netCDF file ({str(exc)[:120]})") from None
        from leeway.data.readers.roms import is_roms, roms_current

        if what == "current" and is_roms(ds):     # ROMS's staggered C-grid: to rho points, east/north
            with ds:
                ds, first_note = roms_current(ds, path)
    with ds:
        found = find_components(ds, what)
        if found is None:
            raise UsageError(f"{path}: no {what} variables: {_looked_for(what)}")
        u, v, grid_relative = found
        if u.dims != v.dims:
            raise UsageError(f"{path}: {u.name} has dims {u.dims} but {v.name} has {v.dims}")
        factors = []
        for var in (u, v):
            units = str(var.attrs.get("units", "")).strip()
            if units not in TO_MPS:
                raise UsageError(f"{path}: {var.name} has units {units!r}; expected one of {sorted(set(TO_MPS))}")
            factors.append(TO_MPS[units])
        tdim = _time_dim(ds, u, where)
        tc = ds[tdim]
        t = decode_time(tc.values, tc.attrs.get("units", ""), tc.attrs.get("calendar", ""), f"{path}: {tdim}")
        notes = [f"{u.name}/{v.name}"] + ([first_note] if first_note else [])
        sel, height = {}, np.nan
        spatial, combine = [], []
        for d in u.dims:
            if d == tdim:
                continue
            c = ds[d] if d in ds.variables else None
            if c is not None and (_is_lat(c) or _is_lon(c)) and c.ndim == 1:
                spatial.append(d)
            elif c is not None and _is_vertical(c):
                k, height, note = _level(ds, u, d, what, where)
                sel[d] = k
                notes.append(note)
            elif c is None and d in ("x", "y", "X", "Y", "xc", "yc", "rlon", "rlat", "ni", "nj", "i", "j", "eta", "xi",
                                     "eta_rho", "xi_rho"):
                spatial.append(d)
            elif c is not None and (str(c.attrs.get("axis", "")).upper() in ("X", "Y")
                                    or str(c.attrs.get("standard_name", "")).startswith(("projection_", "grid_"))):
                spatial.append(d)
            elif ds.sizes[d] == 1:
                sel[d] = 0
            elif d == "expver" and ds.sizes[d] == 2:
                combine.append(d)
            else:
                raise UsageError(f"{path}: {u.name} varies over {d!r} ({ds.sizes[d]} values), which is not time, a "
                                 "vertical level or a horizontal axis; select one first (e.g. one ensemble member)")
        if np.isnan(height) and not sel.keys() & {d for d in u.dims if d in ds.variables and _is_vertical(ds[d])}:
            # a scalar vertical coordinate (CF: a squeezed level) is read as a vertical dimension is: any name or
            # standard_name the dimension path accepts, its units and sign (a 100 m GFS level is not 10 m wind)
            sc = _scalar_level(u, what)
            if sc is not None:
                _, height, note = _level(ds, u, sc, what, where)
                notes.append(f"scalar {note}")
        uu = u.isel(sel) if sel else u
        vv = v.isel(sel) if sel else v
        for c in list(uu.coords):                     # the chosen level's scalar coordinates are not spatial
            if c in sel:
                uu, vv = uu.drop_vars(c), vv.drop_vars(c)
        for d in combine:                             # ERA5's mixed ERA5/ERA5T files: one valid value per time
            uu = uu.isel({d: 0}).fillna(uu.isel({d: 1})) if uu.sizes[d] == 2 else uu.isel({d: 0})
            vv = vv.isel({d: 0}).fillna(vv.isel({d: 1})) if vv.sizes[d] == 2 else vv.isel({d: 0})
            notes.append(f"{d} combined")
        field = _horizontal(ds, uu, vv, t, tdim, spatial, grid_relative, factors, where, notes)
    time, lat, lon, ua, va, inside, global_lon = field
    if np.any(np.diff(time) <= 0):
        raise UsageError(f"{path}: times of the {what} fields must increase")
    if len(time) < 2:
        raise UsageError(f"{path}: {len(time)} time of the {what} field; a forecast needs at least 2")
    if np.isfinite(height) and abs(height - 10.0) > 0.5 and what == "wind":
        if height <= 0:
            raise UsageError(f"{path}: the wind level is at {height:g} m; expected a height above the surface")
        ua, va = to_10m(ua, va, height, f"{path}: height of {u.name}")
        notes.append(f"{height:g} m wind scaled to 10 m by the power law")
    land, ua, va = _fill_land(ua, va, inside, where, what)
    speed = np.nanmax(np.hypot(ua, va)) if ua.size else 0.0
    if speed > MAX_SPEED_MPS[what]:
        raise UsageError(f"{path}: the {what} reaches {speed:.4g} m/s; expected at most {MAX_SPEED_MPS[what]:g} m/s "
                         "(wrong units or a corrupt file?)")
    if land is not None and land.any():
        notes.append(f"{int(land.sum())} land (NaN/fill) cells")
    site = (float(lat[0]), float(lon[0])) if len(lat) == 1 and len(lon) == 1 and (lat[0] or lon[0]) else None
    if site is not None:
        notes.append(f"one cell at {site[0]:.3f} N, {site[1]:.3f} E: uniform about it")
    return Field(what, str(path), time, lat, lon, ua, va, land=land, inside=inside, global_lon=global_lon,
                 note="; ".join(notes), site=site)


def _horizontal(ds, u, v, t, tdim, spatial, grid_relative, factors, where, notes):
    """(time, lat, lon, u (T, Y, X), v, inside or None, global_lon) on a regular lat/lon grid."""
    if not spatial:                              # a point time series
        uu = np.asarray(u.transpose(tdim).values, float) * factors[0]
        vv = np.asarray(v.transpose(tdim).values, float) * factors[1]
        return t, np.zeros(1), np.zeros(1), uu[:, None, None], vv[:, None, None], None, False
    if len(spatial) != 2:
        raise UsageError(f"{where}: {u.name} has horizontal dims {spatial}; expected two (latitude/longitude or y/x)")
    cs = [ds[d] if d in ds.variables else None for d in spatial]
    lat_dim = next((d for d, c in zip(spatial, cs) if c is not None and _is_lat(c)), None)
    lon_dim = next((d for d, c in zip(spatial, cs) if c is not None and _is_lon(c)), None)
    if lat_dim and lon_dim:                      # rectilinear
        uu = np.asarray(u.transpose(tdim, lat_dim, lon_dim).values, float) * factors[0]
        vv = np.asarray(v.transpose(tdim, lat_dim, lon_dim).values, float) * factors[1]
        la = np.asarray(ds[lat_dim].values, float)
        lo = np.asarray(ds[lon_dim].values, float)
        if la[0] > la[-1]:
            la, uu, vv = la[::-1], uu[:, ::-1], vv[:, ::-1]
        if np.any(np.diff(la) <= 0):
            raise UsageError(f"{where}: latitudes of {u.name} are not monotonic")
        if np.any(np.abs(la) > 90) or np.any(~np.isfinite(lo)):
            raise UsageError(f"{where}: latitudes of {u.name} outside -90..90 or non-finite longitudes")
        lo, order = normalise_lon(lo)
        return t, la, lo, uu[:, :, order], vv[:, :, order], None, is_global(lo)
    return _projected(ds, u, v, tdim, spatial, grid_relative, factors, t, where, notes)


def is_global(lon: np.ndarray) -> bool:
    """Whether a sorted, regular longitude axis goes round the globe (its seam one cell wide)."""
    if len(lon) < 3:
        return False
    d = np.diff(lon)
    return bool(np.allclose(d, d.mean(), rtol=1e-3) and lon[-1] - lon[0] + d.mean() >= 360.0 - 1e-3 * d.mean())


def _projected(ds, u, v, tdim, spatial, grid_relative, factors, t, where, notes):
    """A grid with 2-D latitude/longitude: rotate grid-relative components, resample onto lat/lon."""
    ydim, xdim = spatial
    lat2 = lon2 = None
    names = str(u.attrs.get("coordinates", "")).split() + list(ds.coords) + list(ds.data_vars)
    for n in names:
        if n not in ds.variables or set(ds[n].dims) != {ydim, xdim}:
            continue
        if lat2 is None and _is_lat(ds[n]):
            lat2 = ds[n].transpose(ydim, xdim).values.astype(float)
        elif lon2 is None and _is_lon(ds[n]):
            lon2 = ds[n].transpose(ydim, xdim).values.astype(float)
    if lat2 is None or lon2 is None:
        raise UsageError(f"{where}: {u.name} varies over {spatial} but has neither 1-D latitude/longitude nor 2-D "
                         "latitude/longitude coordinates (CF 'coordinates')")
    uu = np.asarray(u.transpose(tdim, ydim, xdim).values, float) * factors[0]
    vv = np.asarray(v.transpose(tdim, ydim, xdim).values, float) * factors[1]
    centre = float(np.degrees(np.angle(np.mean(np.exp(1j * np.radians(lon2[np.isfinite(lon2)]))))))
    lon2 = centre + np.mod(lon2 - centre + 180.0, 360.0) - 180.0          # continuous across the antimeridian
    if grid_relative:
        ue, vn = _rotate(uu, vv, lat2, lon2)
        notes.append("grid-relative components rotated to east/north")
    else:
        ue, vn = uu, vv
    # the target: a regular lat/lon grid at the native spacing
    dy = np.nanmedian(np.abs(np.diff(lat2, axis=0))) if lat2.shape[0] > 1 else 0.1
    dx_m = np.nanmedian(np.hypot(np.diff(lat2, axis=1), np.diff(lon2, axis=1) * np.cos(np.radians(lat2[:, 1:]))))
    step = float(max(min(dy if dy > 0 else dx_m, dx_m if dx_m > 0 else dy), 1e-4))
    la_lo, la_hi = float(np.nanmin(lat2)), float(np.nanmax(lat2))
    lo_lo, lo_hi = float(np.nanmin(lon2)), float(np.nanmax(lon2))
    ny = int(min(MAX_REGRID, np.ceil((la_hi - la_lo) / step) + 1))
    mid = np.cos(np.radians(np.clip(0.5 * (la_lo + la_hi), -85, 85)))
    nx = int(min(MAX_REGRID, np.ceil((lo_hi - lo_lo) * mid / step) + 1))
    la = np.linspace(la_lo, la_hi, max(ny, 2))
    lo = np.linspace(lo_lo, lo_hi, max(nx, 2))
    LO, LA = np.meshgrid(lo, la)
    gm = u.attrs.get("grid_mapping")
    xc = ds[xdim] if xdim in ds.variables else None
    yc = ds[ydim] if ydim in ds.variables else None
    if gm and gm in ds.variables and xc is not None and yc is not None:
        fi, fj = _fractional_indices(ds[gm].attrs, xc, yc, LO, LA, lat2, lon2, where)
        inside = np.isfinite(fi) & np.isfinite(fj)
        notes.append(f"resampled from the {ds[gm].attrs.get('grid_mapping_name', gm)} grid onto {len(la)} x {len(lo)} "
                     "lat/lon cells")
        out_u, out_v = _bilinear(ue, fi, fj), _bilinear(vn, fi, fj)
    else:
        out_u, out_v, inside = _triangulated(ue, vn, lat2, lon2, LA, LO)
        notes.append(f"resampled from the curvilinear grid onto {len(la)} x {len(lo)} lat/lon cells (triangulation)")
    lo_n, order = normalise_lon(lo)
    if len(order) != len(lo) or np.any(np.diff(order) < 0):
        # the resampled grid straddles the antimeridian: keep it continuous (the forecast centres on the fix)
        lo_n, order = lo, np.arange(len(lo))
    return t, la, lo_n, out_u[:, :, order], out_v[:, :, order], inside[:, order], False


def _rotate(u, v, lat2, lon2):
    """Grid-relative (x, y) components to (east, north) by the angle of the grid's x axis."""
    dlon = np.gradient(lon2, axis=1) * np.cos(np.radians(lat2))
    dlat = np.gradient(lat2, axis=1)
    a = np.arctan2(dlat, dlon)                    # x axis, counter-clockwise from east
    c, s = np.cos(a)[None], np.sin(a)[None]
    return u * c - v * s, u * s + v * c


def _fractional_indices(gm_attrs, xc, yc, LO, LA, lat2, lon2, where):
    """Fractional (row, column) of lon/lat points on the projected grid of ``gm_attrs`` (CF)."""
    import pyproj

    try:
        crs = pyproj.CRS.from_cf({k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in gm_attrs.items()})
    except (pyproj.exceptions.CRSError, KeyError, ValueError, TypeError) as exc:
        raise UsageError(f"{where}: grid_mapping {gm_attrs.get('grid_mapping_name', '?')!r} is not a CF projection "
                         f"pyproj reads ({str(exc)[:100]})") from None
    tr = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    x, y = tr.transform(LO, LA)
    xs = np.asarray(xc.values, float) * LENGTH_TO_M.get(str(xc.attrs.get("units", "m")).strip().lower(), 1.0)
    ys = np.asarray(yc.values, float) * LENGTH_TO_M.get(str(yc.attrs.get("units", "m")).strip().lower(), 1.0)
    _agrees(crs, xs, ys, lat2, lon2, gm_attrs.get("grid_mapping_name", "?"), where)
    fj = np.interp(x, xs, np.arange(len(xs)), left=np.nan, right=np.nan) if xs[-1] > xs[0] else \
        np.interp(x, xs[::-1], np.arange(len(xs))[::-1], left=np.nan, right=np.nan)
    fi = np.interp(y, ys, np.arange(len(ys)), left=np.nan, right=np.nan) if ys[-1] > ys[0] else \
        np.interp(y, ys[::-1], np.arange(len(ys))[::-1], left=np.nan, right=np.nan)
    return fi, fj


def _agrees(crs, xs, ys, lat2, lon2, name, where):
    """Refuse a file whose 2-D latitude/longitude and grid_mapping place its cells apart by more than
    one cell: resampling through the mapping would move the field by that much (a wrong earth radius,
    a wrong false easting, a mapping copied from another grid)."""
    import pyproj

    ky, kx = max(1, len(ys) // 60), max(1, len(xs) // 60)          # at most ~60 x 60 cells checked
    X, Y = np.meshgrid(xs[::kx], ys[::ky])
    lo, la = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(X, Y)
    la2, lo2 = lat2[::ky, ::kx], lon2[::ky, ::kx]
    gap = _km(la, lo, la2, lo2)
    cell = float(np.nanmedian(_km(lat2[:-1, :-1], lon2[:-1, :-1], lat2[1:, 1:], lon2[1:, 1:]))) / np.sqrt(2.0)
    worst = float(np.nanmax(gap)) if np.isfinite(gap).any() else np.inf
    if not worst <= max(cell, 1e-3):
        raise UsageError(f"{where}: the file's 2-D latitude/longitude and its {name} grid_mapping disagree: the "
                         f"mapping puts cells up to {worst:.1f} km from the coordinates' positions (a cell is "
                         f"{cell:.2f} km); expected them to agree within a cell: check the mapping's parameters "
                         "(earth radius or ellipsoid, origin, false easting/northing) or drop the grid_mapping "
                         "attribute so the 2-D coordinates alone are used")


def _km(la1, lo1, la2, lo2):
    """Great-circle distance (km) between points on the sphere (haversine: exact at short range)."""
    p1, p2, dl = np.radians(la1), np.radians(la2), np.radians(lo2 - lo1)
    h = np.sin(0.5 * (p2 - p1)) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(0.5 * dl) ** 2
    return 2.0 * 6371.0 * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


def _bilinear(a, fi, fj):
    """(T, Y', X') bilinear samples of ``a`` (T, Y, X) at fractional indices; NaN outside."""
    out = np.full((a.shape[0],) + fi.shape, np.nan)
    ok = np.isfinite(fi) & np.isfinite(fj)
    i0 = np.clip(np.floor(fi[ok]).astype(int), 0, a.shape[1] - 2)
    j0 = np.clip(np.floor(fj[ok]).astype(int), 0, a.shape[2] - 2)
    wi, wj = fi[ok] - i0, fj[ok] - j0
    out[:, ok] = ((1 - wi) * (1 - wj) * a[:, i0, j0] + (1 - wi) * wj * a[:, i0, j0 + 1]
                  + wi * (1 - wj) * a[:, i0 + 1, j0] + wi * wj * a[:, i0 + 1, j0 + 1])
    return out


def _triangulated(u, v, lat2, lon2, LA, LO):
    from scipy.interpolate import LinearNDInterpolator

    ok = np.isfinite(lat2) & np.isfinite(lon2)
    pts = np.stack([lon2[ok], lat2[ok] * 1.0], axis=1)
    vals = np.concatenate([u[:, ok].T, v[:, ok].T, np.ones((ok.sum(), 1))], axis=1)     # (N, 2T + 1)
    out = LinearNDInterpolator(pts, vals)(LO.ravel(), LA.ravel())                   # (P, 2T + 1)
    T = u.shape[0]
    out = out.T.reshape(2 * T + 1, *LA.shape)
    return out[:T], out[T:2 * T], np.isfinite(out[-1])


def _fill_land(u, v, inside, where, what):
    """The product's land (cells NaN at some time, inside the domain) and the fields with NaN cells
    filled from the nearest valid cell."""
    from scipy.ndimage import distance_transform_edt

    bad = ~(np.isfinite(u) & np.isfinite(v))
    if not bad.any():
        return (np.zeros(u.shape[1:], bool) if u.shape[1:] != (1, 1) else None), u, v
    if u.shape[1:] == (1, 1):
        raise UsageError(f"{where}: the {what} time series holds NaN or fill values")
    cells = bad.any(axis=0)
    if cells.all():
        raise UsageError(f"{where}: every cell of the {what} field is NaN/fill at some time (no valid data)")
    _, (iy, ix) = distance_transform_edt(cells, return_indices=True)
    u = np.where(cells[None], u[:, iy, ix], u)
    v = np.where(cells[None], v[:, iy, ix], v)
    land = cells if inside is None else cells & inside
    return land, u, v
