"""Drifter datasets: the documented CF trajectory format (files written here from scratch, not by
the simulator) through ingest -> windows -> a model -> evaluate; bad files; gaps; causality;
the Liu-Weisberg score; the simulator's leeway balance."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from leeway.data.catalogue import CatalogueObject, load_catalogue
from leeway.data.drifters.ingest import ingest_directory
from leeway.data.drifters.simulate import leeway_velocity
from leeway.data.readers.drifter_tracks import read_tracks
from leeway.data.windows import TEST, TRAIN, protocol_spec, windows_from_observations
from leeway.errors import LogError, ParamsError
from leeway.evaluation.bootstrap import Bootstrap
from leeway.evaluation.separation import liu_weisberg, path_length_km, separation_km
from leeway.geo import LocalFrame

LTO = protocol_spec("forecast", "leave_type_out", 3600, 6, 12)      # a drifter set's windows

ROOT = Path(__file__).resolve().parents[1]
REPO_DATA = ROOT / "data"
H = 3600.0
T0 = 1.7e9 - (1.7e9 % H)          # on the hour, 2023-11-14


def types():
    mk = lambda i, wf: CatalogueObject(id=f"type_{i}", name=f"Type {i}", kind="inflatable", mass_kg=10.0 * (i + 1),
                                  description=f"A test object number {i} that floats and drifts.",
                                  air_area_m2=1.0 + i, water_area_fraction=wf, opendrift_category="PIW-1",
                                  cd=1.0, cl=0.1 * i)
    return [mk(0, 0.5), mk(1, 1.0), mk(2, 3.0)]


def track_arrays(n, seed, windage, gap=None, jitter=60.0, t_start=T0):
    """Hourly fixes of an object moving with current + windage x wind (east/north about 50N 20W)."""
    rng = np.random.default_rng(seed)
    t = t_start + np.arange(n) * H + rng.uniform(-jitter, jitter, n)
    t[0] = t_start
    wind = np.stack([6 + 2 * np.sin(t / 40000.0), 3 + np.cos(t / 30000.0)], 1)
    cur = np.stack([0.1 * np.cos(2 * np.pi * t / (12.42 * H)), 0.05 + 0.0 * t], 1)
    v = cur + windage * wind
    pos = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None], 0)])
    lat, lon, _ = LocalFrame(50.0, -20.0).to_geodetic(pos[:, 0], pos[:, 1])
    keep = np.ones(n, bool)
    if gap is not None:
        keep[gap[0]:gap[1]] = False
    return t[keep], lat[keep], lon[keep], wind[keep], cur[keep]


def write_track(path, t, lat, lon, wind, cur, otype="type_0", wind_units="m s-1", wind_scale=1.0, height=None,
                drop=()):
    v = {"lat": ("time", lat, {"standard_name": "latitude", "units": "degrees_north"}),
         "lon": ("time", lon, {"standard_name": "longitude", "units": "degrees_east"}),
         "u10": ("time", wind[:, 0] * wind_scale, {"standard_name": "eastward_wind", "units": wind_units}),
         "v10": ("time", wind[:, 1] * wind_scale, {"standard_name": "northward_wind", "units": wind_units}),
         "uo": ("time", cur[:, 0], {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
         "vo": ("time", cur[:, 1], {"standard_name": "northward_sea_water_velocity", "units": "m s-1"})}
    if height is not None:
        v["u10"][2]["height"] = v["v10"][2]["height"] = height
    for k in drop:
        v.pop(k)
    attrs = {"featureType": "trajectory", "Conventions": "CF-1.11"}
    if otype:
        attrs["object_type"] = otype
    ds = xr.Dataset(v, coords={"time": ("time", t, {"units": "seconds since 1970-01-01T00:00:00Z",
                                                      "standard_name": "time"})}, attrs=attrs)
    ds.to_netcdf(path, engine="netcdf4")
    return path


def write_dsg(path, tracks, otypes):
    """Several tracks in one CF DSG contiguous ragged array file."""
    cat = lambda k: np.concatenate([tr[k] for tr in tracks])
    ds = xr.Dataset({
        "lat": ("obs", cat(1), {"standard_name": "latitude", "units": "degrees_north"}),
        "lon": ("obs", cat(2), {"standard_name": "longitude", "units": "degrees_east"}),
        "u10": ("obs", cat(3)[:, 0], {"standard_name": "eastward_wind", "units": "m s-1"}),
        "v10": ("obs", cat(3)[:, 1], {"standard_name": "northward_wind", "units": "m s-1"}),
        "uo": ("obs", cat(4)[:, 0], {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
        "vo": ("obs", cat(4)[:, 1], {"standard_name": "northward_sea_water_velocity", "units": "m s-1"}),
        "rowSize": ("trajectory", np.array([len(tr[0]) for tr in tracks]), {"sample_dimension": "obs"}),
        "object_type": ("trajectory", np.array(otypes, dtype=object)),
        "traj": ("trajectory", np.array([f"dsg_{i}" for i in range(len(tracks))], dtype=object),
                 {"cf_role": "trajectory_id"})},
        coords={"time": ("obs", cat(0), {"units": "seconds since 1970-01-01T00:00:00Z"})},
        attrs={"featureType": "trajectory"})
    ds.to_netcdf(path, engine="netcdf4")
    return path


@pytest.fixture
def directory(tmp_path):
    d = tmp_path / "tracks"
    d.mkdir()
    windage = {0: 0.04, 1: 0.025, 2: 0.012}
    for j in range(3):
        for k in range(2):
            tr = track_arrays(70, 10 * j + k, windage[j], gap=(40, 41) if k == 0 else None)
            if j == 1 and k == 1:     # knots at 4 m: the reader converts to m/s at 10 m
                from leeway.wind import power_law
                write_track(d / f"t{j}{k}.nc", *tr[:3], power_law(tr[3], 10.0, 4.0, 0.11), tr[4], f"type_{j}",
                            "knots", 1 / 0.514444, "4 m")
            else:
                write_track(d / f"t{j}{k}.nc", *tr, f"type_{j}")
    write_dsg(d / "many.nc", [track_arrays(60, 99, 0.04, t_start=T0 + 5 * H), track_arrays(60, 98, 0.012)],
              ["type_0", "type_2"])
    return d


def ingest(d, **kw):
    args = dict(dt=H, tol=600.0, min_samples=30, max_speed=5.0, beta=0.11, max_gap=2 * H)
    args.update(kw)
    return ingest_directory(d, [t.id for t in types()], **args)


def test_a_directory_of_cf_files_runs_through_ingest_windows_a_model_and_evaluate(directory):
    from leeway.models.baselines import baseline_folds
    from leeway.models.drift.data import load_fold_data
    from leeway.models.drift.train import TrainConfig, train_folds

    obs = ingest(directory)
    assert obs.attrs["featureType"] == "trajectory" and obs.sizes["trajectory"] == 8
    assert int(obs.rowSize.sum()) == obs.sizes["obs"]
    assert (obs.real_fix.values == 0).sum() == 3            # the one-fix gaps, filled and flagged (max_gap on the grid)
    # the knots-at-4-m track reads back as the m/s-at-10-m wind of the others
    t1 = read_tracks(directory / "t11.nc")[0]
    ref = track_arrays(70, 11, 0.025)
    assert np.allclose(t1.wind, ref[3], rtol=1e-6)
    emb = np.random.default_rng(0).normal(size=(3, 384)).astype(np.float32)
    coef = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2]])
    ds = windows_from_observations(obs, types(), coef, emb, LTO)
    assert ds.sizes["fold"] == 3 and ds.lead.values[-1] == 12 * H
    # a filled fix is never an origin, and a target at one is flagged (not scored along tracks)
    filled = ds.target_observed.values == 0
    assert 0 < filled.sum() <= 3 * 12                        # each of the three filled fixes, at most once per lead
    for k in range(3):       # leave one type out: the held-out type only in the test, all others in training
        held = ds.window_object.values == k
        assert (ds.role.values[k][held] == TEST).all() and (ds.role.values[k][~held] == TRAIN).all()
    data = load_fold_data(ds, 0.1)
    res = train_folds("rnn", data, TrainConfig(batch_size=16, max_epochs=2, patience=5, steps_per_epoch=3))
    preds = res.predict(data)
    idx, base, _ = baseline_folds("leeway_fit", ds)
    w = np.concatenate(data.test_idx)
    seg = ds.window_segment.values[w]
    lat0, lon0 = ds.segment_origin_lat.values, ds.segment_origin_lon.values
    truth = ds.y_out.values[w] + ds.origin.values[w][:, None]
    for p in (np.concatenate(preds, axis=1)[0], np.concatenate(base, axis=1)[0]):
        sep = separation_km(p, truth, seg, lat0, lon0)
        skill = liu_weisberg(sep, path_length_km(ds.origin.values[w], truth, seg, lat0, lon0))
        assert sep.shape == (len(w), 12) and np.isfinite(sep).all() and ((0 <= skill) & (skill <= 1)).all()
    # the leeway model fitted on the other types (other windages) still beats staying at the last fix
    sep_fit = separation_km(np.concatenate(base, axis=1)[0], truth, seg, lat0, lon0)
    stay = separation_km(np.broadcast_to(ds.origin.values[w][:, None], truth.shape), truth, seg, lat0, lon0)
    assert sep_fit[:, -1].mean() < 0.7 * stay[:, -1].mean()


def test_a_type_with_no_tracks_makes_no_fold_and_one_type_left_is_refused_by_key(directory, caplog):
    """Folds from what is there: a fourth catalogue type no file holds is logged and makes no fold
    (its coefficients, law and embedding leave with it); windows of one type only under
    leave_type_out are refused naming datasets.<name>.folds.rule."""
    import logging

    from leeway.errors import ParamsError

    obs = ingest(directory)
    cat = types() + [types()[0].model_copy(update={"id": "type_3", "name": "Type 3"})]
    emb = np.random.default_rng(0).normal(size=(4, 384)).astype(np.float32)
    coef = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2], [1.3, 0.3]])
    laws = np.arange(16.0).reshape(4, 4)
    with caplog.at_level(logging.INFO, logger="leeway"):
        ds = windows_from_observations(obs, cat, coef, emb, LTO, name="datasets.extra.windows", category_laws=laws)
    assert "1 of 4 catalogue object types hold no window (type_3): they make no fold" in caplog.text
    assert list(ds.fold.values) == list(ds.object.values) == ["type_0", "type_1", "type_2"]
    assert ds.sizes["object"] == ds.embedding.shape[0] == ds.force_factor.shape[0] == 3
    np.testing.assert_array_equal(ds.category_law.values, laws[:3])
    np.testing.assert_array_equal(ds.type_cd.values, coef[:3, 0])
    ref = windows_from_observations(obs, types(), coef[:3], emb[:3], LTO, category_laws=laws[:3])
    for v in ("role", "x_enc", "y_out", "window_object", "x_mean", "y_std", "embedding", "force_factor"):
        np.testing.assert_array_equal(ds[v].values, ref[v].values, err_msg=v)
    solo = directory.parent / "solo"
    solo.mkdir()
    for f in ("t00.nc", "t01.nc"):
        shutil.copy(directory / f, solo / f)
    one = ingest(solo)
    with pytest.raises(ParamsError, match=r"datasets\.extra\.folds\.rule = leave_type_out needs windows of two or "
                                          r"more object types; at t_h = 3600 s only \['type_0'\]"):
        windows_from_observations(one, cat, coef, emb, LTO, name="datasets.extra.windows")


def test_leave_type_out_purges_other_types_drifting_in_the_same_water_at_the_same_time(directory, caplog):
    """Types released together (the fixture's tracks start at one place and time): under
    purge_km, a training window of another type is unused exactly when its origin lies within
    purge_km of a test window's origin and their spans overlap in time (brute force over every
    pair); with null, no purge; a distance that leaves a fold no training window is refused by key."""
    import logging

    from leeway.data.windows import UNUSED
    from leeway.errors import ParamsError
    from leeway.evaluation.separation import to_lonlat

    obs = ingest(directory)
    emb = np.zeros((3, 384), np.float32)
    coef = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2]])
    base = windows_from_observations(obs, types(), coef, emb, LTO)
    spec = protocol_spec("forecast", "leave_type_out", 3600, 6, 12, purge_km=5.0)
    with caplog.at_level(logging.INFO, logger="leeway"):
        ds = windows_from_observations(obs, types(), coef, emb, spec, name="datasets.extra.windows")
    lon, lat = to_lonlat(ds.origin.values.astype(float), ds.window_segment.values, ds.segment_origin_lat.values,
                         ds.segment_origin_lon.values)
    t0, span = ds.origin_time_s.values, (6 - 1 + 12) * 3600.0
    k_lat = np.deg2rad(lat)
    purged_total = 0
    for k in range(3):
        test = np.flatnonzero(base.role.values[k] == TEST)
        other = np.flatnonzero((base.role.values[k] == TRAIN) & (ds.window_object.values != k))
        d_km = 6371.0 * np.deg2rad(np.hypot(lat[other, None] - lat[None, test],
                                            np.cos(k_lat[other, None]) * (lon[other, None] - lon[None, test])))
        expect = ((d_km < 5.0) & (np.abs(t0[other, None] - t0[None, test]) < span)).any(axis=1)
        got = ds.role.values[k][other] == UNUSED
        assert (got == expect).mean() > 0.99 and 0 < got.sum() < len(other), (got.sum(), expect.sum())
        purged_total += int(got.sum())
        assert (ds.role.values[k][base.role.values[k] == TEST] == TEST).all()        # the test set is untouched
    assert f"{purged_total} training windows (summed over folds) of other types within 5 km" in caplog.text
    assert ds.attrs["purge_km"] == 5.0 and "within 5 km" in ds.attrs["folds"]
    with pytest.raises(ParamsError, match=r"datasets\.extra\.folds\.purge_km = 20000: fold 0 keeps no training"):
        windows_from_observations(obs, types(), coef, emb, protocol_spec("forecast", "leave_type_out", 3600, 6, 12,
                                                                          purge_km=20000.0), name="datasets.extra.windows")


def _near_pairs(ds, a, b, km):
    """Which windows ``b`` lie within ``km`` of a window ``a`` while their spans overlap in time (brute force)."""
    from leeway.evaluation.separation import to_lonlat

    lon, lat = to_lonlat(ds.origin.values.astype(float), ds.window_segment.values, ds.segment_origin_lat.values,
                         ds.segment_origin_lon.values)
    t0, span = ds.origin_time_s.values, (6 - 1 + 12) * 3600.0
    if not len(a) or not len(b):
        return np.zeros(len(b), bool)
    d_km = 6371.0 * np.deg2rad(np.hypot(lat[b, None] - lat[None, a],
                                        np.cos(np.deg2rad(lat[b, None])) * (lon[b, None] - lon[None, a])))
    return ((d_km < km) & (np.abs(t0[b, None] - t0[None, a]) < span)).any(axis=1)


def test_nested_leave_type_out_validates_on_a_type_the_fold_never_trains_on(directory, caplog):
    """validation = type: fold k's validation windows are type k + 1's, which the fold never trains
    on (nor do its statistics see them), the test set is unchanged, and the trainers stop early and
    choose on exactly those windows; with purge_km a validation window near a test window and a
    training window near either are unused (brute force); fewer than three types are refused by key."""
    import logging

    from leeway.data.windows import UNUSED, VALID, validation_types
    from leeway.models.drift.data import fold_splits

    obs = ingest(directory)
    emb = np.zeros((3, 384), np.float32)
    coef = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2]])
    base = windows_from_observations(obs, types(), coef, emb, LTO)
    nested = windows_from_observations(obs, types(), coef, emb, protocol_spec("forecast", "leave_type_out", 3600, 6,
                                                                              12, validation="type"))
    obj, x = nested.window_object.values, nested.x_enc.values
    for k, (tr, va) in enumerate(fold_splits(nested, 0.3)):
        role = nested.role.values[k]
        assert np.array_equal(role == TEST, base.role.values[k] == TEST)
        assert set(obj[va]) == {(k + 1) % 3} and np.array_equal(va, np.flatnonzero(role == VALID))
        assert set(obj[tr]) == {(k + 2) % 3} and np.array_equal(tr, np.flatnonzero(role == TRAIN))
        np.testing.assert_allclose(nested.x_mean.values[k], x[tr].reshape(-1, x.shape[-1]).mean(0), rtol=1e-5,
                                   atol=1e-5)
    assert nested.attrs["validation"] == "type" and "validates on type k + 1" in nested.attrs["folds"]
    # the slice rule (the default) is what it was: validation from the training types' last windows
    tr, va = fold_splits(base, 0.3)[0]
    assert set(obj[va]) == {1, 2} and not set(tr) & set(va)

    spec = protocol_spec("forecast", "leave_type_out", 3600, 6, 12, purge_km=5.0, validation="type")
    with caplog.at_level(logging.INFO, logger="leeway"):
        ds = windows_from_observations(obs, types(), coef, emb, spec, name="datasets.extra.windows")
    assert "validation windows (summed over folds) within 5 km of a test window" in caplog.text
    for k in range(3):
        role, before = ds.role.values[k], nested.role.values[k]
        test, valid, train = (np.flatnonzero(role == c) for c in (TEST, VALID, TRAIN))
        dropped_valid = np.flatnonzero((before == VALID) & (role == UNUSED))
        assert len(dropped_valid) and _near_pairs(ds, test, dropped_valid, 5.0).mean() > 0.99
        assert _near_pairs(ds, test, valid, 5.0).mean() < 0.01
        assert _near_pairs(ds, np.concatenate([test, valid]), train, 5.0).mean() < 0.01
    with pytest.raises(ParamsError, match=r"datasets\.extra\.folds\.validation = type needs windows of three or more "
                                          r"object types"):
        validation_types(base.role.values[:2], obj, ["type_0", "type_1"], "datasets.extra.windows")


def test_joint_releases_share_the_water_and_the_purge_removes_them_from_the_other_types_folds(tmp_path):
    """ocean.released_together: track k < it of every type starts within 1 km of the others in the
    same true and modelled forcing; the rest each in their own water.  Written as files and
    windowed under leave_type_out with a 50-km purge, the co-released tracks' windows leave the
    other types' folds (the purge changes those folds) and the independent tracks' do not."""
    from leeway.data.drifters.simulate import RELEASE_RADIUS_M, epoch_seconds, simulate_track, track_file, track_streams
    from leeway.data.windows import UNUSED
    from leeway.params import Ocean

    oc = Ocean(tracks_per_type=2, released_together=1, duration_h=48.0, outage_probability=0.0)
    cat, epoch = types(), epoch_seconds(oc.start_utc)
    out = {}
    for j, t in enumerate(cat):
        for k in range(2):
            rng, water = track_streams(7, j, k, oc.released_together)
            out[j, k] = simulate_track(rng, t, (1.0, 1.0, 0.1 * j, 0.5), oc, epoch, water)
            track_file(out[j, k][1], t.id, f"{t.id}_{k}").to_netcdf(tmp_path / f"{t.id}_{k}.nc")
    frame = LocalFrame(out[0, 0][0]["lat0"], out[0, 0][0]["lon0"])
    for j in (1, 2):
        np.testing.assert_array_equal(out[j, 0][0]["wind"], out[0, 0][0]["wind"])        # one water
        np.testing.assert_array_equal(out[j, 0][0]["current"], out[0, 0][0]["current"])
        e, n, _ = frame.to_enu(out[j, 0][0]["lat0"], out[j, 0][0]["lon0"])
        assert np.hypot(e, n) < 2 * RELEASE_RADIUS_M
        assert not np.array_equal(out[j, 0][0]["leeway"], out[0, 0][0]["leeway"])         # its own leeway
        assert not np.allclose(out[j, 1][0]["wind"], out[0, 1][0]["wind"])                 # independent water
    obs = ingest(tmp_path, min_samples=20)
    emb, coef = np.zeros((3, 384), np.float32), np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2]])
    spec = protocol_spec("forecast", "leave_type_out", 3600, 6, 12, purge_km=50.0)
    ds = windows_from_observations(obs, cat, coef, emb, spec)
    track_of = np.array([str(x) for x in ds.segment_track.values])[ds.window_segment.values]
    joint = np.char.endswith(track_of.astype(str), "_0")
    for k in range(3):
        other = ds.window_object.values != k
        assert (ds.role.values[k][other & joint] == UNUSED).all()
        assert (ds.role.values[k][other & ~joint] == TRAIN).all()


def test_a_long_gap_splits_a_track_and_short_segments_are_dropped(tmp_path, caplog):
    write_track(tmp_path / "a.nc", *track_arrays(90, 1, 0.03, gap=(40, 45)))
    obs = ingest(tmp_path)
    assert list(obs.rowSize.values) == [40, 45] and list(obs.track_id.values) == ["a", "a"]
    # each segment has its own frame: east/north 0 at its first fix, lat/lon kept
    first = np.concatenate([[0], np.cumsum(obs.rowSize.values)[:-1]])
    assert np.allclose(obs.east_m.values[first], 0, atol=1e-6) and np.allclose(obs.north_m.values[first], 0, atol=1e-6)
    assert np.allclose(obs.lat.values[first], obs.origin_lat.values)
    caplog.set_level("INFO", logger="leeway.data.drifters")
    obs = ingest(tmp_path, min_samples=42)
    assert list(obs.rowSize.values) == [45] and "dropped" in caplog.text


def test_max_gap_is_measured_on_the_grid_so_jittered_fixes_around_one_missing_hour_are_filled(tmp_path):
    """One missing hourly fix between fixes jittered 5 min away from it (7,800 s apart in time,
    two grid steps apart on the grid) is filled under max_gap_s = 7,200; two missing hours are a
    longer gap, split, however close the jitter brings the fixes (6,600 s apart)."""
    t, lat, lon, wind, cur = track_arrays(70, 2, 0.03, gap=(40, 41), jitter=0.0)
    t[39] -= 300.0
    t[40] += 300.0                                       # the fix after the missing hour (index 41 before the gap)
    write_track(tmp_path / "a.nc", t, lat, lon, wind, cur)
    obs = ingest(tmp_path)
    assert list(obs.rowSize.values) == [70] and obs.real_fix.values[40] == 0 and obs.real_fix.values.sum() == 69
    t, lat, lon, wind, cur = track_arrays(70, 2, 0.03, gap=(40, 42), jitter=0.0)
    t[39] += 300.0
    t[40] -= 300.0
    write_track(tmp_path / "a.nc", t, lat, lon, wind, cur)
    assert list(ingest(tmp_path, min_samples=20).rowSize.values) == [40, 28]


def test_windows_see_nothing_after_the_origin(tmp_path):
    """Perturb every fix after t0 (+ the snap tolerance): every window with origin <= t0 keeps its inputs."""
    tr = list(track_arrays(80, 3, 0.03))
    write_track(tmp_path / "a.nc", *tr)
    other = tmp_path / "o"
    other.mkdir()
    write_track(other / "b.nc", *track_arrays(80, 4, 0.02), "type_1")
    shutil_copy = lambda src, dst: dst.write_bytes(src.read_bytes())
    t0 = T0 + 50 * H
    late = tr[0] > t0 + 600.0
    pert = [a.copy() for a in tr]
    pert[1][late] += 0.05
    pert[3][late] *= 3.0        # the forcing after t0 too: it enters only through the forcing modes
    d1, d2 = tmp_path / "d1", tmp_path / "d2"
    d1.mkdir(), d2.mkdir()
    write_track(d1 / "a.nc", *tr)
    write_track(d2 / "a.nc", *pert)
    for d in (d1, d2):
        shutil_copy(other / "b.nc", d / "b.nc")
    emb = np.zeros((3, 384), np.float32)
    coef = np.ones((3, 2))
    w1, w2 = (windows_from_observations(ingest(d), types(), coef, emb, LTO) for d in (d1, d2))
    sel = (w1.window_object.values == 0) & (w1.origin_time_s.values <= t0)
    assert sel.sum() > 10 and np.array_equal(w1.origin_time_s.values, w2.origin_time_s.values)
    for v in ("x_enc", "track_enc", "origin", "origin_velocity"):
        assert np.array_equal(w1[v].values[sel], w2[v].values[sel]), v
    assert np.array_equal(w1.forcing_lead.values[sel][:, 1], w2.forcing_lead.values[sel][:, 1])   # persistence
    assert not np.array_equal(w1.forcing_lead.values[sel][:, 0], w2.forcing_lead.values[sel][:, 0])  # hindcast


@pytest.mark.parametrize("problem, kwargs, message", [
    ("latlon", {"drop": ("lat",)}, "no latitude/longitude"),
    ("type", {"otype": ""}, "no object type"),
    ("units", {"wind_units": "furlongs per fortnight"}, "units 'furlongs per fortnight' unknown"),
    ("forcing", {"drop": ("uo",)}, "eastward_sea_water_velocity"),
])
def test_a_bad_file_gets_file_and_problem(tmp_path, problem, kwargs, message):
    write_track(tmp_path / f"bad_{problem}.nc", *track_arrays(40, 5, 0.03), **kwargs)
    with pytest.raises(LogError, match=rf"bad_{problem}.nc.*{message}"):
        ingest(tmp_path)


def test_times_not_increasing_and_latitude_out_of_range_name_the_sample(tmp_path):
    t, lat, lon, w, c = track_arrays(40, 6, 0.03)
    t[12] = t[11] - 1
    write_track(tmp_path / "t.nc", t, lat, lon, w, c)
    with pytest.raises(LogError, match=r"t.nc:12: .*times not increasing at sample 12"):
        ingest(tmp_path)
    (tmp_path / "t.nc").unlink()
    t, lat, lon, w, c = track_arrays(40, 6, 0.03)
    lat[7] = 91.0
    write_track(tmp_path / "l.nc", t, lat, lon, w, c)
    with pytest.raises(LogError, match=r"l.nc:7: .*latitude 91 outside \[-90, 90\]"):
        ingest(tmp_path)
    (tmp_path / "l.nc").write_text("not netcdf")
    with pytest.raises(LogError, match=r"l.nc: not a readable CF netCDF"):
        ingest(tmp_path)


def test_the_ingest_stage_writes_nothing_on_a_bad_file_and_leaves_inputs_alone(tmp_path):
    import yaml
    raw = tmp_path / "raw"
    raw.mkdir()
    write_track(raw / "good.nc", *track_arrays(40, 7, 0.03))
    write_track(raw / "bad.nc", *track_arrays(40, 8, 0.03), otype="no_such_type")
    before = {f.name: f.read_bytes() for f in raw.iterdir()}
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    p["datasets"]["ocean"]["source"]["raw_dir"] = str(raw)
    p["datasets"]["ocean"]["catalogue"] = str(ROOT / "data/ocean/catalogue.yaml")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(p))
    out = tmp_path / "obs.nc"
    env = {**__import__("os").environ, "DVC_STAGE": "ingest@ocean"}        # as dvc repro runs it
    r = subprocess.run([sys.executable, str(ROOT / "stages/ingest.py"), "--dataset", "ocean", "--out", str(out)], cwd=tmp_path,
                       capture_output=True, text=True, env=env)
    assert r.returncode == 1
    assert "bad.nc: track bad: object type 'no_such_type' not in the catalogue" in r.stderr
    assert "`dvc checkout ingest@ocean` restores them" in r.stderr            # the stage's own name
    assert not out.exists() and not list(tmp_path.glob("*.tmp*"))
    assert {f.name: f.read_bytes() for f in raw.iterdir()} == before


def test_the_shipped_catalogue_and_a_bad_one(tmp_path):
    ts = load_catalogue(ROOT / "data/ocean/catalogue.yaml")
    assert len(ts) >= 4 and {t.kind for t in ts} >= {"inflatable", "rigid", "person"}
    bad = tmp_path / "c.yaml"
    bad.write_text("objects:\n  - {id: a, name: A, kind: inflatable, description: a long description, mass_kg: 1,\n"
                   "     air_area_m2: 1, water_area_fraction: 1, opendrift_category: PIW-1}\n"
                   "  - {id: b, name: B, kind: rigid, description: another description, mass_kg: 1, cd: 1,\n"
                   "     air_area_m2: 1, water_area_fraction: 1, opendrift_category: PIW-1}\n")
    with pytest.raises(ParamsError, match=r"objects.0: .*needs cd and cl, or a silhouette_m"):
        load_catalogue(bad)


def test_liu_weisberg_skill():
    path = np.array([[1.0, 2.0, 3.0]])
    assert np.allclose(liu_weisberg(np.zeros((1, 3)), path), 1.0)
    # s = (0.5 + 1 + 1.5) / (1 + 2 + 3) = 0.5 at the last lead
    assert np.allclose(liu_weisberg(np.array([[0.5, 1.0, 1.5]]), path)[0, -1], 0.5)
    assert np.allclose(liu_weisberg(np.array([[5.0, 5.0, 5.0]]), path), 0.0)     # no skill, not negative
    # separation of 1 km due north at 50 N
    lat, lon, _ = LocalFrame(50.0, -20.0).to_geodetic(np.array([0.0]), np.array([1000.0]))
    s = separation_km(np.array([[[0.0, 1000.0]]]), np.zeros((1, 1, 2)), np.array([0]), np.array([50.0]),
                      np.array([-20.0]))
    assert abs(s[0, 0] - 1.0) < 1e-3
    boot = Bootstrap.over_tracks(np.array(["a", "a", "b"]), 50, 0.95, [0, 97])
    assert boot.counts.shape == (50, 2) and np.all(boot.counts.sum(1) == 2)      # two tracks drawn per replicate
    # tracks move together: a replicate's windows are whole tracks, so its mean is a mix of the track means
    point, reps = boot.mean(np.array([1.0, 1.0, 4.0]))
    assert point == 2.0 and set(np.round(reps, 9).tolist()) <= {1.0, 2.0, 4.0} and len(set(reps.tolist())) > 1


def test_the_simulators_leeway_balances_the_drag_and_lift():
    rng = np.random.default_rng(0)
    wind = rng.normal(0, 8, (50, 2))
    ka, kw = np.full(50, 0.8), np.full(50, 400.0)
    u = leeway_velocity(wind, ka, kw, np.zeros(50), np.zeros(50))
    # no lift: u along the wind, sqrt(ka) / (sqrt(ka) + sqrt(kw)) of it
    assert np.allclose(u, wind * np.sqrt(0.8) / (np.sqrt(0.8) + np.sqrt(400.0)), rtol=1e-8)
    # air lift (C_L / C_D = 0.3), none in the water: drag + lift balance, the leeway left of downwind
    u = leeway_velocity(wind, ka, kw, np.full(50, 0.3), np.zeros(50))
    R = np.array([[0, -1], [1, 0]])
    ra = wind - u
    fa = ka[:, None] * np.linalg.norm(ra, axis=1)[:, None] * (ra + 0.3 * ra @ R.T)
    fw = kw[:, None] * np.linalg.norm(u, axis=1)[:, None] * u
    assert np.allclose(fa, fw, rtol=1e-8, atol=1e-10)
    assert (wind[:, 0] * u[:, 1] - wind[:, 1] * u[:, 0] > 0).all()


def test_tracks_without_forcing_take_it_from_gridded_fields(tmp_path):
    """Forcing is optional in a track file: the CF fields in forcing/ are sampled at its fixes."""
    t, lat, lon, wind, cur = track_arrays(50, 9, 0.03)
    write_track(tmp_path / "a.nc", t, lat, lon, wind, cur, drop=("u10", "v10", "uo", "vo"))
    (tmp_path / "forcing").mkdir()
    tg = T0 - 2 * H + np.arange(60) * H
    la, lo = np.linspace(45, 55, 11), np.linspace(-25, -15, 11)
    # wind varying in time, latitude and longitude; current uniform in space (a point series)
    U = 5 + 0.1 * (tg[:, None, None] - T0) / H + 0.3 * la[None, :, None] + 0.2 * lo[None, None, :]
    V = np.broadcast_to(2.0 - 0.1 * la[None, :, None], U.shape)
    xr.Dataset({"u10": (("time", "lat", "lon"), U, {"standard_name": "eastward_wind", "units": "m s-1"}),
                "v10": (("time", "lat", "lon"), V, {"standard_name": "northward_wind", "units": "m s-1"})},
               coords={"time": ("time", tg, {"units": "seconds since 1970-01-01"}),
                       "lat": ("lat", la, {"standard_name": "latitude", "units": "degrees_north"}),
                       "lon": ("lon", lo, {"standard_name": "longitude", "units": "degrees_east"})}
               ).to_netcdf(tmp_path / "forcing" / "wind.nc")
    xr.Dataset({"uo": ("time", 0.1 + 0 * tg, {"standard_name": "eastward_sea_water_velocity", "units": "cm s-1"}),
                "vo": ("time", -0.2 + 0 * tg, {"standard_name": "northward_sea_water_velocity", "units": "m s-1"})},
               coords={"time": ("time", tg, {"units": "seconds since 1970-01-01"})}).to_netcdf(tmp_path / "forcing" / "cur.nc")
    obs = ingest(tmp_path)
    from leeway.data.windows import obs_seconds
    tt = obs_seconds(obs)
    k = [int(np.argmin(np.abs(t - g))) for g in tt]        # each grid time's own fix: the field at the fix
    expect_u = 5 + 0.1 * (t[k] - T0) / H + 0.3 * lat[k] + 0.2 * lon[k]     # linear: interpolation is exact
    assert np.allclose(obs.wind_east_mps.values, expect_u, atol=1e-6)
    assert np.allclose(obs.wind_north_mps.values, 2.0 - 0.1 * lat[k], atol=1e-6)
    assert np.allclose(obs.current_east_mps.values, 0.001) and np.allclose(obs.current_north_mps.values, -0.2)
    # a track outside every field: file, track and what is missing
    t2, lat2, lon2, w2, c2 = track_arrays(50, 9, 0.03, t_start=T0 + 400 * H)
    write_track(tmp_path / "b.nc", t2, lat2, lon2, w2, c2, drop=("u10", "v10"))
    with pytest.raises(LogError, match=r"b.nc: track b: no wind in the file and no gridded wind field"):
        ingest(tmp_path)


@pytest.fixture
def lake_observations(lake, short_params, objects):
    from leeway.data.lake.ingest import ingest as lake_ingest
    p = short_params
    return lake_ingest(lake[0], objects, p.site, p.instruments, p.ingest)


def test_the_lake_ingest_writes_the_observations_contract_and_one_builder_serves_it(lake_observations):
    """The lake's observations are the contract (CF trajectories, one per object, ``rowSize``), and
    its windows through the one builder are the lake's Table I windows of the dense features."""
    from leeway.data.catalogue import load_catalogue
    from leeway.data.features import build_features
    from leeway.data.windows import obs_seconds, protocol_spec, segment_rows, windows_from_features

    obs = lake_observations
    objects = load_catalogue(ROOT / "data/objects.yaml")
    assert obs.attrs["featureType"] == "trajectory" and obs.rowSize.attrs["sample_dimension"] == "obs"
    assert [str(x) for x in obs.object_type.values] == [o.id for o in objects]
    assert int(obs.rowSize.sum()) == obs.sizes["obs"] and obs.trajectory_id.attrs["cf_role"] == "trajectory_id"
    coef = np.tile([[1.1, 0.05]], (len(objects), 1))
    emb = np.zeros((len(objects), 384), np.float32)
    obs = obs.assign(real_fix=("obs", np.ones(obs.sizes["obs"], np.int8)))     # the dense path has no held fixes
    w_new = windows_from_observations(obs, objects, coef, emb, protocol_spec("forecast", "own_history", 3, 10, 10),
                                      velocity_window_s=30.0)
    rows = segment_rows(obs)
    t = obs_seconds(obs)[rows[0]]
    col = lambda v: np.stack([obs[v].values[r] for r in rows], axis=1)
    dense = xr.Dataset({"wind_east_mps": ("time", obs.wind_east_mps.values[rows[0]]),
                        "wind_north_mps": ("time", obs.wind_north_mps.values[rows[0]]),
                        "current_east_mps": ("time", obs.current_east_mps.values[rows[0]]),
                        "current_north_mps": ("time", obs.current_north_mps.values[rows[0]]),
                        "drift_east_m": (("time", "object"), col("east_m")),
                        "drift_north_m": (("time", "object"), col("north_m"))},
                       coords={"time": t - t[0], "object": [o.id for o in objects]})
    c = xr.Dataset({k: ("object", np.full(len(objects), v)) for k, v in
                    (("cd_air", 1.1), ("cl_air", 0.05), ("cd_water", 1.1), ("cl_water", 0.05))},
                   coords={"object": [o.id for o in objects]})
    feats = build_features(dense, c, objects, 30.0)
    e = xr.Dataset({"embedding": (("object", "embedding_dim"), emb)}, coords={"object": [o.id for o in objects]})
    w_old = windows_from_features(feats, e, 3, 10, 10, "forecast")
    assert w_new.sizes["window"] == w_old.sizes["window"] > 0
    for v in ("x_enc", "x_enc_aug", "y_out", "forcing_integral", "origin_velocity", "role", "x_mean", "y_std"):
        assert np.allclose(w_new[v].values, w_old[v].values, rtol=1e-5, atol=1e-6), v
    assert np.array_equal(w_new.origin_time_s.values - w_new.elapsed_origin_s.values, np.full(w_new.sizes["window"], t[0]))


