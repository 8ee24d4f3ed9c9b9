"""`leeway forecast`: the leeway ensemble's physics, its forcing readers, its CF/GeoJSON outputs,
and clear errors for bad input."""

import json
from dataclasses import replace

import numpy as np
import pytest
import xarray as xr
from conftest import REPO

from leeway.cli import main
from leeway.data.readers.forcing import Field, Forcing, read_forcing
from leeway.errors import UsageError
from leeway.forecast import forecast, read_fixes
from leeway.forecast.trajectory_ensemble import EARTH_RADIUS_M, EnsembleSettings
from leeway.leeway_table import LeewayCategory, category, load_categories

EX = REPO / "data" / "examples"
T0 = 1.7e9


def uniform(u, v, what, hours=4.0):
    t = T0 + np.array([0.0, hours * 3600])
    return Field(what, "test", t, np.zeros(1), np.zeros(1), np.full((2, 1, 1), u), np.full((2, 1, 1), v))


FIX = (np.array([T0]), np.array([60.0]), np.array([2.0]))    # the open North Sea: nothing strands
QUIET = EnsembleSettings(members=16, dt_s=600.0, wind_error_mps=0.0, current_error_mps=0.0, seed=3)


def test_the_table_is_opendrifts():
    cats = load_categories()
    assert len(cats) > 80 and "LIFE-RAFT-NB-2" in cats and "PIW-1" in cats
    assert cats["PIW-1"].dw_slope == pytest.approx(0.96)


def test_no_wind_moves_every_member_with_the_current_exactly():
    cat = category("SKIFF-2")
    f = Forcing(uniform(0.0, 0.0, "wind"), uniform(0.1, 0.2, "current"))
    calm = replace(cat, dw_offset=0.0, dw_std=0.0, cwr_offset=0.0, cwr_std=0.0, cwl_offset=0.0, cwl_std=0.0)
    res = forecast(calm, FIX, f, 3 * 3600, 3600, QUIET)
    t = 3 * 3600
    np.testing.assert_allclose(res.lat[-1], 60.0 + np.rad2deg(0.2 * t / EARTH_RADIUS_M), atol=2e-7)
    assert np.ptp(res.lon[-1]) < 1e-6 and res.lon[-1, 0] > 2.0


