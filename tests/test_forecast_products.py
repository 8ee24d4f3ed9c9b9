"""`leeway forecast` on files shaped like the products a SAR centre downloads (ERA5 old and new CDS,
CMEMS with depth and land, GFS through NCSS, a MET Norway Lambert grid, HYCOM), written here with
those products' metadata: each forecast equals its twin in the tool's own format (CF standard
names, ascending latitude, -180..180, float64) to metres. Then the seam, land, domain edges and
the outputs (CF checker, KML, GPX, GeoJSON at the antimeridian)."""

import json
import subprocess
import sys
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import REPO

from leeway.cli import main
from leeway.data.readers.forcing import read_forcing
from leeway.errors import UsageError
from leeway.forecast import forecast
from leeway.forecast.trajectory_ensemble import EARTH_RADIUS_M, EnsembleSettings
from leeway.leeway_table import category
from leeway.utc import parse_utc

T0 = parse_utc("2024-06-15T12:00:00Z")
HOURS = 12
S = EnsembleSettings(members=24, dt_s=600.0, wind_error_mps=1.0, current_error_mps=0.05, seed=5)
CAT = category("LIFE-RAFT-NB-2")


def truth(what, t, lat, lon, lat0, lon0):
    """Smooth wind (10 m) and surface current, linear in time, latitude and longitude offset."""
    h, y, x = (t - T0) / 3600.0, lat - lat0, np.mod(lon - lon0 + 180.0, 360.0) - 180.0
    if what == "wind":
        return 7.0 + 0.1 * h + 0.8 * y + 0.3 * x, 3.0 - 0.05 * h - 0.4 * x + 0.2 * y
    return 0.15 + 0.02 * y - 0.01 * h / HOURS, 0.05 + 0.03 * x


def grid(lat0, lon0, d=0.25, half=(2.0, 3.0), hours=HOURS + 3):
    t = T0 + np.arange(0, hours * 3600 + 1, 3600.0) - 3600.0
    lat = lat0 + np.arange(-half[0], half[0] + 1e-9, d)
    lon = lon0 + np.arange(-half[1], half[1] + 1e-9, d)
    return t, lat, lon


def fields(what, t, lat, lon, lat0, lon0):
    T, Y, X = np.meshgrid(t, lat, lon, indexing="ij")
    return truth(what, T, Y, X, lat0, lon0)


def twin(path, what, lat0, lon0, d=0.25):
    """The tool's own format: standard names, ascending lat, -180..180, seconds since 1970."""
    t, lat, lon = grid(lat0, lon0, d)
    u, v = fields(what, t, lat, lon, lat0, lon0)
    names = {"wind": ("eastward_wind", "northward_wind"), "current": ("eastward_sea_water_velocity",
                                                                     "northward_sea_water_velocity")}[what]
    lon = np.mod(lon + 180, 360) - 180
    order = np.argsort(lon)
    ds = xr.Dataset({n: (("time", "lat", "lon"), a[:, :, order], {"standard_name": n, "units": "m s-1"})
                     for n, a in zip(names, (u, v))},
                    coords={"time": ("time", t, {"standard_name": "time", "units": "seconds since 1970-01-01"}),
                            "lat": ("lat", lat, {"standard_name": "latitude", "units": "degrees_north"}),
                            "lon": ("lon", lon[order], {"standard_name": "longitude", "units": "degrees_east"})})
    ds.to_netcdf(path)
    return path


def era5_old(path, lat0, lon0):
    """Old CDS netCDF: u10/v10, long_name only, lat 90 -> -90 order, lon 0..360, int16 packed, hours since 1900."""
    t, lat, lon = grid(lat0, lon0)
    u, v = fields("wind", t, lat, lon, lat0, lon0)
    hours = ((t - parse_utc("1900-01-01T00:00:00Z")) / 3600).astype(np.int32)
    pack = {"dtype": "int16", "scale_factor": 0.0005, "add_offset": 0.0, "_FillValue": np.int16(-32767)}
    ds = xr.Dataset({"u10": (("time", "latitude", "longitude"), u[:, ::-1], {"units": "m s**-1",
                                                                           "long_name": "10 metre U wind component"}),
                     "v10": (("time", "latitude", "longitude"), v[:, ::-1], {"units": "m s**-1",
                                                                           "long_name": "10 metre V wind component"})},
                    coords={"time": ("time", hours, {"units": "hours since 1900-01-01 00:00:00.0", "long_name": "time",
                                                     "calendar": "gregorian"}),
                            "latitude": ("latitude", lat[::-1].astype(np.float32), {"units": "degrees_north",
                                                                                   "long_name": "latitude"}),
                            "longitude": ("longitude", np.mod(lon, 360).astype(np.float32),
                                          {"units": "degrees_east", "long_name": "longitude"})},
                    attrs={"Conventions": "CF-1.6", "history": "2024-06-16 ... from the CDS"})
    ds.to_netcdf(path, encoding={"u10": pack, "v10": pack, "time": {"dtype": "int32"}})
    return path


def era5_new(path, lat0, lon0):
    """New CDS netCDF: valid_time, standard_name 'unknown', number/expver coordinates, lat descending."""
    t, lat, lon = grid(lat0, lon0)
    u, v = fields("wind", t, lat, lon, lat0, lon0)
    gr = {"GRIB_paramId": 165, "GRIB_units": "m s**-1", "standard_name": "unknown", "units": "m s**-1"}
    ds = xr.Dataset({"u10": (("valid_time", "latitude", "longitude"), u[:, ::-1].astype(np.float32),
                             {**gr, "long_name": "10 metre U wind component"}),
                     "v10": (("valid_time", "latitude", "longitude"), v[:, ::-1].astype(np.float32),
                             {**gr, "GRIB_paramId": 166, "long_name": "10 metre V wind component"})},
                    coords={"valid_time": ("valid_time", t.astype(np.int64), {"standard_name": "time", "long_name": "time",
                                                                              "units": "seconds since 1970-01-01",
                                                                              "calendar": "proleptic_gregorian"}),
                            "latitude": ("latitude", lat[::-1], {"units": "degrees_north", "standard_name": "latitude"}),
                            "longitude": ("longitude", np.mod(lon, 360), {"units": "degrees_east",
                                                                         "standard_name": "longitude"}),
                            "number": ((), 0, {"long_name": "ensemble member numerical id", "units": "1"}),
                            "expver": ("valid_time", np.array(["0001"] * len(t), dtype=object), {"long_name": "expver"})},
                    attrs={"GRIB_centre": "ecmf", "Conventions": "CF-1.7"})
    ds.to_netcdf(path)
    return path


