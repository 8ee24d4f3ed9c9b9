"""GRIB2 forcing (issue: forcing as SAR centres get it): real GRIB2 files written with ecCodes, as
ECMWF's open data and GFS's pgrb2 files come, read by `leeway forecast` as their netCDF twins are;
the bad GRIB files a duty officer meets refused in one line."""

from datetime import UTC, datetime

import numpy as np
import pytest
from test_forecast_products import S, cmems, fields, gap_m, grid, hycom, run, twin

from leeway.data.readers.forcing import read_forcing
from leeway.errors import UsageError
from leeway.wind import power_law

UV = {"u": 2, "v": 3}          # GRIB2 discipline 0, category 2 (momentum): parameter numbers of u and v


def message(f, comp: str, level: float, ref: float, step_h: int, values: np.ndarray, lat: np.ndarray,
            lon: np.ndarray, number: int | None = None, category: int = 2, parameter: int | None = None,
            level_type: int = 103):
    """One GRIB2 message of a regular lat/lon grid (``lat`` descending, ``lon`` ascending, as ECMWF
    and NCEP write them) through ecCodes: u or v wind (``comp``) at ``level`` m above ground
    (level type 103), valid at ``ref`` + ``step_h``."""
    import eccodes as ec

    h = ec.codes_grib_new_from_samples("GRIB2")
    r = datetime.fromtimestamp(ref, UTC)
    d = float(lat[0] - lat[1])
    for k, v in (("gridType", "regular_ll"), ("Ni", len(lon)), ("Nj", len(lat)),
                 ("latitudeOfFirstGridPointInDegrees", float(lat[0])),
                 ("longitudeOfFirstGridPointInDegrees", float(lon[0])),
                 ("latitudeOfLastGridPointInDegrees", float(lat[-1])),
                 ("longitudeOfLastGridPointInDegrees", float(lon[-1])),
                 ("iDirectionIncrementInDegrees", d), ("jDirectionIncrementInDegrees", d), ("jScansPositively", 0),
                 ("dataDate", int(r.strftime("%Y%m%d"))), ("dataTime", int(r.strftime("%H%M"))),
                 ("discipline", 0), ("parameterCategory", category),
                 ("parameterNumber", UV[comp] if parameter is None else parameter),
                 ("typeOfFirstFixedSurface", level_type), ("scaleFactorOfFirstFixedSurface", 0),
                 ("scaledValueOfFirstFixedSurface", int(level)), ("forecastTime", int(step_h))):
        ec.codes_set(h, k, v)
    if number is not None:
        ec.codes_set(h, "productDefinitionTemplateNumber", 1)
        ec.codes_set(h, "perturbationNumber", number)
        ec.codes_set(h, "numberOfForecastsInEnsemble", 10)
    ec.codes_set_values(h, np.asarray(values, float).ravel())
    ec.codes_write(h, f)
    ec.codes_release(h)


def ecmwf_open_data(path, lat0, lon0, levels=(10.0, 100.0), members=None, runs=1):
    """ECMWF open data as downloaded: one run, hourly steps, 10u/10v (and 100u/100v), lat 90 -> -90
    order, longitudes 0..360 (``runs`` > 1: later runs overlapping the first one's steps)."""
    t, lat, lon = grid(lat0, lon0)
    u, v = fields("wind", t, lat, lon, lat0, lon0)
    lat_d, lon_360 = lat[::-1], np.mod(lon, 360.0)
    order = np.argsort(lon_360)
    ref = t[0]
    with open(path, "wb") as f:
        for run_k in range(runs):
            for s in range(len(t) - run_k):
                for z in levels:
                    k = float(power_law(1.0, 10.0, z))
                    for comp, a in (("u", u), ("v", v)):
                        for m in ([None] if members is None else range(members)):
                            msg = (k * a[s + run_k])[::-1][:, order]
                            message(f, comp, z, ref + 3600.0 * run_k, s, msg, lat_d, lon_360[order], number=m)
    return path


def gfs_pgrb2(path, lat0, lon0):
    """A GFS pgrb2 file of UGRD/VGRD at 100 m only (some centres' wind is at hub height): scaled to
    10 m by the power law, as the netCDF GFS case is."""
    return ecmwf_open_data(path, lat0, lon0, levels=(100.0,))


