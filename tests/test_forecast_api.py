"""The forecast as a library: one request, one result (docs/api.md). Requests built from arrays, not
files; refusals that name the request's fields; the CLI a shell over ``run``; the track-corrected
(recent-error) forecast against its known answer."""

import json
import re
from dataclasses import replace

import numpy as np
import pytest
import xarray as xr
from conftest import REPO

from leeway.cli import main
from leeway.data.readers.forcing import Field, Forcing
from leeway.forecast import Fixes, ForecastRequest, ForecastResult, NewObject, RequestError, run
from leeway.forecast.trajectory_ensemble import EARTH_RADIUS_M
from leeway.leeway_table import category

EX = REPO / "data" / "examples"
T0 = 1.7e9


def uniform(u, v, what, hours=8.0, t_start=T0 - 3 * 3600):
    t = t_start + np.array([0.0, hours * 3600 + 3 * 3600])
    return Field(what, "arrays", t, np.zeros(1), np.zeros(1), np.full((2, 1, 1), u), np.full((2, 1, 1), v))


def track(v_east, hours=1.0, every_s=600.0, lat0=60.0, lon0=2.0):
    """Fixes of an object drifting east at ``v_east`` m/s for ``hours``, the last at (lat0, lon0) at T0."""
    from leeway.geo import LocalFrame

    tau = np.arange(-hours * 3600, 1e-6, every_s)
    lat, lon, _ = LocalFrame(lat0, lon0).to_geodetic(v_east * tau, np.zeros_like(tau))
    return Fixes(T0 + tau, lat, lon)


def request(**kw):
    base = dict(fixes=track(0.1), forcing=Forcing(uniform(0.0, 0.0, "wind"), uniform(0.1, 0.0, "current")),
                category="LIFE-RAFT-NB-2", hours=3.0, members=16, seed=1, land=False)
    return ForecastRequest(**{**base, **kw})


def test_a_request_from_arrays_runs_and_its_result_writes_every_output(tmp_path):
    res = run(request())
    assert isinstance(res, ForecastResult) and res.lat.shape == (4, 16) and res.counts()["active"] == 16
    assert res.stranding()["fraction"].tolist() == [0.0] * 4 and np.isnan(res.stranding()["time"]).all()
    assert res.provenance["model"] == "table" and res.provenance["forcing_mode"] == "forcing-forecast"
    ds = res.to_xarray()
    assert ds.attrs["featureType"] == "trajectory" and ds.sizes == {"trajectory": 16, "time": 4}
    res.to_netcdf(tmp_path / "f.nc")
    with xr.open_dataset(tmp_path / "f.nc") as back:
        np.testing.assert_allclose(back.lat.values, res.lat.T)
    gj = res.to_geojson(tmp_path / "f.geojson")
    assert [f["properties"]["kind"] for f in gj["features"]].count("search_area") == 2 * 3
    assert res.to_kml(tmp_path / "f.kml").stat().st_size > 500 and res.to_gpx(tmp_path / "f.gpx").stat().st_size > 200
    fig = res.plot(land=False)
    assert fig.axes and fig.axes[0].get_title()
    paths = res.write(tmp_path / "all")
    assert sorted(p.suffix for p in paths.values()) == [".geojson", ".gpx", ".kml", ".nc", ".png"]
    with pytest.raises(RequestError, match="pass force to overwrite"):
        res.write(tmp_path / "all")


