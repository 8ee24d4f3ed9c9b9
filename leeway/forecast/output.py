"""Forecast outputs people open elsewhere, written as one set (all or none):

* ``forecast.nc`` -- CF-1.11 trajectory netCDF (discrete sampling geometry, orthogonal
  multidimensional representation: one trajectory per member on a shared time axis), each member's
  status per time (active, stranded, outside the forcing domain; CF flags), ACDD attributes; it
  passes the IOOS compliance checker for CF-1.11 with no errors;
* ``forecast.geojson`` -- RFC 7946: the last fix, the median track with its times, the 50/90 %
  search areas per output time with their km2; split at the antimeridian (§3.1.9);
* ``forecast.kml`` (simplekml) and ``forecast.gpx`` (gpxpy) -- the median track with times, the last
  fix, the areas at the end (KML);
* ``forecast.png`` -- a chart (:mod:`leeway.forecast.chart`).

Longitudes are in -180..180 in every file (the ensemble keeps them continuous about the fix).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import xarray as xr

from leeway import __version__
from leeway.forecast.land import STATUS_MEANINGS
from leeway.forecast.request import RequestError, fld
from leeway.forecast.units import KM2_PER_NM2, wrap_lon
from leeway.utc import format_utc

EPOCH = "seconds since 1970-01-01 00:00:00"
EXTENSIONS = (".nc", ".geojson", ".kml", ".gpx", ".png")


def inputs_hash(res) -> str:
    """A hash of what made the forecast (law, fix, settings, forcing files and their sizes)."""
    s = res.settings
    forcing = [(f.source, os.path.getsize(f.source) if os.path.isfile(f.source) else 0) for f in
               (res.forcing.wind, res.forcing.current)]
    key = json.dumps([res.model, res.category.key, [float(x) for x in np.ravel(res.category.coefficients())],
                      float(res.time[0]), float(res.lat[0, 0]), float(res.lon[0, 0]), s.members, s.dt_s, s.wind_error_mps,
                      s.current_error_mps, s.error_time_s, s.jibe_per_hour, s.seed, forcing, len(res.time)])
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def trajectory_dataset(res) -> xr.Dataset:
    m = res.lat.shape[1]
    med_lat, med_lon = res.median
    A = lambda units, long_name, **kw: {"units": units, "long_name": long_name, **kw}  # noqa: E731
    counts = res.counts()
    ds = xr.Dataset(
        {
            "lat": (("trajectory", "time"), res.lat.T,
                    A("degrees_north", "latitude of the member", standard_name="latitude")),
            "lon": (("trajectory", "time"), wrap_lon(res.lon.T),
                    A("degrees_east", "longitude of the member", standard_name="longitude")),
            "status": (("trajectory", "time"), np.asarray(res.status.T, np.int8),
                       {"long_name": "member status", "flag_values": np.arange(3, dtype=np.int8),
                        "flag_meanings": STATUS_MEANINGS,
                        "comment": "stranded: on the GSHHG coastline, held where it stranded; outside_domain: the "
                                   "next step would leave a forcing grid, held at its last position inside"}),
            "median_lat": ("time", med_lat, A("degrees_north", "ensemble median latitude", standard_name="latitude")),
            "median_lon": ("time", wrap_lon(med_lon), A("degrees_east", "ensemble median longitude",
                                                        standard_name="longitude")),
            "area_50_km2": ("time", _areas(res, 0.5), A("km2", f"area holding 50 % of the members afloat{_sea(res)} "
                                                               "(0 at the fix)")),
            "area_90_km2": ("time", _areas(res, 0.9), A("km2", f"area holding 90 % of the members afloat{_sea(res)} "
                                                               "(0 at the fix)")),
        },
        coords={
            "trajectory": ("trajectory", np.arange(m, dtype=np.int32),
                           {"cf_role": "trajectory_id", "long_name": "ensemble member number"}),
            "time": ("time", res.time.astype(float),
                     {"standard_name": "time", "long_name": "time", "units": EPOCH, "calendar": "standard",
                      "units_metadata": "leap_seconds: none", "axis": "T"}),
        },
    )
    s = res.settings
    lon = wrap_lon(res.lon)
    ds.attrs.update({
        "Conventions": "CF-1.11, ACDD-1.3",
        "featureType": "trajectory",
        "title": f"Leeway drift forecast: {res.object_id or res.category.key}",
        "summary": (f"{s.members}-member {res.model} leeway ensemble of {res.category.key} ({res.category.description}) "
                    f"from the last fix at {format_utc(res.time[0], 0)}, driven by the forcing forecast "
                    f"{res.forcing.wind.source} (wind) and {res.forcing.current.source} (current); at the end "
                    f"{counts['active']} members active, {counts['stranded']} stranded, "
                    f"{counts['outside_domain']} outside the forcing domain"),
        "history": f"{datetime.now(UTC).strftime('%Y-%m-%dT%H:%M:%SZ')} leeway forecast (leeway {__version__})",
        "institution": "leeway (open-source drift forecasting toolkit)",
        "license": "MIT (leeway); the forcing products keep their own licences",
        "source": f"leeway {__version__} (leeway.forecast)",
        "date_created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "creator_name": "leeway",
        "keywords": "search and rescue, leeway, drift, trajectory, ensemble",
        "geospatial_lat_min": float(res.lat.min()), "geospatial_lat_max": float(res.lat.max()),
        "geospatial_lon_min": float(lon.min()), "geospatial_lon_max": float(lon.max()),
        "geospatial_lat_units": "degrees_north", "geospatial_lon_units": "degrees_east",
        "time_coverage_start": format_utc(res.time[0], 0), "time_coverage_end": format_utc(res.time[-1], 0),
        "leeway_category": res.category.key, "object_id": res.object_id or "",
        "forcing_mode": "forcing-forecast", "members": s.members, "seed": s.seed, "time_step_s": s.dt_s,
        "wind_error_mps": s.wind_error_mps, "current_error_mps": s.current_error_mps,
        "error_time_s": s.error_time_s, "jibe_probability_per_hour": s.jibe_per_hour,
        "drift_model": res.model,
        "members_active": counts["active"], "members_stranded": counts["stranded"],
        "stranding": "; ".join(ln.strip() for ln in res.stranding_lines()) or "none",
        "search_area_members": res.area_basis[-1] if len(res.area_basis) > 1 else "none",
        "members_outside_domain": counts["outside_domain"],
        "forcing_wind": res.forcing.wind.extent(), "forcing_current": res.forcing.current.extent(),
        "stage": "leeway forecast", "params_hash": inputs_hash(res), "leeway_version": __version__,
        **{f"law_{k}": (v if isinstance(v, (int, float, str)) else str(v)) for k, v in res.info.items()},
    })
    return ds


def _sea(res) -> str:
    return ", its sea only (the land cut out)" if any("sea only" in b for b in res.area_basis) else ""


def _areas(res, q):
    return np.array([a[q][1] if a else 0.0 for a in res.areas])


def write_trajectory(res, path: str | Path) -> None:
    ds = trajectory_dataset(res)
    enc = {n: {"_FillValue": None} for n in [*ds.data_vars, *ds.coords]}
    for n in ds.data_vars:
        if ds[n].dtype.kind == "f":
            enc[n].update(zlib=True, complevel=4)
    ds.to_netcdf(path, engine="netcdf4", encoding=enc)


# -- GeoJSON, split at the antimeridian -------------------------------------------------------

def _split(geom):
    """A shapely geometry with continuous longitudes cut at +-180 and shifted into -180..180."""
    from shapely.affinity import translate
    from shapely.geometry import box
    from shapely.ops import unary_union

    parts = []
    for k in range(-2, 3):
        piece = geom.intersection(box(-180 + 360 * k, -90, 180 + 360 * k, 90))
        if not piece.is_empty:
            parts.append(translate(piece, xoff=-360 * k))
    if len(parts) == 1:
        return parts[0]
    if geom.geom_type == "LineString":
        from shapely.geometry import MultiLineString

        lines = []
        for p in parts:
            lines += list(p.geoms) if hasattr(p, "geoms") else [p]
        return MultiLineString([ln for ln in lines if ln.geom_type == "LineString"])
    return unary_union(parts)


def _geometry(geom) -> dict:
    from shapely.geometry import mapping
    from shapely.geometry.polygon import orient

    if geom.geom_type == "Polygon":
        geom = orient(geom, 1.0)
    elif geom.geom_type == "MultiPolygon":
        from shapely.geometry import MultiPolygon

        geom = MultiPolygon([orient(p, 1.0) for p in geom.geoms])
    g = mapping(geom)
    return json.loads(json.dumps(g))          # tuples -> lists


def geojson(res) -> dict:
    from shapely.geometry import LineString

    med_lat, med_lon = res.median
    iso = [format_utc(t, 0) for t in res.time]
    track = _split(LineString(np.stack([med_lon, med_lat], 1))) if len(med_lon) > 1 else None
    feats = [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [float(wrap_lon(res.lon[0, 0])),
                                                                          float(res.lat[0, 0])]},
         "properties": {"kind": "last_fix", "time": iso[0]}},
    ]
    if track is not None:
        feats.append({"type": "Feature", "geometry": _geometry(track),
                      "properties": {"kind": "median_track", "times": iso, "category": res.category.key,
                                     "members": res.counts()}})
    for k, areas in enumerate(res.areas):
        for q, (poly, km2) in areas.items():
            feats.append({"type": "Feature", "geometry": _geometry(_split(poly)),
                          "properties": {"kind": "search_area", "containment": q, "time": iso[k],
                                         "members": res.area_basis[k] if k < len(res.area_basis) else "",
                                         "area_km2": round(float(km2), 6), "area_nm2": round(float(km2) / KM2_PER_NM2, 6)}})
    for s in res.stranding()["segments"]:        # where on the coast the members stranded: their positions
        geom = {"type": "MultiPoint", "coordinates": [[float(wrap_lon(lo)), la] for la, lo in s["positions"]]}
        ends = [[float(wrap_lon(p[1])), p[0]] for p in (s["start"], s["end"])]
        feats.append({"type": "Feature", "geometry": geom,
                      "properties": {"kind": "stranding_segment", "members": s["members"], "share": round(s["share"], 4),
                                     "length_km": round(s["length_km"], 3), "ends": ends,
                                     "first_stranding": format_utc(s["first_s"], 0),
                                     "median_stranding": format_utc(s["median_s"], 0)}})
    return {"type": "FeatureCollection", "features": feats}


# -- KML and GPX ------------------------------------------------------------------------------

def write_kml(res, path: Path) -> None:
    import simplekml

    med_lat, med_lon = res.median
    kml = simplekml.Kml(name=f"leeway forecast {res.object_id or res.category.key}")
    fix = kml.newpoint(name=f"last fix {format_utc(res.time[0], 0)}",
                       coords=[(float(wrap_lon(res.lon[0, 0])), float(res.lat[0, 0]))])
    fix.timestamp.when = format_utc(res.time[0], 0)
    track = kml.newgxtrack(name="ensemble median track")
    track.newwhen([format_utc(t, 0) for t in res.time])
    track.newgxcoord([(float(x), float(y), 0.0) for x, y in zip(wrap_lon(med_lon), med_lat)])
    track.style.linestyle.color = simplekml.Color.black
    track.style.linestyle.width = 3
    last = res.areas[-1] if res.areas else {}
    colours = {0.5: simplekml.Color.red, 0.9: simplekml.Color.orange}
    for q, (poly, km2) in last.items():
        geom = _split(poly)
        for p in (geom.geoms if hasattr(geom, "geoms") else [geom]):
            pol = kml.newpolygon(name=f"{int(q * 100)} % area +{_hours(res):g} h: {km2:.3g} km2 "
                                      f"({km2 / KM2_PER_NM2:.3g} NM2)",
                                 outerboundaryis=[(float(x), float(y)) for x, y in p.exterior.coords],
                                 innerboundaryis=[[(float(x), float(y)) for x, y in r.coords] for r in p.interiors])
            pol.style.linestyle.color = colours.get(q, simplekml.Color.red)
            pol.style.linestyle.width = 2
            pol.style.polystyle.color = simplekml.Color.changealphaint(50, colours.get(q, simplekml.Color.red))
            pol.timestamp.when = format_utc(res.time[-1], 0)
    for s in res.stranding()["segments"]:
        la, lo = s["centre"]
        pt = kml.newpoint(name=f"stranding {100 * s['share']:.3g} % ({s['members']} members), first "
                               f"{format_utc(s['first_s'], 0)}", coords=[(float(wrap_lon(lo)), la)])
        pt.description = (f"{s['length_km']:.1f} km of coast; median stranding {format_utc(s['median_s'], 0)}")
        pt.style.iconstyle.color = simplekml.Color.darkred
    kml.save(str(path))


def write_gpx(res, path: Path) -> None:
    import gpxpy.gpx

    med_lat, med_lon = res.median
    gpx = gpxpy.gpx.GPX()
    gpx.creator = f"leeway {__version__}"
    gpx.waypoints.append(gpxpy.gpx.GPXWaypoint(float(res.lat[0, 0]), float(wrap_lon(res.lon[0, 0])),
                                               time=datetime.fromtimestamp(float(res.time[0]), UTC), name="last fix"))
    trk = gpxpy.gpx.GPXTrack(name=f"median drift {res.object_id or res.category.key}")
    seg = gpxpy.gpx.GPXTrackSegment()
    for t, la, lo in zip(res.time, med_lat, wrap_lon(med_lon)):
        seg.points.append(gpxpy.gpx.GPXTrackPoint(float(la), float(lo), time=datetime.fromtimestamp(float(t), UTC)))
    trk.segments.append(seg)
    gpx.tracks.append(trk)
    path.write_text(gpx.to_xml())


def _hours(res) -> float:
    return round((res.time[-1] - res.time[0]) / 3600, 2)


# -- the set ----------------------------------------------------------------------------------

def output_paths(out_dir: str | Path, stem: str = "forecast") -> dict[str, Path]:
    out = Path(out_dir)
    return {ext.lstrip("."): out / f"{stem}{ext}" for ext in EXTENSIONS}


def check_targets(out_dir: str | Path, stem: str = "forecast", force: bool = False) -> dict[str, Path]:
    """The output paths, refused before any computation when the folder is a file, cannot be
    written, or already holds outputs of this name (unless ``force``)."""
    out = Path(out_dir)
    if not stem or stem in (".", "..") or "/" in stem or "\\" in stem or "\0" in stem:
        raise RequestError("name", f"{fld('name')} {stem!r}: expected a file stem (no path separator); the folder "
                           f"is {fld('out_dir')}")
    targets = output_paths(out, stem)
    if out.exists() and not out.is_dir():
        raise RequestError("out_dir", f"{fld('out_dir')} {out}: is a file")
    if any(t.exists() for t in targets.values()) and not force:
        have = ", ".join(t.name for t in targets.values() if t.exists())
        raise RequestError("force", f"{fld('out_dir')} {out}: {have} exist; pass {fld('force')} to overwrite them")
    check_writable(out)
    return targets


def check_writable(out_dir: str | Path) -> None:
    """Refuse an output folder that cannot be written, before any computation."""
    out = Path(out_dir)
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise RequestError("out_dir", f"{fld('out_dir')} {out}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise RequestError("out_dir", f"{fld('out_dir')} {out}: {probe} is not writable")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".leeway-probe-", dir=probe)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise RequestError("out_dir", f"{fld('out_dir')} {out}: cannot write in {probe} ({exc.strerror or exc})") from None


def write_all(res, out_dir: str | Path, stem: str = "forecast") -> dict[str, Path]:
    """Every output, written into a temporary folder beside them and moved into place together: a
    failure (a full disk, an interrupt) leaves none of them behind and the folder as it was (a folder
    this run created is removed); temporaries of an earlier killed run into the folder are removed."""
    from leeway.forecast.chart import plot_chart
    from leeway.plots import save_figure

    out = Path(out_dir)
    paths = output_paths(out, stem)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(out, stem)
        tmp = Path(tempfile.mkdtemp(prefix=f".{stem}.", suffix=".tmp", dir=out))
        (tmp / OWNER).write_text(str(os.getpid()))
    except OSError as exc:
        raise RequestError("out_dir", f"{fld('out_dir')} {out}: cannot write there ({exc.strerror or exc})") from None
    done = []
    try:
        staged = {k: tmp / p.name for k, p in paths.items()}
        write_trajectory(res, staged["nc"])
        staged["geojson"].write_text(json.dumps(geojson(res), indent=1) + "\n")
        write_kml(res, staged["kml"])
        write_gpx(res, staged["gpx"])
        save_figure(plot_chart(res), staged["png"], dpi=150)
        for k, p in staged.items():
            os.replace(p, paths[k])
            done.append(paths[k])
    except (OSError, RuntimeError) as exc:      # netCDF reports a full disk as RuntimeError("NetCDF: HDF error")
        for p in done:
            p.unlink(missing_ok=True)
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)[:120]
        free = shutil.disk_usage(out).free if out.exists() else 0
        raise RequestError("out_dir", f"{fld('out_dir')} {out}: writing the outputs failed ({why}; {free / 2**20:.0f} "
                           "MiB free there); none was written") from None
    except BaseException:
        for p in done:
            p.unlink(missing_ok=True)
        raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if created and len(done) < len(paths):       # a folder this run made, left empty by its failure
            try:
                out.rmdir()
            except OSError:
                pass
    return paths


OWNER = "pid"      # in a temporary output folder: the process writing it


def remove_stale_temporaries(out: Path, stem: str) -> list[Path]:
    """Remove ``.<stem>.*.tmp`` folders that a killed run left in ``out`` (their writer, named in
    the folder's ``pid`` file, is gone; a folder without one is from before the file was written);
    a running writer's folder is kept."""
    gone = []
    for d in out.glob(f".{stem}.*.tmp"):
        if not d.is_dir():
            continue
        try:
            pid = int((d / OWNER).read_text())
            os.kill(pid, 0)
            alive = pid != os.getpid()
        except (OSError, ValueError):
            alive = False
        if not alive:
            shutil.rmtree(d, ignore_errors=True)
            gone.append(d)
    return gone