CASES = {
    "ecmwf-open-data-10m-and-100m-with-cmems": (ecmwf_open_data, cmems, 57.0, -20.0),
    "gfs-pgrb2-100m-only-with-hycom": (gfs_pgrb2, hycom, 45.0, -30.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_grib2_file_forecasts_as_its_netcdf_twin(case, tmp_path):
    wind_w, cur_w, lat0, lon0 = CASES[case]
    prod = run([wind_w(tmp_path / "wind.grib2", lat0, lon0), cur_w(tmp_path / "cur.nc", lat0, lon0)], lat0, lon0)
    own = run([twin(tmp_path / "w_twin.nc", "wind", lat0, lon0), twin(tmp_path / "c_twin.nc", "current", lat0, lon0)],
              lat0, lon0)
    assert prod.counts() == {"active": S.members, "stranded": 0, "outside_domain": 0}
    assert gap_m(prod, own) < 5.0, gap_m(prod, own)


def test_the_grib_field_is_the_twins_field_and_says_what_was_read(tmp_path):
    lat0, lon0 = 57.0, -20.0
    g = read_forcing(ecmwf_open_data(tmp_path / "w.grib2", lat0, lon0)).wind
    n = read_forcing(twin(tmp_path / "w.nc", "wind", lat0, lon0)).wind
    np.testing.assert_array_equal(g.time, n.time)
    np.testing.assert_allclose(g.lat, n.lat, atol=1e-9)
    np.testing.assert_allclose(g.lon, n.lon, atol=1e-9)
    np.testing.assert_allclose(g.u, n.u, atol=2e-3)         # GRIB2's simple packing: 16 bits over the field's range
    np.testing.assert_allclose(g.v, n.v, atol=2e-3)
    assert "u10/v10" in g.note and "(10 m)" in g.note and "scaled" not in g.note
    h = read_forcing(gfs_pgrb2(tmp_path / "h.grib2", 45.0, -30.0)).wind
    assert "(100 m)" in h.note and "100 m wind scaled to 10 m by the power law" in h.note
    # a GRIB file is known by its first bytes whatever its name
    (tmp_path / "download.bin").write_bytes((tmp_path / "w.grib2").read_bytes())
    np.testing.assert_array_equal(read_forcing(tmp_path / "download.bin").wind.u, g.u)


def bad_grib(kind: str, path):
    lat0, lon0 = 57.0, -20.0
    t, lat, lon = grid(lat0, lon0, half=(0.5, 0.5), hours=3)
    if kind == "members":
        return ecmwf_open_data(path, lat0, lon0, levels=(10.0,), members=2)
    if kind == "overlapping runs":
        return ecmwf_open_data(path, lat0, lon0, levels=(10.0,), runs=2)
    with open(path, "wb") as f:
        for s in range(len(t)):
            if kind == "temperature only":          # 2 m temperature (category 0, parameter 0)
                message(f, "u", 2.0, t[0], s, np.full((len(lat), len(lon)), 285.0), lat[::-1], lon, category=0,
                        parameter=0)
            elif kind == "isobaric wind only":      # u/v at 850 hPa (level type 100, in Pa)
                for comp in "uv":
                    message(f, comp, 85000, t[0], s, np.full((len(lat), len(lon)), 9.0), lat[::-1], lon,
                            level_type=100)
    return path


@pytest.mark.parametrize("kind, message_part", [
    ("members", "come as 2 ensemble members; expected one forecast (select a member first, e.g. `grib_copy -w number=0"),
    ("overlapping runs", "(overlapping forecast runs); expected one message per valid time"),
    ("temperature only", "no wind variables: the GRIB messages hold 2t (heightAboveGround); expected 10 m wind"),
    ("isobaric wind only", "no wind variables: the GRIB messages hold u (isobaricInhPa), v (isobaricInhPa)"),
])
def test_a_bad_grib_file_is_refused_in_one_line_naming_it(kind, message_part, tmp_path):
    f = bad_grib(kind, tmp_path / "bad.grib2")
    with pytest.raises(UsageError) as e:
        read_forcing(f, fallback={})
    assert str(e.value).startswith(str(f)) and message_part in str(e.value) and "\n" not in str(e.value)


def test_a_file_that_is_not_grib_under_a_grib_name_is_refused(tmp_path):
    f = tmp_path / "wind.grib2"
    f.write_text("not a GRIB file\n")
    with pytest.raises(UsageError, match=r"wind\.grib2: not a readable GRIB file"):
        read_forcing(f)