def test_the_cli_is_a_shell_over_run(tmp_path, capsys):
    """The same forecast from the flags and from a request: the same members, the same files."""
    args = ["--category", "LIFE-RAFT-NB-2", "--fix", str(EX / "fix.csv"), "--forcing", str(EX / "forcing_grid.nc"),
            "--hours", "3", "--members", "32", "--seed", "4"]
    assert main(["forecast", *args, "--out-dir", str(tmp_path / "cli")]) == 0
    printed = capsys.readouterr().out
    res = run(ForecastRequest(fixes=EX / "fix.csv", forcing=[EX / "forcing_grid.nc"], category="LIFE-RAFT-NB-2",
                              hours=3, members=32, seed=4))
    with xr.open_dataset(tmp_path / "cli" / "forecast.nc") as cli:
        np.testing.assert_array_equal(cli.lat.values, res.lat.T)
        assert cli.attrs["params_hash"] == res.provenance["inputs_hash"]
    assert res.headline() in printed and res.summary() in printed


# (request changes, the field the refusal names, text of the message)
BAD = [
    ({"members": 1}, "members", "members 1: expected 2 to 100000 members"),
    ({"members": 10_000_000}, "members", "members 10000000"),
    ({"hours": -1.0}, "hours", "hours -1.0: expected a forecast length"),
    ({"hours": float("nan")}, "hours", "hours nan"),
    ({"hours": float("inf")}, "hours", "hours inf"),
    ({"hours": 1e9}, "hours", "hours 1000000000.0"),
    ({"step_minutes": 0.0}, "step_minutes", "step_minutes 0.0: expected an integration step"),
    ({"output_minutes": 25.0}, "output_minutes", "output_minutes (25) must be a multiple of step_minutes (10)"),
    ({"wind_error_mps": -1.0}, "wind_error_mps", "wind_error_mps -1.0"),
    ({"jibe_per_hour": 5.0}, "jibe_per_hour", "jibe_per_hour 5.0"),
    ({"object_id": "banana_boat"}, "category", "object_id and category: give one"),
    ({"category": None}, "object_id", "give object_id (a catalogue id), category or a new object"),
    ({"category": None, "new_object": NewObject(EX / "dinghy.yaml", "dinghy", None, 0.4)}, "new_object",
     "needs all of new_object.silhouette, new_object.description, new_object.air_area_m2 and new_object.water_area_m2"),
    ({"category": None, "new_object": NewObject(EX / "dinghy.yaml", "dinghy", -1.0, 0.4)}, "new_object.air_area_m2",
     "new_object.air_area_m2 -1.0: expected an area in m2 > 0"),
    ({"category": None, "new_object": NewObject(EX / "dinghy.yaml", "  ", 1.0, 0.4)}, "new_object.description",
     "the object's description text is empty"),
    ({"category": None, "new_object": NewObject(EX / "dinghy.yaml", "dinghy", 1.0, 0.4), "model": "leeway-fit"},
     "model", "a new object has no fitted law"),
    ({"model": "leeway-fit"}, "object_id", "model leeway-fit needs a catalogue object_id"),
    ({"model": "rnn"}, "object_id", "model rnn (a learned model) needs a catalogue object_id"),
    ({"model": "recent-error", "fixes": track(0.1, hours=0.5)}, "fixes", "needs a recent track"),
    ({"fixes": Fixes(np.array([T0, T0 - 1]), np.array([60.0, 60.0]), np.array([2.0, 2.0]))}, "fixes",
     "fixes: fix 1: fix times must increase"),
    ({"fixes": (np.array([T0]), np.array([95.0]), np.array([2.0]))}, "fixes", "is not a latitude"),
    ({"fixes": (np.array([T0, T0 + 1]), np.array([60.0]), np.array([2.0]))}, "fixes", "1-D arrays of one length"),
    ({"recent_error_hours": 0.0, "model": "recent-error"}, "recent_error_hours", "recent_error_hours 0.0"),
]


@pytest.mark.parametrize("change, field, text", BAD, ids=[f"{i}-{b[1]}" for i, b in enumerate(BAD)])
def test_a_bad_request_is_refused_naming_its_field(change, field, text):
    with pytest.raises(RequestError) as exc:
        run(request(**change))
    assert exc.value.field == field and text in str(exc.value), str(exc.value)
    assert not re.search(r"(^|\s)--[a-z]", str(exc.value)), f"a flag in a library error: {exc.value}"


