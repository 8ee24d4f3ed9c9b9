"""Forecast outputs people open elsewhere: a CF-1.11 trajectory netCDF (discrete sampling geometry,
orthogonal multidimensional representation: one trajectory per member on a shared time axis),
GeoJSON (RFC 7946: the median track, the last fix, the containment polygons per output time) and a
PNG map."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import xarray as xr

from leeway import __version__
from leeway.io import atomic_write_text, write_dataset
from leeway.lake.formats import format_utc

EPOCH = "seconds since 1970-01-01 00:00:00"


def trajectory_dataset(res) -> xr.Dataset:
    m = res.lat.shape[1]
    med_lat, med_lon = res.median
    A = lambda units, long_name, **kw: {"units": units, "long_name": long_name, **kw}  # noqa: E731
    ds = xr.Dataset(
        {
            "lat": (("trajectory", "time"), res.lat.T,
                    A("degrees_north", "latitude of the member", standard_name="latitude")),
            "lon": (("trajectory", "time"), res.lon.T,
                    A("degrees_east", "longitude of the member", standard_name="longitude")),
            "median_lat": ("time", med_lat, A("degrees_north", "ensemble median latitude")),
            "median_lon": ("time", med_lon, A("degrees_east", "ensemble median longitude")),
            "area_50_km2": ("time", _areas(res, 0.5), A("km2", "area holding 50 % of the members (0 at the fix)")),
            "area_90_km2": ("time", _areas(res, 0.9), A("km2", "area holding 90 % of the members (0 at the fix)")),
        },
        coords={
            "trajectory": ("trajectory", np.array([f"member_{i:05d}" for i in range(m)], dtype=object),
                           {"cf_role": "trajectory_id", "long_name": "ensemble member", "units": "1"}),
            "time": ("time", res.time.astype(float),
                     {"standard_name": "time", "long_name": "time", "units": EPOCH, "calendar": "standard",
                      "axis": "T"}),
        },
    )
    s = res.settings
    ds.attrs.update({
        "Conventions": "CF-1.11, ACDD-1.3",
        "featureType": "trajectory",
        "title": f"Leeway drift forecast: {res.object_id or res.category.key}",
        "summary": (f"{s.members}-member {res.model} leeway ensemble of {res.category.key} ({res.category.description}) "
                    f"from the last fix at {format_utc(res.time[0], 0)}, driven by the forcing forecast "
                    f"{res.forcing.wind.source} (wind) and {res.forcing.current.source} (current)"),
        "source": f"leeway {__version__} (leeway.forecast)",
        "date_created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "creator_name": "leeway",
        "keywords": "search and rescue, leeway, drift, trajectory, ensemble",
        "geospatial_lat_min": float(res.lat.min()), "geospatial_lat_max": float(res.lat.max()),
        "geospatial_lon_min": float(res.lon.min()), "geospatial_lon_max": float(res.lon.max()),
        "geospatial_lat_units": "degrees_north", "geospatial_lon_units": "degrees_east",
        "time_coverage_start": format_utc(res.time[0], 0), "time_coverage_end": format_utc(res.time[-1], 0),
        "leeway_category": res.category.key, "object_id": res.object_id or "",
        "forcing_mode": "forcing-forecast", "members": s.members, "seed": s.seed, "time_step_s": s.dt_s,
        "wind_error_mps": s.wind_error_mps, "current_error_mps": s.current_error_mps,
        "error_time_s": s.error_time_s, "jibe_probability_per_hour": s.jibe_per_hour,
        "drift_model": res.model,
        **{f"law_{k}": (v if isinstance(v, (int, float, str)) else str(v)) for k, v in res.info.items()},
    })
    return ds


def _areas(res, q):
    return np.array([a[q][1] if a else 0.0 for a in res.areas])


def write_trajectory(res, path: str | Path) -> None:
    ds = trajectory_dataset(res)
    write_dataset(ds, path, {"stage": "leeway forecast", "params_hash": "", "leeway_version": __version__})


def geojson(res) -> dict:
    med_lat, med_lon = res.median
    iso = [format_utc(t, 0) for t in res.time]
    feats = [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [float(res.lon[0, 0]), float(res.lat[0, 0])]},
         "properties": {"kind": "last_fix", "time": iso[0]}},
        {"type": "Feature",
         "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)] for a, b in zip(med_lon, med_lat)]},
         "properties": {"kind": "median_track", "times": iso, "category": res.category.key}},
    ]
    for k, areas in enumerate(res.areas):
        for q, (poly, km2) in areas.items():
            ring = [[float(x), float(y)] for x, y in poly.exterior.coords]
            feats.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]},
                          "properties": {"kind": "search_area", "containment": q, "time": iso[k],
                                         "area_km2": round(float(km2), 6)}})
    return {"type": "FeatureCollection", "features": feats}


def write_geojson(res, path: str | Path) -> None:
    atomic_write_text(path, json.dumps(geojson(res), indent=1) + "\n")


def plot_map(res):
    from leeway.plots import subplots

    fig, ax = subplots(1, 1, figsize=(7.5, 7))
    m = res.lat.shape[1]
    for j in np.linspace(0, m - 1, min(m, 120)).astype(int):
        ax.plot(res.lon[:, j], res.lat[:, j], color="0.75", lw=0.5, zorder=1)
    ax.scatter(res.lon[-1], res.lat[-1], s=3, color="0.45", zorder=2, label=f"members at +{_hours(res):g} h")
    for q, col in ((0.9, "tab:orange"), (0.5, "tab:red")):
        for k in range(1, len(res.areas)):
            x, y = res.areas[k][q][0].exterior.xy
            last = k == len(res.areas) - 1
            ax.plot(x, y, color=col, lw=1.6 if last else 0.5, alpha=1 if last else 0.5, zorder=3,
                    label=f"{int(q * 100)} % area" if last else None)
    med_lat, med_lon = res.median
    ax.plot(med_lon, med_lat, "k-", lw=1.8, zorder=4, label="ensemble median")
    ax.plot(res.lon[0, 0], res.lat[0, 0], "b*", ms=14, zorder=5, label=f"last fix {format_utc(res.time[0], 0)}")
    ax.set(xlabel="longitude (degrees east)", ylabel="latitude (degrees north)",
           title=f"{res.object_id or res.category.key} ({res.category.key}): {res.settings.members} members, "
                 f"+{_hours(res):g} h")
    ax.set_aspect(1 / np.cos(np.deg2rad(float(res.lat[0, 0]))), adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def _hours(res) -> float:
    return round((res.time[-1] - res.time[0]) / 3600, 2)


def write_all(res, out_dir: str | Path, stem: str = "forecast") -> dict[str, Path]:
    from leeway.plots import save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"netcdf": out / f"{stem}.nc", "geojson": out / f"{stem}.geojson", "map": out / f"{stem}.png"}
    write_trajectory(res, paths["netcdf"])
    write_geojson(res, paths["geojson"])
    save_figure(plot_map(res), paths["map"])
    return paths
