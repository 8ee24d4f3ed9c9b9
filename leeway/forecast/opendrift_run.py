"""OpenDrift's Leeway as the forecaster (``model = "opendrift"``): the same forcing written to CF
netCDF for its generic reader, its own element perturbations and jibing, no forcing errors
(OpenDrift adds none). OpenDrift strands elements on its global coastline (GSHHG via
roaring-landmask); a stranded element stays where it stranded, as ours do."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from leeway.errors import UsageError
from leeway.leeway_table import LeewayCategory


def _opendrift_axes(f, lat0: float, lon0: float):
    """(lat, lon, u, v) of a field as OpenDrift's CF reader takes it: a point series as a uniform
    3 x 3 grid about the fix; longitudes in one convention without a seam inside the grid
    (-180..180, or 0..360 for a grid across the antimeridian), no wrap columns."""
    from leeway.data.fields import normalise_lon

    if not f.gridded:
        lat, lon = lat0 + np.array([-0.2, 0.0, 0.2]), lon0 + np.array([-0.4, 0.0, 0.4])
        rep = lambda a: np.broadcast_to(a, (a.shape[0], 3, 3))
        lat, u, v = np.clip(lat, -89.9, 89.9), rep(f.u), rep(f.v)
    else:
        keep = slice(1, -1) if f.global_lon else slice(None)
        lat, lon, u, v = f.lat, f.lon[keep], f.u[..., keep], f.v[..., keep]
    for centre in (0.0, 180.0):
        lo, idx = normalise_lon(lon, centre)
        d = np.diff(lo)
        if len(lo) < 2 or np.all(d < 2.0 * np.median(d)) or (f.gridded and f.global_lon):
            return lat, lo, u[..., idx], v[..., idx]
    return lat, lon, u, v


def _cf_forcing_file(forcing, path: Path, lat0: float, lon0: float) -> None:
    """Each field of ``forcing`` as a CF netCDF OpenDrift's generic reader reads."""
    import xarray as xr

    names = {"wind": ("eastward_wind", "northward_wind"),
             "current": ("eastward_sea_water_velocity", "northward_sea_water_velocity")}
    for f in (forcing.wind, forcing.current):
        ue, vn = names[f.what]
        lat, lon, u, v = _opendrift_axes(f, lat0, lon0)
        ds = xr.Dataset(
            {ue: (("time", "lat", "lon"), np.asarray(u, np.float32), {"standard_name": ue, "units": "m s-1"}),
             vn: (("time", "lat", "lon"), np.asarray(v, np.float32), {"standard_name": vn, "units": "m s-1"})},
            coords={"time": ("time", f.time.astype(float), {"standard_name": "time", "units": "seconds since 1970-01-01 00:00:00"}),
                    "lat": ("lat", lat, {"standard_name": "latitude", "units": "degrees_north"}),
                    "lon": ("lon", lon, {"standard_name": "longitude", "units": "degrees_east"})},
            attrs={"Conventions": "CF-1.11"})
        ds.to_netcdf(path / f"{f.what}.nc")


def opendrift_ensemble(forcing, cat: LeewayCategory, lat0: float, lon0: float, t0: float, n_steps: int, settings,
                       land: bool = True):
    """OpenDrift's Leeway: positions (n_steps + 1, M) in degrees at t0 + k dt_s (longitudes
    continuous about the fix) and statuses (:class:`leeway.forecast.trajectory_ensemble.Ensemble`)."""
    import logging
    from datetime import UTC, datetime, timedelta

    from opendrift.models.leeway import Leeway
    from opendrift.readers import reader_netCDF_CF_generic

    from leeway.forecast.land import ACTIVE, OUTSIDE, STRANDED
    from leeway.forecast.trajectory_ensemble import Ensemble

    if cat.std_mode != "table":
        raise UsageError("--model opendrift runs OpenDrift's own table categories; give a catalogue --object or "
                         "--category")
    logging.getLogger("opendrift").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory(prefix="leeway-opendrift-") as tmp:
        _cf_forcing_file(forcing, Path(tmp), lat0, lon0)
        o = Leeway(loglevel=50)
        o.add_reader([reader_netCDF_CF_generic.Reader(str(Path(tmp) / f"{w}.nc")) for w in ("wind", "current")])
        if land:
            o.set_config("general:coastline_action", "stranding")
        else:
            o.set_config("general:use_auto_landmask", False)
            o.set_config("environment:fallback:land_binary_mask", 0)
        start = datetime.fromtimestamp(float(t0), UTC).replace(tzinfo=None)
        objtype = next((k for k, v in o.leewayprop.items() if v["OBJKEY"] == cat.key), None)
        if objtype is None:
            raise UsageError(f"OpenDrift has no Leeway category {cat.key!r}")
        np.random.seed(settings.seed)                     # OpenDrift draws from numpy's global generator
        o.seed_elements(lon=lon0, lat=lat0, number=settings.members, time=start, object_type=objtype)
        o.run(duration=timedelta(seconds=n_steps * settings.dt_s), time_step=settings.dt_s,
              time_step_output=settings.dt_s)
        la = np.asarray(o.result.lat.values, float).T       # (time, members)
        lo = np.asarray(o.result.lon.values, float).T
        st = o.result.status
        names = dict(zip(np.atleast_1d(st.attrs.get("flag_values", [])).tolist(),
                         str(st.attrs.get("flag_meanings", "")).split()))
        raw = np.asarray(st.values, float).T
    code = {"active": ACTIVE, "stranded": STRANDED}
    status = np.zeros(la.shape, np.uint8)
    fin = np.isfinite(raw)
    status[fin] = [code.get(names.get(int(x), ""), OUTSIDE) for x in raw[fin]]
    last_active = np.isfinite(la[-1]) & (status[-1] == ACTIVE)
    if la.shape[0] < n_steps + 1 and not last_active.any():    # every element deactivated: OpenDrift stops there
        pad = n_steps + 1 - la.shape[0]
        held = lambda a: np.concatenate([a, np.full((pad, a.shape[1]), np.nan)])
        la, lo, raw = held(la), held(lo), held(raw)
        fin = np.isfinite(raw)
        status = np.concatenate([status, np.zeros((pad, status.shape[1]), np.uint8)])
    if la.shape[0] != n_steps + 1 or not np.isfinite(la[0]).all():
        raise UsageError(f"OpenDrift's run stopped early ({la.shape[0] - 1} of {n_steps} steps)")
    for k in range(1, la.shape[0]):                         # deactivated: held at the last position and status
        gone = ~np.isfinite(la[k])
        la[k] = np.where(gone, la[k - 1], la[k])
        lo[k] = np.where(gone, lo[k - 1], lo[k])
        status[k] = np.where(gone | ~fin[k], status[k - 1], status[k])
    lo = lon0 + np.mod(lo - lon0 + 180.0, 360.0) - 180.0    # continuous about the fix, as our ensemble
    return Ensemble(la, lo, status)
