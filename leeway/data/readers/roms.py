"""ROMS output (and other staggered Arakawa C-grids of that layout): NorKyst-800, MET Norway's
Nordic-4km, most regional ocean models' files as they are served.

ROMS stores the current's components on their own grids, ``u`` on ``(eta_u, xi_u)`` between rho
points along xi, ``v`` on ``(eta_v, xi_v)`` between rho points along eta, in the grid's own
directions, over terrain-following ``s_rho`` levels, with no standard names.  :func:`roms_current`
turns that into a CF product's layout, so that :func:`leeway.data.readers.products.read_product` resamples,
fills land and checks it as it does a projected netCDF grid:

* **to rho points**: u averaged over its two neighbours along xi, v along eta (ROMS's own
  interpolation); the outermost ring of rho points, which has only one neighbour, is dropped;
* **the surface**: the ``s_rho`` level nearest 0 (the top of the water column);
* **to east/north** by the grid's ``angle`` (radians, from east to the xi axis, counter-clockwise):
  east = u cos(angle) - v sin(angle), north = u sin(angle) + v cos(angle);
* **land**: ``mask_rho`` = 0 (and a u or v cell masked by ``mask_u``/``mask_v``) is NaN, the
  product's land;
* **time**: ``ocean_time`` (or any CF time axis of ``u``).

A file with ``u``/``v`` on staggered dimensions but no ``angle``, no ``mask_rho``, or no
``lat_rho``/``lon_rho`` is refused naming what is missing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leeway.errors import UsageError

U_DIMS, V_DIMS = ("eta_u", "xi_u"), ("eta_v", "xi_v")


def is_roms(ds) -> bool:
    """``u`` and ``v`` on ROMS's staggered u and v grids."""
    return all(n in ds.data_vars for n in ("u", "v")) and set(U_DIMS) <= set(ds["u"].dims) \
        and set(V_DIMS) <= set(ds["v"].dims)


def _surface(ds, var, where: str):
    """``var`` at its level nearest the surface (s_rho nearest 0), and the note saying which."""
    levels = [d for d in var.dims if d.startswith("s_")]
    if not levels:
        return var, None
    d = levels[0]
    s = np.asarray(ds[d].values, float) if d in ds.variables else np.arange(ds.sizes[d]) - ds.sizes[d] + 1.0
    if np.nanmax(s) > 1e-6 or np.nanmin(s) < -1 - 1e-6:
        raise UsageError(f"{where}: {var.name}'s level {d} runs from {np.nanmin(s):g} to {np.nanmax(s):g}; expected "
                         "ROMS's s-coordinate in [-1, 0] (0 at the surface)")
    k = int(np.argmax(s))
    return var.isel({d: k}), f"{d} level {k} (s = {s[k]:g}, the surface)"


def roms_current(ds, path: str | Path):
    """The surface current of a ROMS file ``ds`` as an in-memory Dataset in a CF product's layout
    (eastward/northward_sea_water_velocity on (time, eta, xi) with 2-D latitude/longitude), and a
    note of what was done; a UsageError naming the file and what is missing."""
    import xarray as xr

    where = str(path)
    missing = [n for n in ("angle", "mask_rho", "lat_rho", "lon_rho") if n not in ds.variables]
    if missing:
        raise UsageError(f"{where}: ROMS u/v on staggered grids but no {', '.join(missing)}; expected the rho grid's "
                         "lat_rho/lon_rho, its angle (radians, east to xi) and its land mask mask_rho")
    u, v = ds["u"], ds["v"]
    tdims = [d for d in u.dims if d not in U_DIMS and not d.startswith("s_")]
    if len(tdims) != 1:
        raise UsageError(f"{where}: ROMS u has dims {u.dims}; expected (time, s_rho, eta_u, xi_u)")
    tdim = tdims[0]
    u, note_u = _surface(ds, u, where)
    v, _ = _surface(ds, v, where)
    ua = u.transpose(tdim, *U_DIMS).values.astype(float)
    va = v.transpose(tdim, *V_DIMS).values.astype(float)
    for name, a in (("mask_u", ua), ("mask_v", va)):
        if name in ds.variables:
            a[:, np.asarray(ds[name].values) == 0] = np.nan
    ny, nx = ds["lat_rho"].shape
    if ua.shape[1:] != (ny, nx - 1) or va.shape[1:] != (ny - 1, nx):
        raise UsageError(f"{where}: ROMS u {ua.shape[1:]} and v {va.shape[1:]} do not stagger the rho grid "
                         f"({ny}, {nx}); expected u ({ny}, {nx - 1}) and v ({ny - 1}, {nx})")
    # to the interior rho points: u between its xi neighbours, v between its eta neighbours
    ur = 0.5 * (ua[:, 1:-1, :-1] + ua[:, 1:-1, 1:])
    vr = 0.5 * (va[:, :-1, 1:-1] + va[:, 1:, 1:-1])
    inner = (slice(1, -1), slice(1, -1))
    ang = np.asarray(ds["angle"].values, float)[inner]
    east = ur * np.cos(ang) - vr * np.sin(ang)
    north = ur * np.sin(ang) + vr * np.cos(ang)
    land = np.asarray(ds["mask_rho"].values)[inner] == 0
    east[:, land], north[:, land] = np.nan, np.nan
    units = str(ds["u"].attrs.get("units", "m s-1")).strip()
    units = {"meter second-1": "m s-1", "metre second-1": "m s-1"}.get(units, units)
    dims = (tdim, "eta", "xi")
    coords = {tdim: ds[tdim].variable,
              "lat": (("eta", "xi"), np.asarray(ds["lat_rho"].values, float)[inner],
                      {"units": "degrees_north", "standard_name": "latitude"}),
              "lon": (("eta", "xi"), np.asarray(ds["lon_rho"].values, float)[inner],
                      {"units": "degrees_east", "standard_name": "longitude"})}
    out = xr.Dataset({"u_east": (dims, east, {"standard_name": "eastward_sea_water_velocity", "units": units}),
                      "v_north": (dims, north, {"standard_name": "northward_sea_water_velocity", "units": units})},
                     coords=coords)
    note = "ROMS u/v averaged to rho points, rotated to east/north by angle" + (f", {note_u}" if note_u else "")
    return out, note
