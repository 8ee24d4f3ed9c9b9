"""GRIB forcing (GRIB2, and GRIB1 alike) through cfgrib and ecCodes: ECMWF's open data (``10u``/``10v``),
GFS ``pgrb2`` files (``UGRD``/``VGRD`` at 10 m above ground), a national weather service's wind.

:func:`open_grib` turns the file's messages of one field into the layout of a CF netCDF product, so
that :func:`leeway.data.readers.products.read_product` finds, checks and converts it exactly as it does a
netCDF file (the same level choice, power law, units, longitudes, land and plausibility checks):

* **which messages**: wind is the u/v pair (``standard_name`` eastward/northward_wind, as ecCodes
  names every u/v wind parameter) on ``heightAboveGround`` levels (or ``surface`` for the 10 m
  parameters of older files); the level nearest 10 m is taken, another height is scaled to 10 m
  by the power law downstream; isobaric levels are not wind at the surface. Current is the
  ``ucurr``/``vcurr`` pair (eastward/northward_sea_water_velocity), its shallowest level;
* **time**: every message's valid time (reference time + step): the steps of one run, or several
  runs' analyses, sorted; two messages of the same valid time (overlapping runs) are refused;
* **ensembles**: a file of several members is refused (pick one: ``grib_copy -w number=0``);
* **grid**: regular lat/lon grids as they are; a projected grid's 2-D latitude/longitude, its u/v
  grid-relative where ecCodes says so (``uvRelativeToGrid``), rotated downstream.

Errors name the file, what was found and what was expected.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leeway.errors import UsageError

SUFFIXES = (".grib2", ".grb2", ".grib", ".grb", ".grib1", ".grb1")
COMPONENTS = {"wind": (("eastward_wind",), ("northward_wind",)),
              "current": (("eastward_sea_water_velocity",), ("northward_sea_water_velocity",))}
SHORT_NAMES = {"wind": (("10u", "u", "100u", "u10", "ugrd"), ("10v", "v", "100v", "v10", "vgrd")),
               "current": (("ucurr", "uoe"), ("vcurr", "von"))}
LEVELS = {"wind": ("heightAboveGround", "surface"), "current": ("depthBelowSea", "oceanSurface", "surface")}


def is_grib(path: str | Path) -> bool:
    """A GRIB file: by its suffix, or by its first bytes (``GRIB``) whatever its name."""
    path = Path(path)
    if path.suffix.lower() in SUFFIXES:
        return True
    try:
        with path.open("rb") as f:
            return f.read(4) == b"GRIB"
    except OSError:
        return False


def _open_all(path: Path) -> list:
    import cfgrib
    import xarray as xr

    try:
        with xr.set_options(use_new_combine_kwarg_defaults=True):
            return cfgrib.open_datasets(str(path), backend_kwargs={"indexpath": "", "read_keys": ["uvRelativeToGrid"]},
                                        cache=False)
    except Exception as exc:          # ecCodes raises its own types for a corrupt file
        raise UsageError(f"{path}: not a readable GRIB file ({type(exc).__name__}: {str(exc)[:120]})") from None


def _component(var, what: str, k: int) -> bool:
    sn = str(var.attrs.get("standard_name", "")).lower()
    short = str(var.attrs.get("GRIB_shortName", "")).lower()
    return sn in COMPONENTS[what][k] or short in SHORT_NAMES[what][k]


def _height_m(ds, var, what: str) -> np.ndarray | None:
    """The levels of ``var`` in metres (positive up for wind, down for current), or None if its
    level type is not one this field is read on."""
    tol = str(var.attrs.get("GRIB_typeOfLevel", ""))
    if tol not in LEVELS[what]:
        return None
    if tol == "surface":
        short = str(var.attrs.get("GRIB_shortName", "")).lower()
        return np.array([10.0 if what == "wind" and short.startswith("10") else 0.0])
    c = ds[tol] if tol in ds.coords else None
    return np.atleast_1d(np.asarray(c.values, float)) if c is not None else np.array([0.0])


def _found(dss: list) -> str:
    seen = sorted({f"{v.attrs.get('GRIB_shortName', n)} ({v.attrs.get('GRIB_typeOfLevel', '?')})"
                   for ds in dss for n, v in ds.data_vars.items()})
    return ", ".join(seen[:12]) + (f" and {len(seen) - 12} more" if len(seen) > 12 else "") if seen else "no messages"


def open_grib(path: str | Path, what: str):
    """The ``what`` ("wind" or "current") of a GRIB file as an in-memory xarray Dataset in a CF
    netCDF product's layout (numeric CF time of the valid times, latitude/longitude, the level as a
    vertical coordinate in metres), or a UsageError naming the file and what was found."""
    import xarray as xr

    path = Path(path)
    dss = _open_all(path)
    cands = []
    for ds in dss:
        us = [n for n, v in ds.data_vars.items() if _component(v, what, 0) and _height_m(ds, v, what) is not None]
        vs = [n for n, v in ds.data_vars.items() if _component(v, what, 1) and _height_m(ds, v, what) is not None]
        for un in us:
            for vn in vs:
                if ds[un].attrs.get("GRIB_typeOfLevel") == ds[vn].attrs.get("GRIB_typeOfLevel") \
                        and ds[un].dims == ds[vn].dims:
                    h = _height_m(ds, ds[un], what)
                    score = np.min(np.abs(h - 10.0)) if what == "wind" else np.min(h)
                    cands.append((float(score), ds, un, vn, h))
    if not cands:
        expected = ("10 m wind: u/v (10u/10v, UGRD/VGRD) on heightAboveGround levels" if what == "wind" else
                    "a surface current: ucurr/vcurr")
        raise UsageError(f"{path}: no {what} variables: the GRIB messages hold {_found(dss)}; expected {expected}")
    _, ds, un, vn, h = min(cands, key=lambda c: c[0])
    u, v = ds[un], ds[vn]
    if "number" in u.dims and u.sizes["number"] > 1:
        raise UsageError(f"{path}: {un}/{vn} come as {u.sizes['number']} ensemble members; expected one forecast "
                         "(select a member first, e.g. `grib_copy -w number=0 in.grib2 out.grib2`)")
    if "number" in u.dims:
        u, v = u.isel(number=0), v.isel(number=0)
    tol = str(u.attrs.get("GRIB_typeOfLevel"))
    tdims = [d for d in ("time", "step") if d in u.dims]
    vt = ds["valid_time"] if "valid_time" in ds.coords else None
    if vt is None:
        raise UsageError(f"{path}: {un} has no valid time; expected messages with a reference time and step")
    keep = [d for d in u.dims if d not in tdims]
    ua, va = (x.transpose(*tdims, *keep).values.reshape((-1,) + tuple(u.sizes[d] for d in keep)) for x in (u, v))
    vt = vt.transpose(*[d for d in tdims if d in vt.dims]).values.reshape(-1) if tdims else np.atleast_1d(vt.values)
    secs = vt.astype("datetime64[s]").astype(np.int64).astype(float)
    order = np.argsort(secs, kind="stable")
    secs, ua, va = secs[order], ua[order], va[order]
    if np.any(np.diff(secs) == 0):
        t = np.datetime64(int(secs[np.flatnonzero(np.diff(secs) == 0)[0]]), "s")
        raise UsageError(f"{path}: two {un} messages are valid at {t}Z (overlapping forecast runs); expected one "
                         "message per valid time (one run's steps, or analyses)")
    dims = ["time"] + keep
    level_dim = tol if tol in keep else None
    coords = {"time": ("time", secs, {"units": "seconds since 1970-01-01 00:00:00", "standard_name": "time",
                                      "calendar": "proleptic_gregorian"})}
    for c in ("latitude", "longitude"):
        if c in ds.coords:
            coords[c] = (ds[c].dims, ds[c].values, {"units": "degrees_north" if c == "latitude" else "degrees_east",
                                                     "standard_name": c})
    vert = {"units": "m", "axis": "Z", "positive": "up" if what == "wind" else "down",
            "standard_name": "height" if what == "wind" else "depth"}
    if level_dim is not None:
        coords[level_dim] = (level_dim, h, vert)
    else:
        coords["height" if what == "wind" else "depth"] = ((), float(h[0]), vert)
    relative = int(u.attrs.get("GRIB_uvRelativeToGrid", 0) or 0) == 1 and ds["latitude"].ndim == 2
    names = ({"wind": ("x_wind", "y_wind"), "current": ("x_sea_water_velocity", "y_sea_water_velocity")}[what]
             if relative else tuple(n[0] for n in COMPONENTS[what]))
    attrs = lambda var, sn: {"units": "m s-1", "standard_name": sn,
                             "long_name": f"{var.attrs.get('GRIB_name', var.name)} (GRIB {var.attrs.get('GRIB_shortName')}"
                                          f", {tol})"}
    out = xr.Dataset({un: (dims, ua.astype(float), attrs(u, names[0])), vn: (dims, va.astype(float), attrs(v, names[1]))},
                     coords=coords, attrs={"source": f"GRIB {path.name}"})
    for x in dss:
        x.close()
    return out