def test_downwind_leeway_is_slope_times_wind():
    cat = LeewayCategory("T", "test", 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    f = Forcing(uniform(0.0, 10.0, "wind"), uniform(0.0, 0.0, "current"))    # wind towards north
    res = forecast(cat, FIX, f, 3600, 3600, QUIET)
    north = np.deg2rad(res.lat[-1] - 60.0) * EARTH_RADIUS_M
    np.testing.assert_allclose(north, 0.03 * 10.0 * 3600, rtol=1e-5)


def test_gridded_uniform_forcing_gives_the_point_forecast(tmp_path):
    point = read_forcing(EX / "forcing_point.csv")
    ds = xr.Dataset(coords={"time": ("time", point.wind.time, {"standard_name": "time",
                                                               "units": "seconds since 1970-01-01 00:00:00"}),
                            "lat": ("lat", [59.0, 60.0, 61.0], {"standard_name": "latitude"}),
                            "lon": ("lon", [3.0, 4.0, 5.0], {"standard_name": "longitude"})})
    for name, sn, arr in (("u10", "eastward_wind", point.wind.u), ("v10", "northward_wind", point.wind.v),
                          ("uc", "eastward_sea_water_velocity", point.current.u),
                          ("vc", "northward_sea_water_velocity", point.current.v)):
        ds[name] = (("time", "lat", "lon"), np.broadcast_to(arr, (len(point.wind.time), 3, 3)).copy(),
                    {"standard_name": sn, "units": "m s-1"})
    ds.to_netcdf(tmp_path / "grid.nc")
    grid = read_forcing(tmp_path / "grid.nc")
    fixes = read_fixes(EX / "fix.csv")
    s = replace(QUIET, wind_error_mps=1.0, current_error_mps=0.05)
    a = forecast(category("LIFE-RAFT-NB-2"), fixes, point, 4 * 3600, 3600, s)
    b = forecast(category("LIFE-RAFT-NB-2"), fixes, grid, 4 * 3600, 3600, s)
    np.testing.assert_allclose(a.lat, b.lat, atol=1e-6)
    np.testing.assert_allclose(a.lon, b.lon, atol=1e-6)


def test_cli_writes_cf_trajectories_geojson_and_a_map(tmp_path, capsys):
    out = tmp_path / "fc"
    assert main(["forecast", "--object", "orange_inflatable", "--fix", str(EX / "fix.csv"),
                 "--forcing", str(EX / "forcing_point.csv"), "--hours", "3", "--members", "64",
                 "--params", str(REPO / "params.yaml"), "--objects", str(REPO / "data" / "objects.yaml"),
                 "--out-dir", str(out)]) == 0
    assert "LIFE-RAFT-NB-2" in capsys.readouterr().out
    raw = xr.open_dataset(out / "forecast.nc", decode_times=False)
    # CF-1.11 discrete sampling geometry, trajectory
    assert raw.attrs["featureType"] == "trajectory" and "CF-1.11" in raw.attrs["Conventions"]
    for key in ("title", "summary", "date_created", "time_coverage_start", "geospatial_lat_min"):
        assert key in raw.attrs                                               # ACDD
    assert raw.trajectory.attrs["cf_role"] == "trajectory_id" and raw.sizes["trajectory"] == 64
    assert raw.lat.dims == ("trajectory", "time") and raw.lat.attrs["standard_name"] == "latitude"
    assert raw.lat.attrs["units"] == "degrees_north" and raw.lon.attrs["units"] == "degrees_east"
    assert raw.time.attrs["units"].startswith("seconds since 1970-01-01") and raw.sizes["time"] == 4
    ds = xr.open_dataset(out / "forecast.nc")
    assert str(ds.time.values[0]).startswith("2024-06-15T12:00")
    import trajan  # noqa: F401  (registers the .traj accessor)
    tr = ds.traj                                                              # TrajAn reads it
    assert tr.is_orthogonal and tr.obs_dim == "time" and tr.trajectory_dim == "trajectory"
    assert tr.speed().shape == (64, 4) and np.all(np.isfinite(tr.tlat))
    gj = json.loads((out / "forecast.geojson").read_text())
    validate_geojson(gj)
    kinds = [f["properties"]["kind"] for f in gj["features"]]
    assert kinds.count("search_area") == 2 * 3 and "median_track" in kinds and "last_fix" in kinds
    assert (out / "forecast.png").stat().st_size > 10000
    areas = [f["properties"]["area_km2"] for f in gj["features"] if f["properties"]["kind"] == "search_area"]
    assert all(a > 0 for a in areas)


def validate_geojson(gj):
    """RFC 7946: a FeatureCollection of Features; positions [lon, lat] in range (cut at the
    antimeridian); polygon rings closed, counter-clockwise, valid."""
    from shapely.geometry import shape

    assert gj["type"] == "FeatureCollection" and gj["features"]
    for f in gj["features"]:
        assert f["type"] == "Feature" and isinstance(f["properties"], dict)
        g = f["geometry"]
        geom = shape(g)
        x0, y0, x1, y1 = geom.bounds
        assert -180 <= x0 and x1 <= 180 and -90 <= y0 and y1 <= 90
        assert geom.is_valid
        polys = [g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"] if g["type"] == "MultiPolygon" else []
        for rings, part in zip(polys, [geom] if g["type"] == "Polygon" else list(getattr(geom, "geoms", []))):
            ring = rings[0]
            assert ring[0] == ring[-1] and len(ring) >= 4 and part.exterior.is_ccw


@pytest.mark.parametrize("case", ["no-wind-variables", "window-not-covered", "bad-units", "fix-outside-grid",
                                  "unknown-category", "unknown-object", "output-exists"])
def test_bad_forecast_inputs_are_refused_clearly(case, tmp_path, capsys):
    ds = xr.open_dataset(EX / "forcing_grid.nc").load()
    forcing, fix = tmp_path / "f.nc", EX / "fix.csv"
    extra = ["--object", "banana_boat"]
    expect = ""
    if case == "no-wind-variables":            # nor current: a file that supplies neither (one alone is a fallback)
        ds = ds.drop_vars(["x_wind", "y_wind", "uo", "vo"])
        expect = "looked for standard_name eastward_wind/x_wind/grid_eastward_wind and northward_wind/y_wind/grid_northward_wind"
    elif case == "window-not-covered":
        extra += ["--hours", "30"]
        expect = "not the forecast window"
    elif case == "bad-units":
        ds["uo"].attrs["units"] = "furlongs per fortnight"
        expect = "uo has units 'furlongs per fortnight'"
    elif case == "fix-outside-grid":
        fix = tmp_path / "fix.csv"
        fix.write_text("time,lat,lon\n2024-06-15T12:00:00Z,62.0,4.3\n")
        expect = "outside the wind grid"
    elif case == "unknown-category":
        extra = ["--category", "LIFE-RAFT-XX-99"]
        expect = "unknown leeway category 'LIFE-RAFT-XX-99'"
    elif case == "unknown-object":
        extra = ["--object", "pedalo"]
        expect = "unknown object 'pedalo'"
    ds.to_netcdf(forcing)
    out = tmp_path / "out"
    if case == "output-exists":
        out.mkdir()
        (out / "forecast.nc").write_text("keep")
        expect = "pass --force"
    before = sorted(p.name for p in out.iterdir()) if out.exists() else []
    rc = main(["forecast", "--fix", str(fix), "--forcing", str(forcing), "--members", "8", "--hours", "2",
               "--params", str(REPO / "params.yaml"), "--objects", str(REPO / "data" / "objects.yaml"),
               "--out-dir", str(out), *extra])
    err = capsys.readouterr().err
    assert rc == 1 and expect in err and "Traceback" not in err, err
    assert (sorted(p.name for p in out.iterdir()) if out.exists() else []) == before


def test_fixes_must_be_time_lat_lon(tmp_path):
    f = tmp_path / "fix.csv"
    f.write_text("t,y,x\n")
    with pytest.raises(UsageError, match="fix.csv:1: expected the header time,lat,lon"):
        read_fixes(f)


def _calibration_file(path, folds=("orange_inflatable", "banana_boat")):
    from leeway.evaluation.calibration import ENSEMBLES, LEVELS, calibration_dataset

    n_f, shape = len(folds), (len(ENSEMBLES), 2, len(LEVELS), 3)
    coef = np.array([[0.03, 0.01, 0.004, -0.002], [0.05, 0.0, -0.01, 0.01]])[:n_f]
    res = {10: {"hits": np.ones(shape), "count": np.full(shape, 2.0), "area_m2": np.ones(shape), "coefficient": coef,
                "sigma": np.tile(np.array([0.5, 0.02, 0.01]), (2, n_f, 1))}}
    calibration_dataset(res, {10: np.array([10.0, 20.0, 30.0])}, list(folds)).to_netcdf(path)


def test_leeway_fit_model_is_the_objects_own_fold_and_drifts_by_it(tmp_path):
    from leeway.forecast.laws import fitted_law

    path = tmp_path / "leeway_fit.nc"
    _calibration_file(path)
    law, info = fitted_law("banana_boat", path)
    assert law.dw_slope == pytest.approx(5.0) and law.dw_offset == pytest.approx(0.0)
    assert law.cwr_slope == pytest.approx(1.0) and law.cwr_offset == pytest.approx(-1.0)   # right of downwind
    assert law.dw_std == pytest.approx(2.0) and info == {"t_h_s": 10, "fix_error_m": 0.5}
    f = Forcing(uniform(0.0, 10.0, "wind"), uniform(0.0, 0.0, "current"))   # wind towards north
    calm = replace(law, dw_std=0.0, cwr_std=0.0, cwl_std=0.0)
    res = forecast(calm, FIX, f, 3600, 3600, QUIET, "banana_boat", "leeway-fit")
    north = np.deg2rad(res.lat[-1] - 60.0) * EARTH_RADIUS_M
    east = np.deg2rad(res.lon[-1] - 2.0) * EARTH_RADIUS_M * np.cos(np.deg2rad(60.0))
    np.testing.assert_allclose(north, 0.05 * 10 * 3600, rtol=1e-4)
    # crosswind a_c U + b_c = -0.1 + 0.01 m/s to the right of downwind (north): towards west
    np.testing.assert_allclose(east, (-0.01 * 10 + 0.01) * 3600, rtol=1e-3)
    with pytest.raises(UsageError, match="no law fitted for 'deformed_inflatable'"):
        fitted_law("deformed_inflatable", path)


def test_opendrift_model_drifts_as_our_table_ensemble():
    cat = category("LIFE-RAFT-NB-2")
    f = Forcing(uniform(0.0, 10.0, "wind"), uniform(0.05, 0.0, "current"))
    s = replace(QUIET, members=400)     # the means' sampling error ~50 m of the 4.4 km drift: 5 % is > 4 sigma
    sea = (FIX[0], np.array([55.0]), np.array([-25.0]))     # open Atlantic: OpenDrift strands on its coastline
    od = forecast(cat, sea, f, 2 * 3600, 3600, s, "x", "opendrift")
    ours = forecast(cat, sea, f, 2 * 3600, 3600, s, "x", "table")
    assert od.lat.shape == ours.lat.shape == (3, 400) and od.model == "opendrift"
    k = np.cos(np.deg2rad(55.0))
    d = lambda r: EARTH_RADIUS_M * np.deg2rad(np.hypot(np.mean(r.lat[-1]) - 55.0, k * (np.mean(r.lon[-1]) + 25.0)))
    gap = EARTH_RADIUS_M * np.deg2rad(np.hypot(np.mean(od.lat[-1] - ours.lat[-1]), k * np.mean(od.lon[-1] - ours.lon[-1])))
    assert gap < 0.05 * d(od), (gap, d(od))              # same law: means within 5 % of the drift


def _untrained_weights(path):
    from leeway.models.coefficients.cnn import build
    from leeway.models.coefficients.train import save_weights

    save_weights(build("lightweight_cnn", 0, 128), path, {"mean": np.array([1.0, 0.0], np.float32),
                                                          "std": np.array([0.5, 0.2], np.float32)})


def test_a_new_object_gets_downwind_leeway_from_the_drag_balance_and_the_rest_from_its_nearest_category(tmp_path):
    from leeway.drag import RHO_AIR, RHO_WATER
    from leeway.forecast.laws import new_object_law
    from leeway.params import load_params

    w = tmp_path / "w.npz"
    _untrained_weights(w)
    law, info = new_object_law(EX / "dinghy.yaml", "a person in the water wearing a life jacket, floating upright",
                               0.3, 0.6, load_params(REPO / "params.yaml"), w)
    assert info["nearest_category"].startswith("PIW") and 0 < info["similarity"] <= 1
    assert law.dw_slope == pytest.approx(100 * np.sqrt(RHO_AIR * 0.3 / (RHO_WATER * 0.6)))   # C_D cancels
    near = category(info["nearest_category"])
    assert (law.cwr_slope, law.cwl_std, law.dw_std) == (near.cwr_slope, near.cwl_std, near.dw_std)
    assert np.isfinite([info["cd"], info["cl"]]).all()
    with pytest.raises(UsageError, match="new_object.air_area_m2 -1"):
        new_object_law(EX / "dinghy.yaml", "raft", -1, 0.6, load_params(REPO / "params.yaml"), w)


def test_readme_forecasts_a_new_object(tmp_path):
    """The README's new-object command, with an untrained CNN's weights (the tests run before the
    pipeline trains it)."""
    import re
    import shlex

    text = (REPO / "README.md").read_text()
    block = re.search(r"## Quick start\n\n```bash\n(.*?)```", text, re.S).group(1)
    line = next(ln.split("  #")[0].strip() for ln in block.splitlines() if "--silhouette" in ln)
    w = tmp_path / "w.npz"
    _untrained_weights(w)
    argv = shlex.split(line)[1:] + ["--members", "16", "--out-dir", str(tmp_path / "new"), "--cnn-weights", str(w),
                                    "--params", str(REPO / "params.yaml")]
    argv = [str(REPO / a) if a.startswith("data/examples/") else a for a in argv]
    assert main(argv) == 0
    ds = xr.open_dataset(tmp_path / "new" / "forecast.nc")
    assert ds.attrs["drift_model"] == "table" and ds.attrs["law_nearest_category"]
    validate_geojson(json.loads((tmp_path / "new" / "forecast.geojson").read_text()))


@pytest.mark.parametrize("case", ["fit-never-made", "fit-new-object", "new-object-incomplete", "new-object-no-weights",
                                  "fit-without-object"])
def test_bad_model_choices_are_refused_clearly(case, tmp_path, capsys):
    base = ["forecast", "--fix", str(EX / "fix.csv"), "--forcing", str(EX / "forcing_point.csv"), "--members", "8",
            "--hours", "2", "--params", str(REPO / "params.yaml"), "--objects", str(REPO / "data" / "objects.yaml"),
            "--out-dir", str(tmp_path / "out")]
    new = ["--silhouette", str(EX / "dinghy.yaml"), "--description", "dinghy", "--air-area", "1", "--water-area", "0.5"]
    extra, expect = {
        "fit-never-made": (["--object", "banana_boat", "--model", "leeway-fit", "--calibration", str(tmp_path / "no.nc")],
                           "`dvc repro calibrate` makes them"),
        "fit-new-object": (new + ["--model", "leeway-fit"], "a new object has no fitted law"),
        "new-object-incomplete": (new[:4], "needs all of --silhouette, --description, --air-area and --water-area"),
        "new-object-no-weights": (new + ["--cnn-weights", str(tmp_path / "none.npz")], "run `dvc repro coefficients`"),
        "fit-without-object": (["--category", "PIW-1", "--model", "leeway-fit"], "needs a catalogue --object"),
    }[case]
    assert main(base + extra) == 1
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_the_ensemble_does_not_depend_on_how_its_steps_are_chunked():
    from leeway.forecast.trajectory_ensemble import leeway_ensemble

    f = read_forcing(EX / "forcing_grid.nc")
    t, lat, lon = read_fixes(EX / "fix.csv")
    s = EnsembleSettings(members=32, dt_s=600.0, seed=5)          # forcing errors and jibes drawn
    a = leeway_ensemble(f, category("LIFE-RAFT-NB-2"), lat[-1], lon[-1], t[-1], 30, s, chunks=1)
    b = leeway_ensemble(f, category("LIFE-RAFT-NB-2"), lat[-1], lon[-1], t[-1], 30, s, chunks=7)
    assert a[0].shape == (31, 32)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


@pytest.mark.parametrize("case", ["never-trained", "ensemble-never-trained", "ensemble-never-trained-too-long", "too-long",
                                  "short-track", "not-an-object", "not-a-model"])
def test_bad_learned_forecasts_are_refused_clearly(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)                     # no pipeline outputs here (data/models, data/windows, ...)
    if "never-trained" not in case:                 # the artifacts are there (their names): the later refusals show
        for m in ("rnn",):
            for d, ext in (("models", "npz"), ("predictions", "nc")):
                (tmp_path / "data" / "lake" / d / m).mkdir(parents=True, exist_ok=True)
                (tmp_path / "data" / "lake" / d / m / f"forecast_th10.{ext}").touch()
        (tmp_path / "data" / "lake" / "windows").mkdir(parents=True)
        (tmp_path / "data" / "lake" / "windows" / "forecast_th10.nc").touch()
        (tmp_path / "data" / "coefficients").mkdir(parents=True)
        (tmp_path / "data" / "coefficients" / "object_coefficients.nc").touch()
    track = tmp_path / "track.csv"
    n = 30 if case == "short-track" else 200
    track.write_text("time,lat,lon\n" + "".join(f"2024-06-15T12:{i // 60:02d}:{i % 60:02d}Z,59.95,{4.3 + i * 1e-6:.7f}\n"
                                                 for i in range(n)))
    hours = "1" if "too-long" in case else str(100 / 3600)
    model = "curve_fit" if case == "not-a-model" else "ensemble" if case.startswith("ensemble") else "rnn"
    obj = "pedalo" if case == "not-an-object" else "banana_boat"
    rc = main(["forecast", "--object", obj, "--model", model, "--fix", str(track), "--forcing", str(EX / "forcing_point.csv"),
               "--hours", hours, "--members", "8", "--params", str(REPO / "params.yaml"),
               "--objects", str(REPO / "data" / "objects.yaml"), "--out-dir", str(tmp_path / "out")])
    err = capsys.readouterr().err
    expect = {"never-trained": "`dvc repro train@lake-rnn` makes it",
              "ensemble-never-trained": "`dvc repro train@lake-rnn` makes it",
              "ensemble-never-trained-too-long": "`dvc repro train@lake-rnn` makes it", "too-long": "forecasts leads of 10 s up to 100 s",
              "short-track": "needs a track of at least", "not-an-object": "'pedalo' is not a catalogue object",
              "not-a-model": "not a neural drift model"}[case]
    assert rc == 1 and expect in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_a_regular_axis_finds_its_cells_by_arithmetic_as_searchsorted_does():
    import jax.numpy as jnp

    from leeway.forecast.trajectory_ensemble import _axis_weights, _regular

    axis = np.round(np.arange(59.65, 60.26, 0.1), 3)
    grid = jnp.asarray(axis)
    x = jnp.asarray(np.random.default_rng(0).uniform(59.4, 60.5, 500))
    assert _regular(axis) and _regular(axis.astype(np.float32)) and not _regular(np.array([0.0, 1.0, 3.0]))
    for a, b in zip(_axis_weights(grid, x, True), _axis_weights(grid, x, False)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-6)


def test_an_excel_csv_of_fixes_with_a_bom_is_read(tmp_path):
    f = tmp_path / "fix.csv"
    f.write_bytes("\ufefftime,lat,lon\r\n2024-06-15T12:00:00Z,59.95,4.3\r\n".encode("utf-8"))
    t, lat, lon = read_fixes(f)
    assert lat.tolist() == [59.95] and lon.tolist() == [4.3]


@pytest.mark.parametrize("fault", ["full-disk", "ctrl-c"])
def test_a_fault_while_writing_leaves_no_output_and_one_line(fault, tmp_path, capsys, monkeypatch):
    import errno

    import leeway.forecast.output as output

    def boom(*a, **k):
        if fault == "ctrl-c":
            raise KeyboardInterrupt
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output, "write_gpx", boom)          # after forecast.nc, .geojson and .kml were staged
    out = tmp_path / "out"
    rc = main(["forecast", "--category", "LIFE-RAFT-NB-2", "--fix", str(EX / "fix.csv"), "--forcing",
               str(EX / "forcing_grid.nc"), "--hours", "2", "--members", "8", "--out-dir", str(out)])
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    if fault == "ctrl-c":
        assert rc == 130 and "interrupted" in err
    else:
        assert rc == 1 and "No space left on device" in err and "none was written" in err
    assert not out.exists()                       # no outputs, no temporaries: the folder it made is gone too