def _dvc_workspace(work: Path, params: dict) -> None:
    """A DVC project in ``work`` as a user's clone holds it: dvc.yaml, the stages, the package, the
    profiles, the shipped catalogues and ``params``."""
    import yaml
    work.mkdir(exist_ok=True)
    for name in ("dvc.yaml", "pyproject.toml"):
        shutil.copy(ROOT / name, work / name)
    for name in ("stages", "leeway", "profiles"):
        shutil.copytree(ROOT / name, work / name, ignore=shutil.ignore_patterns("__pycache__"))
    for f in ("objects.yaml", "ocean/catalogue.yaml"):
        (work / "data" / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO_DATA / f, work / "data" / f)
    (work / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    r = subprocess.run([str(Path(sys.executable).parent / "dvc"), "init", "--no-scm", "-q"], cwd=work, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def _dvc_repro(work: Path, target: str) -> list[str]:
    """``dvc repro target`` in ``work``; the stages it ran, in order."""
    import os
    import re
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}"}
    r = subprocess.run([str(Path(sys.executable).parent / "dvc"), "repro", target], cwd=work, capture_output=True,
                       text=True, timeout=900, env=env)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    return re.findall(r"Running stage '([^']+)'", r.stdout)


def test_a_third_dataset_is_a_params_entry_and_runs_to_its_headline_without_cfd(directory, tmp_path):
    """As docs/data.md's recipe says: a user's CF trajectory files under data/raw/extra, a catalogue
    that gives every type's cd and cl (and one type that no file holds: no fold), and one params
    entry, `datasets.extra`; then `dvc repro evaluate@extra` runs the dataset's own stages, ingest to
    headline, and no CFD or CNN stage, every artifact in the dataset's own place. Then OpenDrift
    switched off: only the baselines and evaluate re-run, its folder goes, the tables say it is off."""
    import csv

    import yaml
    work = tmp_path / "work"
    cat = {"objects": [t.model_dump(exclude_none=True) for t in types()]}
    cat["objects"].append({**cat["objects"][0], "id": "type_3", "name": "Type 3"})    # no file holds it
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    d = p["datasets"]["extra"] = yaml.safe_load(yaml.safe_dump(p["datasets"]["ocean"]))
    d["source"]["raw_dir"] = "data/raw/extra"
    d["catalogue"] = d["coefficients_from"] = "data/extra/catalogue.yaml"     # cd and cl given: no CNN
    d["windows"]["decoder_length"] = 12
    d["folds"]["text_ablation"] = False
    d["scoring"]["bootstrap_samples"] = 50
    d["baselines"]["opendrift_members"] = 2
    d["folds"]["purge_km"] = None        # the fixture's types start side by side: a 50-km purge leaves no training
    p["train"]["common"]["models"] = ["curve_fit"]
    _dvc_workspace(work, p)
    shutil.copytree(directory, work / "data" / "raw" / "extra")
    (work / "data" / "extra").mkdir(parents=True)
    (work / "data" / "extra" / "catalogue.yaml").write_text(yaml.safe_dump(cat))

    ran = _dvc_repro(work, "evaluate@extra")
    assert sorted(ran) == ["baselines@extra", "check_params", "evaluate@extra", "ingest@extra",
                           "train@extra-curve_fit", "windows@extra"], ran
    assert not (work / "data" / "cfd").exists() and not (work / "data" / "coefficients").exists()
    w = xr.open_dataset(work / "data" / "extra" / "windows" / "forecast_th3600.nc")
    assert w.sizes["fold"] == 3                               # the type without a track makes no fold
    assert w.attrs["coefficient_source"].count("given") == 4
    w.close()
    rows = list(csv.DictReader((work / "reports" / "extra" / "lead_time.csv").open()))
    names = {r["forecaster"] for r in rows}
    assert names == {"curve_fit", "persistence_naive", "persistence_ls", "leeway_fit", "recent_error", "wind_fraction",
                     "ridge_correction", "recent_harmonic", "opendrift_leeway"}
    assert len(rows) == len(names) * 2 * 12                  # every forecaster, forcing mode and lead
    for r in rows:
        assert float(r["sep_lo_km"]) <= float(r["sep_km"]) <= float(r["sep_hi_km"])
        assert 0 <= float(r["skill"]) <= 1
    for mode in ("hindcast", "persistence"):     # the DVC plot data: a column per forecaster, the same numbers
        wide = list(csv.DictReader((work / "reports" / "extra" / "lead_time" / f"{mode}_th3600.csv").open()))
        assert len(wide) == 12 and set(wide[0]) == names | {"lead_h"}
        for r in rows:
            if r["mode"] == mode:
                assert wide[int(r["lead_h"]) - 1][r["forecaster"]] == r["sep_km"]
    head = (work / "reports" / "extra" / "headline.md").read_text()
    assert "No neural model" in head and "Sanity check" in head      # the curve fit is physics: a baseline
    figs = work / "reports" / "figures" / "extra"
    assert (figs / "evaluation" / "lead_time_th3600.png").stat().st_size > 10_000
    assert (figs / "model_inputs.png").is_file() and (figs / "observations.png").is_file()
    metrics = yaml.safe_load((work / "reports" / "metrics" / "extra.json").read_text())
    best = min((r for r in rows if r["kind"] == "baseline" and r["mode"] == "hindcast" and r["lead_h"] == "12"),
               key=lambda r: float(r["sep_km"]))        # no network: the metrics are the best baseline's
    assert metrics["hindcast"]["th1h"]["baseline_sep_km_12h"] == pytest.approx(float(best["sep_km"]), abs=1e-4)

    d["baselines"]["opendrift"] = False
    (work / "params.yaml").write_text(yaml.safe_dump(p, sort_keys=False))
    assert sorted(_dvc_repro(work, "evaluate@extra")) == ["baselines@extra", "check_params", "evaluate@extra"]
    rows = list(csv.DictReader((work / "reports" / "extra" / "lead_time.csv").open()))
    assert {r["forecaster"] for r in rows} == names - {"opendrift_leeway"}
    assert not (work / "data" / "extra" / "baselines" / "opendrift_leeway").exists()
    assert "OpenDrift's Leeway is off for this dataset (`datasets.extra.baselines.opendrift: false`)" in \
        (work / "reports" / "extra" / "headline.md").read_text()


def test_hourly_tracks_off_the_hour_are_refused_on_the_utc_grid_and_ingested_whole_on_their_own(tmp_path, caplog):
    """Fixes at 32 min past the hour: the UTC grid (snap 10 min) would drop every one -- a refusal
    that says what to set; grid_phase track keeps them all, and the summary counts them."""
    import logging

    d = tmp_path / "off"
    d.mkdir()
    for k in range(3):
        write_track(d / f"t{k}.nc", *track_arrays(50, k, 0.03, jitter=0.0, t_start=T0 + 32 * 60), f"type_{k}")
    with pytest.raises(LogError, match=r"drop 150 of 150 fixes .*most off the grid.*set datasets.extra.source.grid_phase: track"):
        ingest(d, grid_phase="utc", max_dropped_fraction=0.25, dataset="extra")      # the dataset's own name
    with caplog.at_level(logging.INFO, logger="leeway.data.drifters"):
        obs = ingest(d, grid_phase="track", max_dropped_fraction=0.25)
    assert obs.attrs["fixes_kept"] == obs.attrs["fixes_read"] == 150 and obs.attrs["tracks_kept"] == 3
    assert obs.sizes["obs"] == 150 and np.all(np.abs(obs.fix_offset_s.values) < 1e-6)
    assert any("3 of 3 tracks kept" in r.getMessage() and "150 of 150 fixes kept, 0 dropped" in r.getMessage()
               for r in caplog.records)
    # with the loss allowed, every dropped track is logged with its count and the fix
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="leeway.data.drifters"), pytest.raises(LogError, match="no track holds"):
        ingest(d, grid_phase="utc", max_dropped_fraction=1.0)
    lost = [r.getMessage() for r in caplog.records if ".nc: track " in r.getMessage()]
    assert sum("0 of 50 fixes kept, 50 dropped" in m and "32 min after the grid times" in m
               and "the whole track dropped" in m for m in lost) == 3