def cmems(path, lat0, lon0, land=True):
    """CMEMS global physics: uo/vo (time, depth, latitude, longitude), depth of 3 levels, NaN land."""
    t, lat, lon = grid(lat0, lon0)
    u, v = fields("current", t, lat, lon, lat0, lon0)
    depth = np.array([0.494, 1.541, 2.646])
    u3 = np.stack([u, 0.8 * u, 0.6 * u], axis=1)
    v3 = np.stack([v, 0.8 * v, 0.6 * v], axis=1)
    if land:                                            # an island of NaN cells away from the drift
        u3[:, :, -4:, :3] = np.nan
        v3[:, :, -4:, :3] = np.nan
    hours = (t - parse_utc("1950-01-01T00:00:00Z")) / 3600
    sn = ("eastward_sea_water_velocity", "northward_sea_water_velocity")
    fill = {"dtype": "float32", "_FillValue": np.float32(1e20)}
    ds = xr.Dataset({n: (("time", "depth", "latitude", "longitude"), a, {"standard_name": s, "units": "m s-1",
                                                                        "long_name": n})
                     for n, s, a in zip(("uo", "vo"), sn, (u3, v3))},
                    coords={"time": ("time", hours, {"units": "hours since 1950-01-01", "standard_name": "time",
                                                     "axis": "T"}),
                            "depth": ("depth", depth, {"units": "m", "positive": "down", "standard_name": "depth",
                                                       "axis": "Z"}),
                            "latitude": ("latitude", lat, {"units": "degrees_north", "standard_name": "latitude"}),
                            "longitude": ("longitude", np.mod(lon + 180, 360) - 180, {"units": "degrees_east",
                                                                                     "standard_name": "longitude"})})
    ds.to_netcdf(path, encoding={"uo": fill, "vo": fill})
    return path


def gfs(path, lat0, lon0, levels=(10.0, 100.0)):
    """GFS through NCSS: long names, a height_above_ground1 axis, 'Hour since', lat descending, 0..360."""
    from leeway.wind import power_law

    t, lat, lon = grid(lat0, lon0)
    u, v = fields("wind", t, lat, lon, lat0, lon0)
    k = np.array([float(power_law(1.0, 10.0, h)) for h in levels])
    u4, v4 = u[:, None] * k[None, :, None, None], v[:, None] * k[None, :, None, None]
    ds = xr.Dataset({"u-component_of_wind_height_above_ground": (("time1", "height_above_ground1", "lat", "lon"),
                                                                 u4[:, :, ::-1].astype(np.float32),
                                                                 {"long_name": "u-component of wind @ Specified height "
                                                                               "level above ground", "units": "m/s",
                                                                  "grid_mapping": "LatLon_Projection"}),
                     "v-component_of_wind_height_above_ground": (("time1", "height_above_ground1", "lat", "lon"),
                                                                 v4[:, :, ::-1].astype(np.float32),
                                                                 {"long_name": "v-component of wind @ Specified height "
                                                                               "level above ground", "units": "m/s",
                                                                  "grid_mapping": "LatLon_Projection"}),
                     "LatLon_Projection": ((), 0, {"grid_mapping_name": "latitude_longitude",
                                                   "earth_radius": 6371229.0})},
                    coords={"time1": ("time1", (t - T0) / 3600.0, {"units": "Hour since 2024-06-15T12:00:00Z",
                                                                   "standard_name": "time",
                                                                   "long_name": "GRIB forecast or observation time"}),
                            "height_above_ground1": ("height_above_ground1", np.asarray(levels, np.float32),
                                                     {"units": "m", "long_name": "Specified height level above ground",
                                                      "positive": "up", "datum": "ground"}),
                            "lat": ("lat", lat[::-1].astype(np.float32), {"units": "degrees_north"}),
                            "lon": ("lon", np.mod(lon, 360).astype(np.float32), {"units": "degrees_east"})})
    ds.to_netcdf(path)
    return path


def hycom(path, lat0, lon0):
    """HYCOM: water_u/water_v (time, depth, lat, lon), int16 packed, hours since 2000, lon 0..360."""
    t, lat, lon = grid(lat0, lon0)
    u, v = fields("current", t, lat, lon, lat0, lon0)
    depth = np.array([0.0, 2.0, 4.0])
    u3, v3 = np.stack([u, u, u], 1), np.stack([v, v, v], 1)
    pack = {"dtype": "int16", "scale_factor": 0.0001, "add_offset": 0.0, "_FillValue": np.int16(-30000)}
    sn = ("eastward_sea_water_velocity", "northward_sea_water_velocity")
    ds = xr.Dataset({n: (("time", "depth", "lat", "lon"), a, {"standard_name": s, "units": "m/s",
                                                             "long_name": f"{n} velocity"})
                     for n, s, a in zip(("water_u", "water_v"), sn, (u3, v3))},
                    coords={"time": ("time", (t - parse_utc("2000-01-01T00:00:00Z")) / 3600,
                                     {"units": "hours since 2000-01-01 00:00:00", "calendar": "standard",
                                      "axis": "T"}),
                            "depth": ("depth", depth, {"units": "m", "positive": "down", "axis": "Z"}),
                            "lat": ("lat", lat, {"units": "degrees_north", "standard_name": "latitude", "axis": "Y"}),
                            "lon": ("lon", np.mod(lon, 360), {"units": "degrees_east", "standard_name": "longitude",
                                                              "axis": "X"})})
    ds.to_netcdf(path, encoding={"water_u": pack, "water_v": pack})
    return path


LAMBERT = {"grid_mapping_name": "lambert_conformal_conic", "standard_parallel": [63.3, 63.3],
           "longitude_of_central_meridian": 15.0, "latitude_of_projection_origin": 63.3, "earth_radius": 6371000.0}