def test_the_cli_renders_a_request_error_with_its_flags(tmp_path, capsys):
    rc = main(["forecast", "--category", "PIW-1", "--fix", str(EX / "fix.csv"), "--forcing", str(EX / "forcing_point.csv"),
               "--output-minutes", "25", "--out-dir", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 1 and "--output-minutes (25) must be a multiple of --step-minutes (10)" in err, err
    assert not (tmp_path / "out").exists()


# -- the track-corrected forecast ----------------------------------------------------------------------

def calm_law():
    cat = category("SKIFF-2")
    return replace(cat, dw_offset=0.0, dw_std=0.0, cwr_offset=0.0, cwr_std=0.0, cwl_offset=0.0, cwl_std=0.0)


@pytest.mark.parametrize("T_hours", [2.0, 0.5])
def test_recent_error_adds_the_decaying_residual_of_the_track_exactly(T_hours):
    """Current 0.1 m/s east, no wind, the object seen drifting at 0.3 m/s east for an hour: r0 = 0.2 m/s
    east; each Euler step of dt adds r0 exp(-k dt / T) dt to the physics (to round-off), and the
    displacement tends to r0 T (1 - exp(-tau / T)) as dt -> 0."""
    from leeway.forecast.physics import recent_error
    from leeway.forecast.trajectory_ensemble import EnsembleSettings

    f = Forcing(uniform(0.0, 0.0, "wind"), uniform(0.1, 0.0, "current"))
    s = EnsembleSettings(members=4, dt_s=600.0, wind_error_mps=0.0, current_error_mps=0.0, seed=2)
    fixes = track(0.3)
    res = recent_error(calm_law(), tuple(fixes), f, 3 * 3600, 3600, s, land=False, T_hours=T_hours)
    assert res.model == "recent-error"
    assert res.info["recent_error_east_mps"] == pytest.approx(0.2, abs=1e-5)
    assert res.info["recent_error_north_mps"] == pytest.approx(0.0, abs=1e-5)
    assert res.info["recent_error_T_from"] == "given" and "7 fixes" in res.info["recent_track"]
    T, dt = T_hours * 3600, 600.0
    for k, tau in enumerate(res.time - T0):
        n = int(round(tau / dt))
        euler = 0.1 * tau + 0.2 * dt * np.sum(np.exp(-np.arange(n) * dt / T))
        east = np.deg2rad(res.lon[k] - 2.0) * EARTH_RADIUS_M * np.cos(np.deg2rad(60.0))
        np.testing.assert_allclose(east, euler, atol=0.05)
        assert 0 <= euler - 0.1 * tau - 0.2 * T * -np.expm1(-tau / T) <= 0.2 * dt    # a left Riemann sum of the decay
    np.testing.assert_allclose(res.lat, 60.0, atol=1e-9)


def test_recent_error_with_no_residual_is_the_physics():
    """A track that drifts exactly as the law says leaves the table forecast unchanged."""
    a = run(request(fixes=track(0.1)))
    b = run(request(fixes=track(0.1), model="recent-error", recent_error_hours=3.0))
    assert abs(b.info["recent_error_east_mps"]) < 1e-6
    np.testing.assert_allclose(b.lat, a.lat, atol=1e-9)
    np.testing.assert_allclose(b.lon, a.lon, atol=1e-9)


def test_recent_error_takes_t_from_the_pipelines_fit_or_says_it_used_the_default(tmp_path):
    from leeway.forecast.physics import DEFAULT_T_S, persistence_time

    T, where = persistence_time(None, tmp_path / "none.nc")
    assert T == DEFAULT_T_S and "stated default" in where
    fit = tmp_path / "fit.nc"
    xr.Dataset({"coefficient": (("fold", "recent_error_term"), [[0.03, 0, 0, 0, 7200.0, 1], [0.03, 0, 0, 0, 10800.0, 1],
                                                                 [0.03, 0, 0, 0, 36000.0, 0]])}).to_netcdf(fit)
    T, where = persistence_time(None, fit)
    assert T == 10800.0 and "median of 3 folds" in where
    assert persistence_time(1.5, fit) == (5400.0, "given")


def test_the_cli_runs_the_recent_error_forecast_and_says_what_residual_it_used(tmp_path, capsys):
    rc = main(["forecast", "--category", "LIFE-RAFT-NB-2", "--model", "recent-error", "--fix", str(EX / "track.csv"),
               "--forcing", str(EX / "forcing_grid.nc"), "--hours", "3", "--members", "16", "--recent-error-hours", "4",
               "--out-dir", str(tmp_path / "re")])
    out = capsys.readouterr().out
    assert rc == 0 and "recent_error_east_mps" in out and "recent_error_T_from given" in out, out
    with xr.open_dataset(tmp_path / "re" / "forecast.nc") as ds:
        assert ds.attrs["drift_model"] == "recent-error" and ds.attrs["law_recent_error_T_h"] == 4.0


def test_the_chart_dates_its_labels_never_piles_them_up_and_keeps_the_legend_off_the_data():
    """A drift that stops (no wind, no current): the median sits on the fix at every hour, so two
    time labels (the first hour's, the end's beside it), dated; the datum and the last fix in degrees and decimal minutes; the legend below
    the map."""
    calm = Forcing(uniform(0.0, 0.0, "wind"), uniform(0.0, 0.0, "current"))
    res = run(request(forcing=calm, hours=6.0, current_error_mps=0.0, wind_error_mps=0.0))
    fig = res.plot(land=False)
    ax = fig.axes[0]
    fig.canvas.draw()
    labels = [t for t in ax.texts if t.get_text().startswith("+") and " h " in t.get_text()]
    # the first hour's label, then none on top of it, and the end's beside it where there is room
    assert [t.get_text() for t in labels] == ["+1 h 14 Nov 23:13Z", "+6 h 15 Nov 04:13Z"], [t.get_text() for t in labels]
    assert not labels[0].get_window_extent().overlaps(labels[1].get_window_extent())
    legend = ax.get_legend()
    assert legend.get_window_extent().y1 <= ax.get_window_extent().y0 + 1      # below the map, not on it
    entries = [t.get_text() for t in legend.get_texts()]
    assert any(e.startswith("datum +6 h") and "60°00.00'N" in e for e in entries), entries
    assert any(e.startswith("last fix 14 Nov 22:13Z") and "2°00.00'E" in e for e in entries), entries
    moving = run(request(hours=6.0))                                   # 0.1 m/s east, along the labels
    fig = moving.plot(land=False)
    fig.canvas.draw()
    boxes = [t.get_window_extent() for t in fig.axes[0].texts if " h " in t.get_text()]
    assert len(boxes) >= 2 and not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_the_stranding_summary_groups_members_by_stretch_of_coast(tmp_path):
    """Ten members stranded along 3 km of one coast from +1 h, five on a point 20 km away at +2 h, five
    afloat: two stretches, largest first, with their shares, ends and first and median times; in the
    summary, the netCDF, the GeoJSON and the KML."""
    from leeway.forecast.land import ACTIVE, STRANDED
    from leeway.forecast.physics import with_areas
    from leeway.forecast.trajectory_ensemble import EnsembleSettings
    from leeway.leeway_table import category

    t = T0 + np.arange(4) * 3600.0
    k = np.cos(np.deg2rad(60.0))
    dlon = lambda km: np.rad2deg(km * 1e3 / (EARTH_RADIUS_M * k))
    lon_end = np.r_[2.0 + dlon(np.linspace(0, 3, 10)), np.full(5, 2.0 + dlon(20.0)), 2.0 + dlon(np.arange(5) + 5)]
    lat = np.full((4, 20), 60.0)
    lon = np.linspace(np.full(20, 2.0), lon_end, 4)
    status = np.full((4, 20), ACTIVE, np.uint8)
    status[1:, :10] = STRANDED
    status[2:, 10:15] = STRANDED
    status[1:, 5] = [ACTIVE, STRANDED, STRANDED]          # one of the ten strands an hour later
    res = with_areas(ForecastResult(category("LIFE-RAFT-NB-2"), "raft", t, lat, lon, EnsembleSettings(members=20),
                                    Forcing(uniform(0, 0, "wind"), uniform(0, 0, "current")), status=status))
    segs = res.stranding()["segments"]
    assert [s["members"] for s in segs] == [10, 5] and segs[0]["share"] == 0.5
    assert segs[0]["length_km"] == pytest.approx(3.0, abs=0.01) and segs[1]["length_km"] == 0.0
    assert segs[0]["first_s"] == T0 + 3600 and segs[0]["median_s"] == T0 + 3600 and segs[1]["first_s"] == T0 + 7200
    lines = res.stranding_lines()
    assert lines[0] == "stranded: 15 of 20 members (75%) on 2 stretch(es) of coast"
    assert lines[1].startswith("  50% (10) on 3.0 km from 60°00.00'N 2°00.00'E to") and "first +1 h" in lines[1]
    assert lines[1] in res.summary()
    paths = res.write(tmp_path / "o")
    with xr.open_dataset(paths["nc"]) as ds:
        assert ds.attrs["stranding"].startswith("stranded: 15 of 20 members")
    gj = res.to_geojson()
    strand = [f for f in gj["features"] if f["properties"]["kind"] == "stranding_segment"]
    assert [f["geometry"]["type"] for f in strand] == ["MultiPoint", "MultiPoint"] and strand[0]["properties"]["members"] == 10
    assert len(strand[0]["geometry"]["coordinates"]) == 10 and len(strand[1]["geometry"]["coordinates"]) == 1
    assert paths["kml"].read_text().count("<name>stranding ") == 2


def test_the_datum_is_never_on_land():
    """Members afloat on both sides of the Isle of Wight (the Solent and the Channel): their median
    lies on the island, so the datum is the afloat member nearest it, and the chart says so;
    with --no-land (no coastline) the median stands."""
    from leeway.forecast.chart import datum
    from leeway.forecast.land import on_land
    from leeway.forecast.trajectory_ensemble import EnsembleSettings

    t = T0 + np.arange(2) * 3600.0
    lat = np.array([np.full(6, 50.7), [50.78, 50.79, 50.80, 50.55, 50.54, 50.53]])
    lon = np.array([np.full(6, -1.3), [-1.30, -1.31, -1.29, -1.30, -1.31, -1.29]])
    assert not on_land(lat[-1], lon[-1]).any() and on_land(np.median(lat[-1]), np.median(lon[-1]))[0]
    res = ForecastResult(category("LIFE-RAFT-NB-2"), "raft", t, lat, lon, EnsembleSettings(members=6),
                         Forcing(uniform(0, 0, "wind"), uniform(0, 0, "current")))
    d_lat, d_lon, n, moved = datum(res)
    assert moved and n == 6 and not on_land(d_lat, d_lon)[0]
    assert (d_lat, d_lon) in set(zip(lat[-1], lon[-1])) and d_lat in (50.78, 50.55)
    assert datum(res, land=False) == (float(np.median(lat[-1])), float(np.median(lon[-1])), 6, False)
    labels = [t.get_text() for t in res.plot().axes[0].get_legend().get_texts()]
    assert any("the afloat member nearest the median of 6, which is on land" in s for s in labels)


def test_search_areas_hold_the_members_afloat_and_only_the_sea(tmp_path):
    """Members afloat in the Solent and the Channel on both sides of the Isle of Wight, 40 stranded on
    it: the 90 % area is the ellipse of the members afloat (the stranded left out), less the island
    and the mainland under it; its km2 are the ellipse's share at sea (Monte Carlo over the ellipse
    against the GSHHG mask: within 0.02), its inside is at sea but for the raster's edge cells; with
    fewer than 3 afloat, the area holds all members (the coast to search); the outputs carry it."""
    from shapely import contains_xy

    from leeway.forecast.areas import containment, with_areas
    from leeway.forecast.land import STRANDED, on_land
    from leeway.forecast.trajectory_ensemble import EnsembleSettings

    rng = np.random.default_rng(0)
    la = np.r_[rng.normal(50.775, 0.008, 200), rng.normal(50.55, 0.01, 200)]
    lo = rng.uniform(-1.45, -1.15, 400)
    sea = ~on_land(la, lo)
    isle = (np.full(40, 50.67), np.linspace(-1.45, -1.15, 40))
    assert on_land(*isle).all() and sea.sum() > 300
    lat = np.array([np.full(sea.sum() + 40, 50.7), np.r_[la[sea], isle[0]]])
    lon = np.array([np.full(sea.sum() + 40, -1.3), np.r_[lo[sea], isle[1]]])
    status = np.zeros(lat.shape, np.uint8)
    status[1, sea.sum():] = STRANDED
    res = ForecastResult(category("LIFE-RAFT-NB-2"), "raft", T0 + np.arange(2) * 3600.0, lat, lon,
                         EnsembleSettings(members=lat.shape[1]), Forcing(uniform(0, 0, "wind"), uniform(0, 0, "current")),
                         status=status)
    with_areas(res, sea=True)
    poly, km2 = res.areas[-1][0.9]
    whole, whole_km2 = containment(la[sea], lo[sea], 0.9)                # the afloat members' ellipse, land and all
    assert res.area_basis[-1] == f"{sea.sum()} members afloat, sea only"
    x = rng.uniform(whole.bounds[0], whole.bounds[2], 100_000)
    y = rng.uniform(whole.bounds[1], whole.bounds[3], 100_000)
    inside = contains_xy(whole, x, y)
    share = 1.0 - on_land(y[inside], x[inside]).mean()
    assert 0.3 < share < 0.8 and abs(km2 / whole_km2 - share) < 0.02, (km2, whole_km2, share)
    clipped = contains_xy(poly, x, y)
    assert on_land(y[clipped], x[clipped]).mean() < 0.02 and clipped.sum() < inside.sum()
    assert res.areas[-1][0.5][1] < km2
    # without land the ellipse stands; with too few afloat the area of all members, unclipped
    assert with_areas(replace(res), sea=False).areas[-1][0.9][1] == pytest.approx(whole_km2)
    few = replace(res, status=np.where(np.arange(lat.shape[1]) >= 2, STRANDED, 0)[None].repeat(2, 0).astype(np.uint8))
    with_areas(few, sea=True)
    assert few.area_basis[-1] == f"all {lat.shape[1]} members (only 2 afloat: the coast to search)"
    assert few.areas[-1][0.9][1] == pytest.approx(containment(lat[-1], lon[-1], 0.9)[1])
    paths = res.write(tmp_path / "out")
    gj = json.loads(paths["geojson"].read_text())
    area = [f for f in gj["features"] if f["properties"]["kind"] == "search_area" and f["properties"]["containment"] == 0.9]
    assert area[0]["geometry"]["type"] == "MultiPolygon" and "sea only" in area[0]["properties"]["members"]
    assert paths["kml"].read_text().count("90 % area") >= 2                    # one placemark per piece at sea
    with xr.open_dataset(paths["nc"]) as ds:
        assert "its sea only" in ds.area_90_km2.attrs["long_name"] and ds.area_90_km2.values[-1] == pytest.approx(km2)
        assert "sea only" in ds.attrs["search_area_members"]
    assert "search areas at the end: of" in res.summary()