def test_a_drop_past_the_limit_fails_and_below_it_is_counted(tmp_path, caplog):
    import logging

    d = tmp_path / "mix"
    d.mkdir()
    write_track(d / "long.nc", *track_arrays(80, 1, 0.03), "type_0")
    write_track(d / "short.nc", *track_arrays(20, 2, 0.03), "type_1")      # under min_samples: dropped
    with caplog.at_level(logging.INFO, logger="leeway.data.drifters"):
        obs = ingest(d, max_dropped_fraction=0.25)
    assert obs.attrs["fixes_dropped_short_segments"] == 20 and obs.attrs["tracks_kept"] == 1
    assert any("short.nc: track short: 0 of 20 fixes kept, 20 dropped (20 in segments too short)" in r.getMessage()
               for r in caplog.records)
    with pytest.raises(LogError, match=r"drop 20 of 100 fixes \(20%.*in too-short segments"):
        ingest(d, max_dropped_fraction=0.1)


@pytest.mark.parametrize("problem, message", [
    ("wind-900-mps", "wind of 900 m/s at sample 0; expected at most 75 m/s"),
    ("scalar-object-type", "object_type has 1 value(s) for 2 trajectories"),
    ("shared-trajectory-id", "two tracks share the trajectory_id 'same' (in a.nc and b.nc)"),
    ("shared-id-in-one-file", "2 trajectories share the traj 'same'; expected one id per trajectory"),
])
def test_implausible_and_inconsistent_drifter_files_are_named(problem, message, tmp_path):
    d = tmp_path / "bad"
    d.mkdir()
    tr = track_arrays(40, 3, 0.03)
    if problem == "wind-900-mps":
        wind = tr[3].copy()
        wind[0] = [900.0, 0.0]
        write_track(d / "w.nc", *tr[:3], wind, tr[4], "type_0")
    elif problem == "scalar-object-type":
        write_dsg(d / "s.nc", [tr, track_arrays(40, 4, 0.03)], ["type_0", "type_1"])
        with xr.open_dataset(d / "s.nc") as ds:
            ds = ds.load()
        ds["object_type"] = ((), "type_0")
        (d / "s.nc").unlink()
        ds.to_netcdf(d / "s.nc")
    elif problem == "shared-id-in-one-file":
        write_dsg(d / "s.nc", [tr, track_arrays(40, 4, 0.03)], ["type_0", "type_1"])
        with xr.open_dataset(d / "s.nc") as ds:
            ds = ds.load()
        idv = next(v for v in ds.variables if ds[v].attrs.get("cf_role") == "trajectory_id")
        ds[idv] = (ds[idv].dims, np.array(["same", "same"], object), ds[idv].attrs)
        (d / "s.nc").unlink()
        ds.to_netcdf(d / "s.nc")
    else:
        for name in ("a", "b"):
            write_track(d / f"{name}.nc", *track_arrays(40, ord(name), 0.03), "type_0")
            with xr.open_dataset(d / f"{name}.nc") as ds:
                ds = ds.load()
            ds.attrs["trajectory_id"] = "same"
            (d / f"{name}.nc").unlink()
            ds.to_netcdf(d / f"{name}.nc")
    with pytest.raises(LogError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ingest(d, min_samples=10)


def test_a_catalogue_category_opendrift_does_not_know_is_refused_at_load(tmp_path):
    text = (REPO_DATA / "ocean" / "catalogue.yaml").read_text().replace("LIFE-RAFT-NB-2", "LIFE-RAFT-NB-9", 1)
    (tmp_path / "c.yaml").write_text(text)
    with pytest.raises(ParamsError, match="'LIFE-RAFT-NB-9' is not an OpenDrift Leeway category"):
        load_catalogue(tmp_path / "c.yaml")


def _stage_params(tmp_path, raw, **windows):
    """params.yaml in ``tmp_path`` with the ocean dataset pointed at ``raw`` (and ``windows`` overrides)."""
    import yaml
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    d = p["datasets"]["ocean"]
    d["source"]["raw_dir"] = str(raw)
    d["catalogue"] = str(ROOT / "data/ocean/catalogue.yaml")
    d["windows"].update(windows)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(p))


