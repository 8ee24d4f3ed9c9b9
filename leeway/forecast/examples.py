"""The example inputs of `leeway forecast` in ``data/examples/`` (written by this module, so they
can be made again): a last fix, and one 12-hour wind and current forecast both as a point time
series (CSV) and as gridded CF netCDF fields (what a met/ocean service would deliver).

The example site is in the North Sea west of Norway (59.95 N, 4.30 E); the grid (59.5-60.5 N,
3.3-5.7 E) reaches the coast, and its current is missing (fill value) on land as an ocean model's is.
Wind: 7 -> 11 m/s veering from south-west to west; current: 0.08 m/s north plus an M2 tidal ellipse
of 0.2 m/s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.utc import format_utc, parse_utc

LAT, LON = 59.95, 4.30
START = "2024-06-15T12:00:00Z"
HOURS = 12


def series(t_s: np.ndarray, lat=LAT, lon=LON):
    """10 m wind and current (east, north; m/s) at times ``t_s`` after START and positions."""
    h = t_s / 3600.0
    speed = 7.0 + 4.0 * h / HOURS + 0.5 * (lat - LAT) * 10
    towards = np.deg2rad(45.0 + 45.0 * h / HOURS + 2.0 * (lon - LON) * 10)   # from SW, veering to W
    we, wn = speed * np.sin(towards), speed * np.cos(towards)
    phase = 2 * np.pi * h / 12.42
    ce, cn = 0.2 * np.cos(phase) + 0 * lat, 0.08 + 0.1 * np.sin(phase) + 0 * lon
    return we, wn, ce, cn


def write_examples(folder: str | Path) -> list[Path]:
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    t0 = parse_utc(START)
    fixes = [(t0 - 600 * (3 - k), LAT - 0.0012 * (3 - k), LON - 0.0018 * (3 - k)) for k in range(4)]
    (out / "fix.csv").write_text("time,lat,lon\n" + "".join(f"{format_utc(t, 0)},{a:.5f},{b:.5f}\n"
                                                          for t, a, b in fixes))
    t = np.arange(0, HOURS * 3600 + 1, 1800.0)
    we, wn, ce, cn = series(t)
    rows = ["time,wind_east_mps,wind_north_mps,current_east_mps,current_north_mps"]
    rows += [f"{format_utc(t0 + s, 0)},{a:.3f},{b:.3f},{c:.3f},{d:.3f}" for s, a, b, c, d in zip(t, we, wn, ce, cn)]
    (out / "forcing_point.csv").write_text("\n".join(rows) + "\n")
    lat = np.round(np.arange(LAT - 0.45, LAT + 0.551, 0.05), 3)
    lon = np.round(np.arange(LON - 1.0, LON + 1.401, 0.1), 3)
    th = np.arange(0, HOURS * 3600 + 1, 3600.0)
    T, Y, X = np.meshgrid(th, lat, lon, indexing="ij")
    we, wn, ce, cn = series(T, Y, X)
    # as an ocean model delivers it: no current on land (GSHHG at the cell centres), written as the fill value
    from leeway.forecast.land import on_land

    wet = ~on_land(*np.meshgrid(lat, lon, indexing="ij"))
    ce, cn = np.where(wet, ce, np.nan), np.where(wet, cn, np.nan)
    vel = lambda a, name, long: (("time", "lat", "lon"), a.astype(np.float32),  # noqa: E731
                                 {"standard_name": name, "units": "m s-1", "long_name": long})
    ds = xr.Dataset(
        {"x_wind": vel(we, "eastward_wind", "10 m wind, east"), "y_wind": vel(wn, "northward_wind", "10 m wind, north"),
         "uo": vel(ce, "eastward_sea_water_velocity", "surface current, east"),
         "vo": vel(cn, "northward_sea_water_velocity", "surface current, north")},
        coords={"time": ("time", (t0 + th).astype(float), {"standard_name": "time", "units":
                                                           "seconds since 1970-01-01 00:00:00", "calendar": "standard"}),
                "lat": ("lat", lat, {"standard_name": "latitude", "units": "degrees_north"}),
                "lon": ("lon", lon, {"standard_name": "longitude", "units": "degrees_east"}),
                "height": ((), 10.0, {"standard_name": "height", "units": "m", "positive": "up"})},
        attrs={"Conventions": "CF-1.11", "title": "leeway example forcing forecast (synthetic)",
               "source": "leeway.forecast.examples"})
    ds["x_wind"].attrs["coordinates"] = "height"
    fill = {"_FillValue": np.float32(-32767.0)}
    ds.to_netcdf(out / "forcing_grid.nc", encoding={"uo": fill, "vo": fill, "x_wind": {"_FillValue": None},
                                                    "y_wind": {"_FillValue": None}})
    # a new object: a small square-sterned dinghy's plan view (metres, bow at +x, counter-clockwise)
    (out / "dinghy.yaml").write_text(
        "# plan-view silhouette of a new object for `leeway forecast --silhouette` (metres, bow at +x)\n"
        "silhouette_m: [[-1.1, -0.55], [0.5, -0.55], [0.95, -0.3], [1.2, 0.0], [0.95, 0.3], [0.5, 0.55], [-1.1, 0.55]]\n")
    return [out / n for n in ("fix.csv", "forcing_point.csv", "forcing_grid.nc", "dinghy.yaml")]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("folder", nargs="?", default="data/examples")
    for p in write_examples(ap.parse_args().folder):
        print(p)