def projected_grid(mapping, lat0, lon0, dx, n):
    """The (x, y) axes (m) of a CF projection centred on the fix, its 2-D lat/lon and the angle of
    its x axis from east, from a 1 m step along x (exact, independent of the reader's way)."""
    import pyproj

    crs = pyproj.CRS.from_cf(mapping)
    to_xy = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    to_ll = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    x0, y0 = to_xy.transform(lon0, lat0)
    x = x0 + dx * (np.arange(n[1]) - n[1] // 2)
    y = y0 + dx * (np.arange(n[0]) - n[0] // 2)
    X, Y = np.meshgrid(x, y)
    lon2, lat2 = to_ll.transform(X, Y)
    lo1, la1 = to_ll.transform(X + 1.0, Y)
    return x, y, lat2, lon2, np.arctan2(la1 - lat2, (lo1 - lon2) * np.cos(np.radians(lat2)))


def metno(path, lat0, lon0, dx=2500.0, n=(120, 100)):
    """MET Norway (MEPS/AROME-Arctic style): a Lambert grid, 2-D lat/lon, x_wind_10m/y_wind_10m
    relative to the grid (standard_name x_wind/y_wind), a height0 axis of one 10 m level."""
    x, y, lat2, lon2, a = projected_grid(LAMBERT, lat0, lon0, dx, n)
    t = grid(lat0, lon0)[0]
    ue, vn = truth("wind", t[:, None, None], lat2[None], lon2[None], lat0, lon0)
    ux, vy = ue * np.cos(a) + vn * np.sin(a), -ue * np.sin(a) + vn * np.cos(a)     # east/north -> grid x/y
    att = {"units": "m/s", "grid_mapping": "projection_lambert", "coordinates": "longitude latitude"}
    ds = xr.Dataset({"x_wind_10m": (("time", "height0", "y", "x"), ux[:, None].astype(np.float32),
                                    {**att, "standard_name": "x_wind", "long_name": "Zonal 10 metre wind (U10M)"}),
                     "y_wind_10m": (("time", "height0", "y", "x"), vy[:, None].astype(np.float32),
                                    {**att, "standard_name": "y_wind", "long_name": "Meridional 10 metre wind (V10M)"}),
                     "projection_lambert": ((), 0, LAMBERT)},
                    coords={"time": ("time", t, {"units": "seconds since 1970-01-01 00:00:00 +00:00",
                                                 "standard_name": "time"}),
                            "height0": ("height0", [10.0], {"units": "m", "positive": "up", "standard_name": "height"}),
                            "x": ("x", x, {"standard_name": "projection_x_coordinate", "units": "m"}),
                            "y": ("y", y, {"standard_name": "projection_y_coordinate", "units": "m"}),
                            "latitude": (("y", "x"), lat2, {"standard_name": "latitude", "units": "degrees_north"}),
                            "longitude": (("y", "x"), lon2, {"standard_name": "longitude", "units": "degrees_east"})})
    ds.to_netcdf(path)
    return path


ROTATED = {"grid_mapping_name": "rotated_latitude_longitude", "grid_north_pole_latitude": 40.0,
           "grid_north_pole_longitude": -170.0, "north_pole_grid_longitude": 0.0, "earth_radius": 6371229.0}


def rotated_pole(path, lat0, lon0, d=0.05, n=(120, 140)):
    """A limited-area model on a rotated pole (COSMO, HARMONIE, the DMI and DWD regional runs): 1-D
    rlat/rlon (grid_latitude/grid_longitude, degrees), 2-D lat/lon, a rotated_latitude_longitude
    grid_mapping, 10 m wind along the rotated grid (grid_eastward_wind/grid_northward_wind)."""
    import pyproj

    crs = pyproj.CRS.from_cf(ROTATED)
    to_r = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    to_ll = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    rx0, ry0 = to_r.transform(lon0, lat0)
    rlon, rlat = rx0 + d * (np.arange(n[1]) - n[1] // 2), ry0 + d * (np.arange(n[0]) - n[0] // 2)
    X, Y = np.meshgrid(rlon, rlat)
    lon2, lat2 = to_ll.transform(X, Y)
    lo1, la1 = to_ll.transform(X + 1e-5, Y)                  # the rotated x axis in east/north, exactly
    a = np.arctan2(la1 - lat2, (np.mod(lo1 - lon2 + 180, 360) - 180) * np.cos(np.radians(lat2)))
    t = grid(lat0, lon0)[0]
    ue, vn = truth("wind", t[:, None, None], lat2[None], lon2[None], lat0, lon0)
    ux, vy = ue * np.cos(a) + vn * np.sin(a), -ue * np.sin(a) + vn * np.cos(a)
    att = {"units": "m s-1", "grid_mapping": "rotated_pole", "coordinates": "lon lat"}
    ds = xr.Dataset({"U_10M": (("time", "rlat", "rlon"), ux.astype(np.float32),
                               {**att, "standard_name": "grid_eastward_wind"}),
                     "V_10M": (("time", "rlat", "rlon"), vy.astype(np.float32),
                               {**att, "standard_name": "grid_northward_wind"}),
                     "rotated_pole": ((), b"", ROTATED)},
                    coords={"time": ("time", t, {"units": "seconds since 1970-01-01", "standard_name": "time"}),
                            "rlon": ("rlon", rlon, {"standard_name": "grid_longitude", "units": "degrees"}),
                            "rlat": ("rlat", rlat, {"standard_name": "grid_latitude", "units": "degrees"}),
                            "lat": (("rlat", "rlon"), lat2, {"standard_name": "latitude", "units": "degrees_north"}),
                            "lon": (("rlat", "rlon"), lon2, {"standard_name": "longitude", "units": "degrees_east"})})
    ds.to_netcdf(path)
    return path


POLAR = {"grid_mapping_name": "polar_stereographic", "straight_vertical_longitude_from_pole": 70.0,
         "latitude_of_projection_origin": 90.0, "standard_parallel": 60.0, "false_easting": 0.0,
         "false_northing": 0.0, "semi_major_axis": 6378273.0, "semi_minor_axis": 6356889.449}


def polar(path, lat0, lon0, dx=4000.0, n=(90, 110)):
    """An Arctic ocean model on a polar stereographic grid (OpenDrift's Arctic20 and MET Norway's
    Barents/Arctic models): 1-D X/Y in km, 2-D lat/lon, the surface current along the grid's axes
    (x_sea_water_velocity/y_sea_water_velocity), its vertical longitude 70 E, far from the fix's."""
    x, y, lat2, lon2, a = projected_grid(POLAR, lat0, lon0, dx, n)
    t = grid(lat0, lon0)[0]
    ue, vn = truth("current", t[:, None, None], lat2[None], lon2[None], lat0, lon0)
    ue, vn = np.broadcast_to(ue, (len(t),) + lat2.shape), np.broadcast_to(vn, (len(t),) + lat2.shape)
    ux, vy = ue * np.cos(a) + vn * np.sin(a), -ue * np.sin(a) + vn * np.cos(a)
    att = {"units": "m/s", "grid_mapping": "projection_stere", "coordinates": "lon lat"}
    ds = xr.Dataset({"u": (("time", "Y", "X"), ux.astype(np.float32), {**att, "standard_name": "x_sea_water_velocity"}),
                     "v": (("time", "Y", "X"), vy.astype(np.float32), {**att, "standard_name": "y_sea_water_velocity"}),
                     "projection_stere": ((), 0, POLAR)},
                    coords={"time": ("time", t, {"units": "seconds since 1970-01-01", "standard_name": "time"}),
                            "X": ("X", x / 1000.0, {"standard_name": "projection_x_coordinate", "units": "km"}),
                            "Y": ("Y", y / 1000.0, {"standard_name": "projection_y_coordinate", "units": "km"}),
                            "lat": (("Y", "X"), lat2, {"standard_name": "latitude", "units": "degrees_north"}),
                            "lon": (("Y", "X"), lon2, {"standard_name": "longitude", "units": "degrees_east"})})
    ds.to_netcdf(path)
    return path


def roms(path, lat0, lon0, dx=2000.0, n=(70, 90), theta_deg=30.0, drop=()):
    """MET Norway's Nordic-4km / NorKyst-800 ROMS layout: u on (ocean_time, s_rho, eta_u, xi_u), v on
    (ocean_time, s_rho, eta_v, xi_v) in the grid's own directions (xi rotated ``theta_deg`` from
    east), three s_rho levels (the surface one last, the deeper ones other currents), lat_rho/lon_rho,
    angle, mask_rho with a small island, no standard names; ``drop``: variables left out."""
    th = np.radians(theta_deg)
    R = EARTH_RADIUS_M

    def ll(i, j):        # rho-grid index (fractional for u/v points) -> lat, lon on a local plane
        x, y = dx * (i - n[1] / 2), dx * (j - n[0] / 2)
        e, nn = x * np.cos(th) - y * np.sin(th), x * np.sin(th) + y * np.cos(th)
        return lat0 + np.degrees(nn / R), lon0 + np.degrees(e / (R * np.cos(np.radians(lat0))))

    J, I = np.meshgrid(np.arange(n[0]), np.arange(n[1]), indexing="ij")
    lat_r, lon_r = ll(I, J)
    t = grid(lat0, lon0)[0]

    def grid_components(i, j):
        la, lo = ll(i, j)
        e, nn = truth("current", t[:, None, None], la[None], lo[None], lat0, lon0)
        e, nn = np.broadcast_to(e, (len(t),) + la.shape), np.broadcast_to(nn, (len(t),) + la.shape)
        return e * np.cos(th) + nn * np.sin(th), -e * np.sin(th) + nn * np.cos(th)      # east/north -> xi/eta

    ju, iu = np.meshgrid(np.arange(n[0]), np.arange(n[1] - 1) + 0.5, indexing="ij")
    jv, iv = np.meshgrid(np.arange(n[0] - 1) + 0.5, np.arange(n[1]), indexing="ij")
    u, _ = grid_components(iu, ju)
    _, v = grid_components(iv, jv)
    deep = lambda a: np.stack([a * 0 + 0.4, a * 0 - 0.3, a], axis=1)          # s_rho = -0.9, -0.5, -0.05
    mask = np.ones(n)
    mask[n[0] // 2 - 20: n[0] // 2 - 16, n[1] // 2 + 20: n[1] // 2 + 24] = 0.0   # an island off the drift
    att = {"units": "meter second-1", "time": "ocean_time"}
    ds = xr.Dataset({"u": (("ocean_time", "s_rho", "eta_u", "xi_u"), deep(u).astype(np.float32),
                           {**att, "long_name": "u-momentum component"}),
                     "v": (("ocean_time", "s_rho", "eta_v", "xi_v"), deep(v).astype(np.float32),
                           {**att, "long_name": "v-momentum component"}),
                     "angle": (("eta_rho", "xi_rho"), np.full(n, th), {"units": "radians",
                                                                      "long_name": "angle between XI-axis and EAST"}),
                     "mask_rho": (("eta_rho", "xi_rho"), mask, {"long_name": "mask on RHO-points"}),
                     "lat_rho": (("eta_rho", "xi_rho"), lat_r, {"units": "degree_north"}),
                     "lon_rho": (("eta_rho", "xi_rho"), lon_r, {"units": "degree_east"})},
                    coords={"ocean_time": ("ocean_time", t, {"units": "seconds since 1970-01-01 00:00:00",
                                                             "long_name": "time since initialization"}),
                            "s_rho": ("s_rho", [-0.9, -0.5, -0.05], {"long_name": "S-coordinate at RHO-points",
                                                                     "positive": "up"})})
    ds.drop_vars(list(drop)).to_netcdf(path)
    return path


def gap_m(a, b):
    k = np.cos(np.deg2rad(a.lat))
    return float(np.max(EARTH_RADIUS_M * np.deg2rad(np.hypot(a.lat - b.lat, k * (np.mod(a.lon - b.lon + 180, 360) - 180)))))


def run(paths, lat0, lon0, **kw):
    fix = (np.array([T0]), np.array([lat0]), np.array([lon0]))
    return forecast(CAT, fix, read_forcing(*paths), HOURS * 3600, 3600, kw.pop("s", S), **kw)


CASES = {   # name: (wind writer, current writer, fix lat, lon, tolerance m)
    "era5-old-0-360-with-cmems-180-west-of-greenwich": (era5_old, cmems, 57.0, -20.0, 5.0),
    "era5-new-with-hycom": (era5_new, hycom, 40.0, -40.0, 5.0),
    "gfs-ncss-10m-with-cmems": (gfs, cmems, 45.0, -30.0, 5.0),
    "gfs-ncss-100m-only": (lambda p, a, b: gfs(p, a, b, levels=(100.0,)), hycom, 45.0, -30.0, 5.0),
    "metno-lambert-grid-relative": (metno, cmems, 66.0, 3.0, 30.0),
    "gfs-ncss-10m-with-roms-c-grid": (gfs, roms, 66.0, 3.0, 30.0),
    "rotated-pole-grid-relative-with-cmems": (rotated_pole, cmems, 56.0, 4.0, 5.0),
    "gfs-100m-level-squeezed-to-a-scalar": (lambda p, a, b: squeezed(gfs(p, a, b, levels=(100.0,))), hycom, 45.0, -30.0,
                                            5.0),
}


def squeezed(path):
    """The file with its single height level squeezed to a scalar coordinate (as `ncwa`/xarray's
    ``squeeze`` leave it): the level must still be read as 100 m and scaled to 10 m."""
    with xr.open_dataset(path) as ds:
        one = ds.load().squeeze("height_above_ground1")
    path.unlink()
    one.to_netcdf(path)
    return path


@pytest.mark.parametrize("case", list(CASES))
def test_a_product_as_downloaded_forecasts_as_its_twin(case, tmp_path):
    wind_w, cur_w, lat0, lon0, tol = CASES[case]
    prod = run([wind_w(tmp_path / "wind.nc", lat0, lon0), cur_w(tmp_path / "cur.nc", lat0, lon0)], lat0, lon0)
    own = run([twin(tmp_path / "w_twin.nc", "wind", lat0, lon0), twin(tmp_path / "c_twin.nc", "current", lat0, lon0)],
              lat0, lon0)
    assert prod.counts() == {"active": S.members, "stranded": 0, "outside_domain": 0}
    drift = gap_m(replace(own, lat=own.lat[-1], lon=own.lon[-1]), replace(own, lat=own.lat[0], lon=own.lon[0]))
    assert drift > 20e3                                              # it went somewhere
    assert gap_m(prod, own) < tol, (gap_m(prod, own), drift)


def test_the_products_say_what_was_read(tmp_path):
    g = read_forcing(gfs(tmp_path / "g.nc", 45.0, -30.0, levels=(100.0,)), cmems(tmp_path / "c.nc", 45.0, -30.0))
    assert "height_above_ground1 level 0 (100 m)" in g.wind.note and "scaled to 10 m by the power law" in g.wind.note
    sq = read_forcing(squeezed(gfs(tmp_path / "sq.nc", 45.0, -30.0, levels=(100.0,))), cmems(tmp_path / "c3.nc", 45.0, -30.0))
    assert "scalar height_above_ground1 level 0 (100 m)" in sq.wind.note and "scaled to 10 m" in sq.wind.note
    np.testing.assert_allclose(sq.wind.u, g.wind.u, rtol=1e-6)
    assert "depth level 0 (0.494 m deep)" in g.current.note and "land (NaN/fill) cells" in g.current.note
    assert g.current.land.sum() == 4 * 3 and g.wind.lon.min() >= -180 and g.wind.lon.max() < 180
    m = read_forcing(metno(tmp_path / "m.nc", 66.0, 3.0), cmems(tmp_path / "c2.nc", 66.0, 3.0)).wind
    assert "rotated to east/north" in m.note and "lambert_conformal_conic" in m.note and not m.inside.all()


def test_a_rotated_pole_wind_is_the_exact_field_east_north(tmp_path):
    """The rotated-pole grid resampled through its own grid_mapping and its grid-relative components
    turned to east/north: the exact wind to 1e-4 m/s (float32 storage) at 300 points and 3 times."""
    from scipy.interpolate import RegularGridInterpolator

    w = read_forcing(rotated_pole(tmp_path / "r.nc", 55.0, 10.0), cmems(tmp_path / "c.nc", 55.0, 10.0)).wind
    assert "rotated_latitude_longitude" in w.note and "rotated to east/north" in w.note
    rng = np.random.default_rng(1)
    lat, lon = 55.0 + rng.uniform(-2.0, 2.0, 300), 10.0 + rng.uniform(-3.0, 3.0, 300)
    for k in (0, 6, 12):
        ue, vn = truth("wind", w.time[k], lat, lon, 55.0, 10.0)
        for a, exact in ((w.u[k], ue), (w.v[k], vn)):
            got = RegularGridInterpolator((w.lat, w.lon), a)(np.stack([lat, lon], 1))
            np.testing.assert_allclose(got, exact, atol=1e-4)


def test_a_uniform_current_on_a_file_with_land_lands_where_it_must(tmp_path):
    """0.5 m/s east for 12 h is 21.600 km east, land cells elsewhere in the file notwithstanding."""
    lat0, lon0 = 57.0, -20.0
    path = cmems(tmp_path / "c.nc", lat0, lon0)
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    ds["uo"] = (ds.uo * 0 + 0.5).assign_attrs(ds.uo.attrs)             # NaN (land) stays NaN
    ds["vo"] = (ds.vo * 0).assign_attrs(ds.vo.attrs)
    ds.to_netcdf(tmp_path / "u.nc")
    calm = replace(CAT, dw_slope=0, dw_offset=0, dw_std=0, cwr_slope=0, cwr_offset=0, cwr_std=0, cwl_slope=0,
                   cwl_offset=0, cwl_std=0)
    fix = (np.array([T0]), np.array([lat0]), np.array([lon0]))
    quiet = replace(S, wind_error_mps=0.0, current_error_mps=0.0)
    res = forecast(calm, fix, read_forcing(era5_old(tmp_path / "w.nc", lat0, lon0), tmp_path / "u.nc"), HOURS * 3600,
                   3600, quiet)
    east = np.deg2rad(res.lon[-1] - lon0) * EARTH_RADIUS_M * np.cos(np.deg2rad(lat0))
    np.testing.assert_allclose(east, 21600.0, atol=2.0)


def global_wind(path, lat_band=(-60.0, 0.0)):
    """A global 1-degree grid 0..359 (its seam at 0/360): wind only a function of latitude."""
    t = T0 + np.arange(-1, HOURS + 3) * 3600.0
    lat = np.arange(lat_band[0], lat_band[1] + 1e-9, 1.0)
    lon = np.arange(0.0, 360.0, 1.0)
    u = np.broadcast_to((6.0 + 0.1 * lat)[None, :, None], (len(t), len(lat), len(lon))).copy()
    ds = xr.Dataset({"u10": (("time", "lat", "lon"), u, {"units": "m s-1"}),
                     "v10": (("time", "lat", "lon"), 0.5 * u, {"units": "m s-1"})},
                    coords={"time": ("time", t, {"units": "seconds since 1970-01-01", "standard_name": "time"}),
                            "lat": ("lat", lat, {"units": "degrees_north"}), "lon": ("lon", lon, {"units": "degrees_east"})})
    ds.to_netcdf(path)
    return path


def point_series(path, lat, wind=True):
    t = T0 + np.arange(-1, HOURS + 3) * 3600.0
    from leeway.utc import format_utc

    if not wind:
        rows = ["time,current_east_mps,current_north_mps"] + [f"{format_utc(x, 0)},0.6,0.0" for x in t]
        path.write_text("\n".join(rows) + "\n")
        return path
    rows = ["time,wind_east_mps,wind_north_mps,current_east_mps,current_north_mps"]
    rows += [f"{format_utc(x, 0)},{6.0 + 0.1 * lat},{0.5 * (6.0 + 0.1 * lat)},0.6,0.0" for x in t]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("lon0", [179.8, -0.2])
def test_a_global_grid_wraps_across_its_seam_and_the_antimeridian(lon0, tmp_path):
    """Members cross 180 (or the grid's 0/360 seam) and drift on as on a uniform field."""
    lat0 = -30.0
    gl = global_wind(tmp_path / "global.nc")
    cur = point_series(tmp_path / "cur.csv", lat0, wind=False)
    with_cur = read_forcing(gl, cur)
    assert with_cur.wind.global_lon
    fix = (np.array([T0]), np.array([lat0]), np.array([lon0]))
    a = forecast(CAT, fix, with_cur, HOURS * 3600, 3600, S)
    # the same wind as a point series at the fix latitude (the wind varies only 0.1 m/s per degree)
    b = forecast(CAT, fix, read_forcing(point_series(tmp_path / "p.csv", lat0)), HOURS * 3600, 3600, S)
    assert np.all(np.abs(np.diff(a.lon, axis=0)) < 1.0)             # continuous about the fix
    assert a.lon[-1].mean() > lon0 + 0.25                           # went east across the line
    assert gap_m(a, b) < 300.0
    assert a.counts()["outside_domain"] == 0


def test_opendrift_keeps_longitudes_continuous_on_0_360_forcing(tmp_path):
    lat0, lon0 = 40.0, -40.0
    paths = [era5_new(tmp_path / "w.nc", lat0, lon0), hycom(tmp_path / "c.nc", lat0, lon0)]
    fix = (np.array([T0]), np.array([lat0]), np.array([lon0]))
    od = forecast(CAT, fix, read_forcing(*paths), 6 * 3600, 3600, replace(S, members=200), model="opendrift")
    ours = forecast(CAT, fix, read_forcing(*paths), 6 * 3600, 3600, replace(S, members=200))
    assert np.all(np.abs(od.lon - lon0) < 1.0) and np.all(np.abs(np.diff(od.lon, axis=0)) < 0.1)
    k = np.cos(np.deg2rad(lat0))
    d = EARTH_RADIUS_M * np.deg2rad(np.hypot(od.lat[-1].mean() - ours.lat[-1].mean(),
                                             k * (od.lon[-1].mean() - ours.lon[-1].mean())))
    assert d < 1500.0, d


def coast_case(tmp_path):
    """West of Norway at 60.3 N: a 0.5 m/s current and a 3 m/s wind towards the islands 10-15 km east."""
    lat0, lon0 = 60.30, 4.80
    t = T0 + np.arange(-1, 10) * 3600.0
    lat, lon = np.arange(59.8, 60.81, 0.05), np.arange(4.0, 6.01, 0.05)
    z = np.zeros((len(t), len(lat), len(lon)))
    ds = xr.Dataset({"u10": (("time", "lat", "lon"), z + 3.0, {"units": "m s-1"}),
                     "v10": (("time", "lat", "lon"), z, {"units": "m s-1"}),
                     "uo": (("time", "lat", "lon"), z + 0.5, {"units": "m s-1"}),
                     "vo": (("time", "lat", "lon"), z, {"units": "m s-1"})},
                    coords={"time": ("time", t, {"units": "seconds since 1970-01-01", "standard_name": "time"}),
                            "lat": ("lat", lat, {"units": "degrees_north"}), "lon": ("lon", lon, {"units": "degrees_east"})})
    ds.to_netcdf(tmp_path / "coast.nc")
    return (np.array([T0]), np.array([lat0]), np.array([lon0])), tmp_path / "coast.nc"


def test_members_strand_on_the_coast_as_opendrifts_do(tmp_path):
    from leeway.forecast.land import STRANDED, on_land

    fix, path = coast_case(tmp_path)
    s = replace(S, members=100, wind_error_mps=0.0, current_error_mps=0.0)
    ours = forecast(CAT, fix, read_forcing(path), 8 * 3600, 3600, s)
    od = forecast(CAT, fix, read_forcing(path), 8 * 3600, 3600, s, model="opendrift")
    for r in (ours, od):
        assert r.counts()["stranded"] == s.members, r.counts()
    # stranded where the coast is: land within ~170 m (a raster cell is ~100 m here), and held there
    ring = [(a, b) for a in np.linspace(-0.0015, 0.0015, 13) for b in np.linspace(-0.003, 0.003, 13)]
    assert np.all(np.any([on_land(ours.lat[-1] + a, ours.lon[-1] + b) for a, b in ring], axis=0))
    assert not np.any(on_land(ours.lat[1], ours.lon[1]))            # and came there from the sea
    assert np.all(ours.lat[-1] == ours.lat[-2]) and np.all(ours.status[-1] == STRANDED)
    k = np.cos(np.deg2rad(fix[1][0]))
    gap = EARTH_RADIUS_M * np.deg2rad(np.hypot(np.median(ours.lat[-1]) - np.median(od.lat[-1]),
                                               k * (np.median(ours.lon[-1]) - np.median(od.lon[-1]))))
    assert gap < 400.0, gap                                        # the same coast, the same place on it
    # the same time to strand, within an output step
    first = lambda r: np.argmax(r.status == STRANDED, axis=0)
    assert abs(np.median(first(ours)) - np.median(first(od))) <= 1
    off = forecast(CAT, fix, read_forcing(path), 8 * 3600, 3600, s, land=False)
    assert off.counts()["stranded"] == 0


def test_members_leaving_the_grid_are_flagged_and_held_inside(tmp_path):
    from leeway.forecast.land import OUTSIDE

    fix, path = coast_case(tmp_path)
    far = (fix[0], np.array([60.3]), np.array([4.1]))              # 0.05 deg from the west edge
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    ds["uo"] = ds.uo * -1                                          # towards the west edge
    ds["u10"] = ds.u10 * -1
    ds.to_netcdf(tmp_path / "west.nc")
    s = replace(S, members=40, wind_error_mps=0.0, current_error_mps=0.0)
    res = forecast(CAT, far, read_forcing(tmp_path / "west.nc"), 6 * 3600, 3600, s)
    assert res.counts()["outside_domain"] == s.members
    assert res.lon.min() >= 4.0 - 1e-9 and np.all(res.status[-1] == OUTSIDE)


def test_a_fix_on_land_is_refused():
    fix = (np.array([T0]), np.array([60.39]), np.array([5.32]))    # Bergen
    with pytest.raises(UsageError, match="is on land"):
        forecast(CAT, fix, read_forcing(REPO / "data" / "examples" / "forcing_point.csv"), 3600, 3600, S)


@pytest.mark.parametrize("case", ["pressure-levels", "ensemble-members", "no-time", "bad-calendar", "too-fast"])
def test_bad_products_are_refused_clearly(case, tmp_path):
    path = era5_new(tmp_path / "w.nc", 40.0, -40.0)
    with xr.open_dataset(path, decode_times=False) as ds:
        ds = ds.load()
    expect = {"pressure-levels": "on pressure levels", "ensemble-members": "varies over 'number'",
              "no-time": "has no time dimension", "bad-calendar": "calendar '360_day'",
              "too-fast": "expected at most 100 m/s"}[case]
    if case == "pressure-levels":
        ds = ds.drop_vars("number").expand_dims(pressure_level=[850.0])
        ds["pressure_level"].attrs.update(units="hPa", standard_name="air_pressure")
    elif case == "ensemble-members":
        ds = ds.drop_vars("number").expand_dims(number=[0, 1])
    elif case == "no-time":
        ds = ds.isel(valid_time=0)
    elif case == "bad-calendar":
        ds.valid_time.attrs["calendar"] = "360_day"
    elif case == "too-fast":
        ds["u10"] = ds.u10 * 100
    ds.to_netcdf(tmp_path / "bad.nc")
    with pytest.raises(UsageError, match=expect):
        read_forcing(tmp_path / "bad.nc", hycom(tmp_path / "c.nc", 40.0, -40.0))


def test_two_files_with_wind_are_refused(tmp_path):
    a = era5_new(tmp_path / "a.nc", 40.0, -40.0)
    b = era5_old(tmp_path / "b.nc", 40.0, -40.0)
    with pytest.raises(UsageError, match="wind in .*a.nc and .*b.nc"):
        read_forcing(a, b, hycom(tmp_path / "c.nc", 40.0, -40.0))


def test_outputs_pass_the_cf_checker_and_open_as_kml_gpx_and_geojson_across_the_antimeridian(tmp_path, capsys):
    import gpxpy
    from test_forecast import validate_geojson

    gl = global_wind(tmp_path / "global.nc")
    cur = point_series(tmp_path / "cur.csv", -30.0, wind=False)
    fix = tmp_path / "fix.csv"
    fix.write_text("time,lat,lon\n2024-06-15T12:00:00Z,-30.0,179.8\n")
    out = tmp_path / "out"
    assert main(["forecast", "--category", "LIFE-RAFT-NB-2", "--fix", str(fix), "--forcing", str(gl), str(cur),
                 "--hours", "12", "--members", "50", "--out-dir", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "last fix -30.00000 N 179.80000 E" in printed and "50 active, 0 stranded, 0 left" in printed
    assert "all longitudes" in printed
    cc = subprocess.run([str(Path(sys.executable).parent / "compliance-checker"), "--test", "cf:1.11", str(out / "forecast.nc")],
                        capture_output=True, text=True)
    assert cc.returncode == 0 and "All tests passed!" in cc.stdout, cc.stdout
    ds = xr.open_dataset(out / "forecast.nc")
    assert float(ds.lon.min()) >= -180 and float(ds.lon.max()) < 180 and (ds.lon < 0).any() and (ds.lon > 0).any()
    assert ds.status.attrs["flag_meanings"] == "active stranded outside_domain" and ds.attrs["members_active"] == 50
    assert "_FillValue" not in ds.time.encoding or ds.time.encoding["_FillValue"] is None
    gj = json.loads((out / "forecast.geojson").read_text())
    validate_geojson(gj)
    track = next(f for f in gj["features"] if f["properties"]["kind"] == "median_track")
    assert track["geometry"]["type"] == "MultiLineString"            # RFC 7946 3.1.9: cut at the antimeridian
    gpx = gpxpy.parse((out / "forecast.gpx").read_text())
    pts = gpx.tracks[0].segments[0].points
    assert len(pts) == 13 and all(-180 <= p.longitude < 180 for p in pts) and pts[0].time.isoformat().startswith("2024-06-15T12")
    kml = (out / "forecast.kml").read_text()
    assert "<gx:Track" in kml and "90 % area +12 h" in kml and "NM2" in kml
    assert (out / "forecast.png").stat().st_size > 30000


def test_scalar_levels_of_the_other_field_are_not_taken(tmp_path):
    """One file, wind and current, a scalar height (100 m, the wind's) and a scalar depth (30 m, the
    current's) as coordinates of the whole file: xarray hands both to every variable, but the wind is
    scaled from 100 m and the current is refused as 30 m deep, each by its own kind of level."""
    with xr.open_dataset(REPO / "data" / "examples" / "forcing_grid.nc") as ds:
        ds = ds.load()
    ds = ds.drop_vars([c for c in ds.coords if ds[c].ndim == 0])
    ds = ds.assign_coords(height=((), 100.0, {"units": "m", "positive": "up", "axis": "Z"}),
                          depth=((), 0.494, {"units": "m", "positive": "down", "standard_name": "depth"}))
    ds.to_netcdf(tmp_path / "both.nc")
    f = read_forcing(tmp_path / "both.nc")
    assert "scalar height level 0 (100 m)" in f.wind.note and "scaled to 10 m" in f.wind.note
    assert "scalar depth level 0 (0.494 m deep)" in f.current.note and "height" not in f.current.note
    ds.assign_coords(depth=((), 30.0, ds.depth.attrs)).to_netcdf(tmp_path / "deep.nc")
    with pytest.raises(UsageError, match="30 m deep"):
        read_forcing(tmp_path / "deep.nc")


def test_a_roms_file_is_its_surface_current_east_north_and_a_roms_file_without_angle_is_refused(tmp_path):
    """ROMS's staggered u/v averaged to rho points, the s_rho level nearest 0, rotated by angle: the
    east/north current at the rho points equals the truth (linear in position, so the staggered
    average is exact), the island is land; without angle or mask_rho, one line naming what is missing."""
    lat0, lon0 = 66.0, 3.0
    c = read_forcing(gfs(tmp_path / "g.nc", lat0, lon0), roms(tmp_path / "r.nc", lat0, lon0)).current
    assert "ROMS u/v averaged to rho points, rotated to east/north by angle, s_rho level 2 (s = -0.05, the surface)" \
        in c.note
    T, Y, X = np.meshgrid(c.time, c.lat, c.lon, indexing="ij")
    e, n = truth("current", T, Y, X, lat0, lon0)
    sea = c.inside[None] & ~c.land[None] if c.land is not None else c.inside[None]
    assert sea.mean() > 0.5 and c.land.sum() > 0
    # the resampling onto lat/lon interpolates a field linear on the grid: exact but for the curvature
    np.testing.assert_allclose(c.u[np.broadcast_to(sea, c.u.shape)], e[np.broadcast_to(sea, e.shape)], atol=2e-4)
    np.testing.assert_allclose(c.v[np.broadcast_to(sea, c.v.shape)], n[np.broadcast_to(sea, n.shape)], atol=2e-4)
    for gone in ("angle", "mask_rho"):
        f = roms(tmp_path / f"no_{gone}.nc", lat0, lon0, drop=(gone,))
        with pytest.raises(UsageError, match=rf"no_{gone}\.nc: ROMS u/v on staggered grids but no {gone}; expected"):
            read_forcing(f)


def test_the_roms_current_agrees_with_opendrifts_roms_reader(tmp_path):
    """OpenDrift's reader_ROMS_native as the oracle: the same ROMS file (with the vertical grid
    OpenDrift needs: h, Cs_r, hc, Vtransform, mask_u/v), its current at 300 points inside the grid at
    three of the file's times, against ours (bilinear on our lat/lon grid): within 1 mm/s."""
    from opendrift.readers import reader_ROMS_native
    from scipy.interpolate import RegularGridInterpolator

    lat0, lon0 = 66.0, 3.0
    f = roms(tmp_path / "r.nc", lat0, lon0)
    with xr.open_dataset(f) as ds:
        ds = ds.load()
    n = ds.mask_rho.shape
    ds["h"] = (("eta_rho", "xi_rho"), np.full(n, 100.0), {"units": "meter"})
    ds["Cs_r"] = (("s_rho",), ds.s_rho.values)
    ds["hc"], ds["Vtransform"] = ((), 10.0), ((), 2)
    ds["mask_u"] = (("eta_u", "xi_u"), np.ones((n[0], n[1] - 1)))
    ds["mask_v"] = (("eta_v", "xi_v"), np.ones((n[0] - 1, n[1])))
    full = tmp_path / "r_full.nc"
    ds.to_netcdf(full)
    ours = read_forcing(gfs(tmp_path / "g.nc", lat0, lon0), full).current
    od = reader_ROMS_native.Reader(str(full))
    rng = np.random.default_rng(3)
    # interior points of the rotated grid, away from its edges and the island
    i, j = rng.uniform(8, n[1] - 8, 300), rng.uniform(8, n[0] - 8, 300)
    island = (np.abs(j - (n[0] // 2 - 18)) < 6) & (np.abs(i - (n[1] // 2 + 22)) < 6)
    i, j = i[~island], j[~island]
    lat = RegularGridInterpolator((np.arange(n[0]), np.arange(n[1])), ds.lat_rho.values)(np.stack([j, i], 1))
    lon = RegularGridInterpolator((np.arange(n[0]), np.arange(n[1])), ds.lon_rho.values)(np.stack([j, i], 1))
    for k in (1, 6, 12):
        t = ours.time[k]
        x, y = od.lonlat2xy(lon, lat)
        got = od.get_variables_interpolated_xy(["x_sea_water_velocity", "y_sea_water_velocity"],
                                               time=datetime.fromtimestamp(t, UTC).replace(tzinfo=None),
                                               x=x, y=y, z=np.zeros(len(x)))[0]
        for name, a in (("x_sea_water_velocity", ours.u[k]), ("y_sea_water_velocity", ours.v[k])):
            mine = RegularGridInterpolator((ours.lat, ours.lon), a)(np.stack([lat, lon], 1))
            np.testing.assert_allclose(mine, np.asarray(got[name]), atol=1e-3, err_msg=f"{name} at time {k}")


ORACLE = {   # layout: (writer, field, lat0, lon0, tolerance m/s against OpenDrift's reader_netCDF_CF_generic)
    "twin": (lambda p, a, b: twin(p, "wind", a, b), "wind", 57.0, -20.0, 1e-5),
    "era5-old": (era5_old, "wind", 57.0, -20.0, 1e-5),
    "era5-new": (era5_new, "wind", 40.0, -40.0, 1e-5),
    "cmems": (cmems, "current", 57.0, -20.0, 1e-5),
    "hycom": (hycom, "current", 40.0, -40.0, 1e-5),
    # OpenDrift rotates by the geodesic (WGS84) azimuth of a 10 m step along the grid's y axis; ours by
    # the grid's x axis on the projection's own lat/lon, which is how the test's truth is made (1.7 mm/s)
    "metno-lambert": (metno, "wind", 66.0, 3.0, 3e-3),
    # OpenDrift lists grid_eastward_wind under its own name and its ob_tran CRS counts as geographic,
    # so the test rotates its components itself (by OpenDrift's rotate_vectors); ours meet the exact
    # field to 7e-6 m/s, OpenDrift's to 0.8 mm/s
    "rotated-pole": (rotated_pole, "wind", 56.0, 4.0, 2e-3),
    # an ellipsoid (semi-axes) and km axes: OpenDrift 3.5e-5 m/s off the exact field, ours 1.7e-7
    "polar-stereographic": (polar, "current", 75.0, 20.0, 1e-4),
}


@pytest.mark.parametrize("layout", list(ORACLE))
def test_each_netcdf_layout_agrees_with_opendrifts_cf_reader(layout, tmp_path):
    """OpenDrift's reader_netCDF_CF_generic as the oracle: 200 points and two times of each layout
    its reader opens, its vectors rotated to east/north by its own rotate_vectors, against ours."""
    import logging

    from opendrift.readers import reader_netCDF_CF_generic
    from scipy.interpolate import RegularGridInterpolator

    writer, what, lat0, lon0, tol = ORACLE[layout]
    f = writer(tmp_path / "f.nc", lat0, lon0)
    ours = getattr(read_forcing(f), what)
    logging.getLogger("opendrift").setLevel(logging.ERROR)
    od = reader_netCDF_CF_generic.Reader(str(f))
    rng = np.random.default_rng(0)
    half = (0.8, 1.5) if layout.startswith(("metno", "rotated", "polar")) else (1.5, 2.0)
    lat, lon = lat0 + rng.uniform(-half[0], half[0], 200), lon0 + rng.uniform(-half[1], half[1], 200)
    names = ["x_wind", "y_wind"] if what == "wind" else ["x_sea_water_velocity", "y_sea_water_velocity"]
    if layout == "rotated-pole":
        names = ["grid_eastward_wind", "grid_northward_wind"]
    x, y = od.lonlat2xy(lon, lat)
    for k in (2, 8):
        got = od.get_variables_interpolated_xy(names, time=datetime.fromtimestamp(ours.time[k], UTC).replace(tzinfo=None),
                                               x=x, y=y, z=np.zeros(len(x)))[0]
        u, v = np.asarray(got[names[0]]), np.asarray(got[names[1]])
        if not od.proj.crs.is_geographic or layout == "rotated-pole":
            u, v = od.rotate_vectors(x, y, u, v, od.proj, "+proj=latlong")
        for a, b in ((ours.u[k], u), (ours.v[k], v)):
            mine = RegularGridInterpolator((ours.lat, ours.lon), a)(np.stack([lat, lon], 1))
            np.testing.assert_allclose(mine, b, atol=tol, err_msg=f"{layout} at time {k}")