@pytest.mark.parametrize("out", ["/sys/leeway-test/obs.nc", "/proc/leeway-test.nc"])
def test_a_stage_that_cannot_write_its_output_says_so_in_one_line(out, tmp_path):
    """An unwritable place for the output (as a read-only or missing mount is): one line naming it, no
    traceback, and no word of DVC when the stage runs by hand."""
    raw = tmp_path / "raw"
    raw.mkdir()
    for k in range(3):
        write_track(raw / f"t{k}.nc", *track_arrays(40, k, 0.03), "life_raft_nb")
    _stage_params(tmp_path, raw, decoder_length=12)
    env = {k: v for k, v in __import__("os").environ.items() if k != "DVC_STAGE"}
    r = subprocess.run([sys.executable, str(ROOT / "stages/ingest.py"), "--dataset", "ocean", "--out", out], cwd=tmp_path,
                       capture_output=True, text=True, env=env)
    err = [ln for ln in r.stderr.splitlines() if "leeway ingest:" in ln]
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert len(err) == 1 and "nothing of this run was kept" in err[0] and "DVC" not in r.stderr, r.stderr[-1000:]


def test_a_stage_that_runs_out_of_room_for_its_output_says_so_in_one_line(tmp_path):
    """No room for the output (a file-size limit stands in for a full disk: netCDF's HDF layer fails
    the same way): one line, no traceback, no output and no temporary left."""
    raw = tmp_path / "raw"
    raw.mkdir()
    for k in range(3):
        write_track(raw / f"t{k}.nc", *track_arrays(60, k, 0.03), "life_raft_nb")
    _stage_params(tmp_path, raw, decoder_length=12)
    before = {f.name: f.read_bytes() for f in raw.iterdir()}

    out = tmp_path / "obs.nc"
    # the limit is set in the child itself (no preexec_fn: this process runs JAX's threads)
    limited = ("import resource, runpy, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
               "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096)); sys.argv = sys.argv[1:]; "
               "runpy.run_path(sys.argv[0], run_name='__main__')")
    r = subprocess.run([sys.executable, "-c", limited, str(ROOT / "stages/ingest.py"), "--dataset", "ocean", "--out", str(out)],
                       cwd=tmp_path, capture_output=True, text=True)
    err = [ln for ln in r.stderr.splitlines() if "leeway ingest:" in ln]
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert len(err) == 1 and "writing a netCDF file failed" in err[0] and "nothing of this run was kept" in err[0]
    assert not out.exists() and not list(tmp_path.glob(".obs.nc.*"))
    assert {f.name: f.read_bytes() for f in raw.iterdir()} == before


