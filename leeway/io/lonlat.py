"""Pipeline predictions in geographic coordinates: every east/north position of a predictions file
(forecasts, truth, origins; metres in the site's local tangent plane) as latitude/longitude, with
the forecast valid times on a CF epoch -- what a SAR user loads beside an OpenDrift run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from leeway.errors import UsageError


def predictions_lonlat(pred: xr.Dataset, observations: xr.Dataset) -> xr.Dataset:
    """``pred`` (prediction (mode, window, lead, xy), truth, origin, origin_time_s: seconds since
    1970-01-01 UTC) in lat/lon; the frame (origin, height) is the observations' site (the lake
    ingest's attributes ``origin_lat_deg``, ``origin_lon_deg``, ``origin_height_m``)."""
    from leeway.geo import LocalFrame

    for k in ("origin_lat_deg", "origin_lon_deg", "origin_height_m"):
        if k not in observations.attrs:
            raise UsageError(f"observations: no attribute {k!r} (a dataset with one site frame, written by stage "
                             "ingest; a drifter set's frames are per track)")
    for v in ("prediction", "truth", "origin", "origin_time_s"):
        if v not in pred:
            raise UsageError(f"predictions: no variable {v!r} (a data/<dataset>/predictions/<model>/*.nc file?)")
    frame = LocalFrame(float(observations.attrs["origin_lat_deg"]), float(observations.attrs["origin_lon_deg"]),
                       float(observations.attrs["origin_height_m"]))

    def geo(a: xr.DataArray, what: str):
        lat, lon, _ = frame.to_geodetic(a.sel(xy="east").values.astype(float), a.sel(xy="north").values.astype(float))
        dims = tuple(d for d in a.dims if d != "xy")
        return {f"{what}_lat": (dims, lat, {"standard_name": "latitude", "units": "degrees_north",
                                            "long_name": f"{what}: latitude (WGS84)"}),
                f"{what}_lon": (dims, lon, {"standard_name": "longitude", "units": "degrees_east",
                                            "long_name": f"{what}: longitude (WGS84)"})}

    units = "seconds since 1970-01-01 00:00:00"
    valid = pred.origin_time_s.values[:, None] + pred.lead.values[None, :]
    out = xr.Dataset(
        {**geo(pred.prediction, "prediction"), **geo(pred.truth, "truth"), **geo(pred.origin, "origin"),
         "time": (("window", "lead"), valid, {"standard_name": "time", "units": units,
                                              "long_name": "valid time of the forecast position"}),
         "origin_time": ("window", pred.origin_time_s.values.astype(float),
                         {"standard_name": "forecast_reference_time", "units": units,
                          "long_name": "forecast origin (last fix used)"})},
        coords={"mode": pred.mode, "lead": pred.lead},
        attrs={**{k: v for k, v in pred.attrs.items() if isinstance(v, (str, int, float))},
               "Conventions": "CF-1.11", "frame_origin_lat_deg": frame.lat_deg, "frame_origin_lon_deg": frame.lon_deg,
               **({"start_utc": observations.attrs["start_utc"]} if "start_utc" in observations.attrs else {})})
    if not np.isfinite(out.prediction_lat.values).all() and np.isfinite(pred.prediction.values).all():
        raise UsageError("predictions: positions did not convert (outside the frame's validity?)")
    return out


def write_predictions_lonlat(pred_path: str | Path, observations_path: str | Path, out: str | Path) -> Path:
    from leeway.io import atomic_path

    pred_path, observations_path, out = Path(pred_path), Path(observations_path), Path(out)
    for p in (pred_path, observations_path):
        if not p.is_file():
            raise UsageError(f"{p}: no such file (`dvc repro` makes the pipeline's predictions and observations)")
    with xr.open_dataset(pred_path) as pred, xr.open_dataset(observations_path, decode_times=False) as obs:
        ds = predictions_lonlat(pred.load(), obs)
    with atomic_path(out) as tmp:
        ds.to_netcdf(tmp)
    return out