def test_a_tracks_own_grid_is_set_by_its_first_fix_not_by_later_ones(tmp_path):
    """grid_phase track: fixes after an origin that drift in time (here, from :32 to :50 past the
    hour) leave the grid times, positions and forcing before it as they were."""
    t, lat, lon, wind, cur = track_arrays(60, 5, 0.03, jitter=0.0, t_start=T0 + 32 * 60)
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    write_track(a / "t.nc", t, lat, lon, wind, cur, "type_0")
    later = t.copy()
    later[40:] += 18 * 60                                     # every fix after the 40th, 18 min later
    write_track(b / "t.nc", later, lat, lon, wind, cur, "type_0")
    ka = ingest(a, grid_phase="track", min_samples=10)
    kb = ingest(b, grid_phase="track", min_samples=10)
    n = 35                                                    # samples before the change, away from it
    for v in ("time", "lat", "lon", "east_m", "north_m", "wind_east_mps", "current_east_mps"):
        np.testing.assert_array_equal(ka[v].values[:n], kb[v].values[:n])


def test_forcing_missing_at_a_fix_holds_the_last_value_never_a_later_one(tmp_path, caplog):
    """A gap in a file's forcing is filled by the value known by then (not interpolated towards the
    next fix: that would read the forcing after t0); a gap at the first fix, with nothing to hold,
    is refused."""
    import logging

    t, lat, lon, wind, cur = track_arrays(30, 3, 0.03, jitter=0.0)
    wind_gap = wind.copy()
    wind_gap[10:13] = np.nan
    write_track(tmp_path / "g.nc", t, lat, lon, wind_gap, cur, "life_raft_nb")
    with caplog.at_level(logging.INFO, logger="leeway.data.drifters"):
        tr = read_tracks(tmp_path / "g.nc")[0]
    np.testing.assert_array_equal(tr.wind[10:13], np.repeat(wind[9:10], 3, 0))
    np.testing.assert_array_equal(tr.wind[13:], wind[13:])
    assert any("wind missing at 3 of 30 fixes" in r.getMessage() for r in caplog.records)
    wind_gap[:2] = np.nan
    write_track(tmp_path / "h.nc", t, lat, lon, wind_gap, cur, "life_raft_nb")
    with pytest.raises(LogError, match=r"h.nc.*wind: missing at the first 2 fix\(es\), with nothing earlier to hold"):
        read_tracks(tmp_path / "h.nc")
