"""Table I features, text embeddings and Algorithm 2 windows, on small datasets built here."""

import numpy as np
import pytest
import xarray as xr

from leeway.data.features import NUMERIC_FEATURES, build_features, causal_velocity
from leeway.data.windows import TEST, TRAIN, UNUSED, cut, windows_from_features
from leeway.drag import RHO_AIR, RHO_WATER


def tiny_obs(n=200, ids=("a", "b")):
    t = np.arange(n, dtype=float)
    de = np.stack([0.1 * t, 0.2 * t], axis=1)
    dn = np.stack([0.05 * t, -0.1 * t], axis=1)
    return xr.Dataset(
        {"wind_east_mps": ("time", np.full(n, 2.0)), "wind_north_mps": ("time", np.full(n, 1.0)),
         "current_east_mps": ("time", np.full(n, 0.1)), "current_north_mps": ("time", np.zeros(n)),
         "drift_east_m": (("time", "object"), de), "drift_north_m": (("time", "object"), dn)},
        coords={"time": t, "object": list(ids)})


def tiny_coef(ids=("a", "b")):
    one = np.ones(len(ids))
    return xr.Dataset({"cd_air": ("object", 0.8 * one), "cl_air": ("object", 0.2 * one),
                       "cd_water": ("object", 1.1 * one), "cl_water": ("object", -0.1 * one)},
                      coords={"object": list(ids)})


class Obj:
    def __init__(self, id, air, frac, mass):
        self.id, self.air_area_m2, self.water_area_m2, self.mass_kg = id, air, air * frac, mass
        self.submersion_rate = self.water_area_m2 / (self.water_area_m2 + air)


def test_forces_on_a_hand_computed_case():
    objs = [Obj("a", 2.0, 0.1, 1.5), Obj("b", 1.0, 0.25, 4.0)]
    f = build_features(tiny_obs(), tiny_coef(), objs, 11.0)
    # object a moves at (0.1, 0.05) m/s: relative air (1.9, 0.95), relative water (0.0, -0.05)
    i = 100
    a = f.sel(object="a").isel(time=i)
    assert float(a.object_vel_east_mps) == pytest.approx(0.1) and float(a.object_vel_north_mps) == pytest.approx(0.05)
    s = np.hypot(1.9, 0.95)
    k = 0.5 * RHO_AIR * 0.8 * 2.0 * s
    assert float(a.drag_air_east_n) == pytest.approx(k * 1.9) and float(a.drag_air_north_n) == pytest.approx(k * 0.95)
    kl = 0.5 * RHO_AIR * 0.2 * 2.0 * s
    assert float(a.lift_air_east_n) == pytest.approx(-kl * 0.95) and float(a.lift_air_north_n) == pytest.approx(kl * 1.9)
    kw = 0.5 * RHO_WATER * 1.1 * 0.2 * 0.05
    assert float(a.drag_water_east_n) == pytest.approx(0.0, abs=1e-9)
    assert float(a.drag_water_north_n) == pytest.approx(-kw * 0.05)
    # lift is perpendicular to the relative flow
    assert float(a.lift_water_east_n * a.rel_water_east_mps + a.lift_water_north_n * a.rel_water_north_mps) == pytest.approx(0.0, abs=1e-12)
    assert float(a.submersion_rate) == pytest.approx(0.1 / 1.1)
    assert float(f.sel(object="b").submersion_rate[0]) == pytest.approx(0.2)
    assert len(NUMERIC_FEATURES) == 15
    for name in f.variables:
        assert "units" in f[name].attrs or name in ("time", "object")


def test_velocity_smooths_noise():
    rng = np.random.default_rng(0)
    t = np.arange(600.0)
    d = 0.2 * t + rng.normal(0, 0.8, t.size)
    v = causal_velocity(d, 1.0, 30.0)
    assert np.abs(v[50:] - 0.2).max() < 0.06
    assert np.abs(np.diff(d)).std() > 5 * np.abs(v[50:] - 0.2).std()


def test_velocity_is_causal_and_exact_on_a_line():
    t = np.arange(100.0)
    d = np.stack([0.3 * t, -0.1 * t], 1)
    v = causal_velocity(d, 1.0, 10.0)
    np.testing.assert_allclose(v[1:], [[0.3, -0.1]] * 99, atol=1e-12)
    late = d.copy()
    late[60:] += 50.0
    np.testing.assert_array_equal(causal_velocity(late, 1.0, 10.0)[:60], v[:60])   # no fix after t is read


def test_embedding_of_the_paper_example_is_unit_384_and_repeatable():
    from leeway.data.embeddings import embed
    text = "Inflatable orange raft with rounded front and flat rear. Constructed of lightweight PVC with no canopy."
    a = embed([text, "A long yellow banana boat."])
    b = embed([text])
    assert a.shape == (2, 384)
    assert np.linalg.norm(a[0]) == pytest.approx(1.0, abs=1e-5)
    np.testing.assert_array_equal(a[0], b[0])
    assert float(a[0] @ a[1]) < 0.95


def test_missing_model_files_give_a_clear_error(tmp_path):
    from leeway.data.embeddings import EmbeddingModelError, embed
    with pytest.raises(EmbeddingModelError, match="model files are missing"):
        embed(["x"], tmp_path)


def series_features(n=40, ids=("a", "b", "c")):
    t = np.arange(n, dtype=float)
    data = {}
    for j, name in enumerate(NUMERIC_FEATURES):
        data[name] = (("time", "object"), np.stack([t * (j + 1) + k for k in range(len(ids))], 1))
    data["drift_east_m"] = (("time", "object"), np.stack([1000 * (k + 1) + t for k in range(len(ids))], 1))
    data["drift_north_m"] = (("time", "object"), np.stack([-t * (k + 1) for k in range(len(ids))], 1))
    data["object_vel_east_mps"] = (("time", "object"), np.ones((n, len(ids))))
    data["object_vel_north_mps"] = (("time", "object"), -np.ones((n, len(ids))))
    data["force_factor"] = (("object", "force_term"), np.ones((len(ids), 4)))
    return xr.Dataset(data, coords={"time": t, "object": list(ids), "force_term": ["a", "b", "c", "d"]})


def embeddings(ids=("a", "b", "c")):
    e = np.eye(len(ids), 384, dtype=np.float32)
    return xr.Dataset({"embedding": (("object", "embedding_dim"), e)}, coords={"object": list(ids)})


def test_window_indexing_on_a_known_series():
    x = np.arange(30, dtype=float)[:, None] * np.ones((1, 15))
    y = np.stack([np.arange(30.0), -np.arange(30.0)], 1)
    starts, x_enc, y_dec, y_out, origin = cut(x[::3], y[::3], 3, 2, "paper")  # t_h = 3: samples 0, 3, ..., 27
    assert len(starts) == 10 - 5 + 1
    np.testing.assert_array_equal(x_enc[1, :, 0], [3, 6, 9])
    np.testing.assert_array_equal(y_out[1, :, 0], [12, 15])
    np.testing.assert_array_equal(y_dec[1, :, 0], [0, 12])  # zero start token, then the truth shifted by one
    np.testing.assert_array_equal(y_dec[:, 0], 0.0)
    np.testing.assert_array_equal(origin[1], [9, -9])


def test_forecast_protocol_is_relative_and_causal():
    x = np.random.default_rng(0).normal(size=(30, 15))
    y = np.cumsum(np.ones((30, 2)), axis=0)
    starts, x_enc, y_dec, y_out, origin = cut(x, y, 4, 3, "forecast")
    assert x_enc.shape[2] == 17
    np.testing.assert_array_equal(x_enc[:, -1, 15:], 0.0)  # the track is relative to the origin
    i = 5
    np.testing.assert_array_equal(x_enc[i, :, :15], x[i:i + 4])  # no input after the origin (sample i+3)
    np.testing.assert_array_equal(origin[i], y[i + 3])
    np.testing.assert_array_equal(y_out[i], y[i + 4:i + 7] - y[i + 3])
    np.testing.assert_array_equal(y_dec[i, 1:], y_out[i, :-1])


def test_folds_do_not_leak_and_stats_come_from_training():
    f = series_features()
    w = windows_from_features(f, embeddings(), 1, 4, 3, "paper", 0.5, 0.05, seed=1)
    half = 20
    for k in range(w.sizes["fold"]):
        role = w.role.values[k]
        own = w.window_object.values == k
        st = w.window_start.values
        assert np.all(st[own & (role == TRAIN)] + 7 <= half)  # train windows end before the boundary
        assert np.all(st[own & (role == TEST)] >= half)       # test windows start after it
        assert np.any(own & (role == UNUSED))                 # the straddling ones are dropped
        # the other objects train up to the start of the held-out object's test period, no further
        t0 = w.origin_time_s.values
        first_test = t0[own & (role == TEST)].min() - 3
        assert np.all(role[~own & (t0 + 3 <= first_test)] == TRAIN)
        assert np.all(role[~own & (t0 + 3 > first_test)] == UNUSED)
        tr = role == TRAIN
        np.testing.assert_allclose(w.x_mean.values[k], w.x_enc.values[tr].reshape(-1, 15).mean(0), rtol=1e-5)
        assert not np.allclose(w.x_mean.values[k], w.x_enc.values.reshape(-1, 15).mean(0))
    assert w.attrs["p"] == 399 and w.sizes["feature"] == 15


def test_augmentation_leaves_embedding_and_targets_untouched():
    f = series_features()
    w = windows_from_features(f, embeddings(), 1, 4, 3, "forecast", 0.5, 0.05, seed=1)
    ratio = w.x_enc_aug.values / np.where(w.x_enc.values == 0, 1, w.x_enc.values)
    nz = w.x_enc.values != 0
    assert np.all(np.abs(ratio[nz] - 1) <= 0.05 + 1e-6) and np.abs(ratio[nz] - 1).max() > 0.02
    np.testing.assert_array_equal(w.embedding.values, embeddings().embedding.values)
    assert "x_enc_aug" in w and "y_out_aug" not in w  # one set of targets serves both copies
    w2 = windows_from_features(f, embeddings(), 1, 4, 3, "forecast", 0.5, 0.05, seed=1)
    np.testing.assert_array_equal(w.x_enc_aug.values, w2.x_enc_aug.values)


def test_downsampling_by_t_h():
    f = series_features(n=60)
    w = windows_from_features(f, embeddings(), 5, 3, 2, "paper")
    assert w.sizes["window"] == 3 * (12 - 5 + 1)
    np.testing.assert_array_equal(w.lead.values, [5.0, 10.0])
    first = w.isel(window=0)
    np.testing.assert_array_equal(first.x_enc.values[:, NUMERIC_FEATURES.index("wind_east_mps")], [0, 5, 10])


def test_forcing_modes_after_the_origin():
    f = series_features(n=40)
    w = windows_from_features(f, embeddings(), 1, 4, 3, "paper")
    i = 5                                                   # origin at sample 8 of object a
    wind = NUMERIC_FEATURES.index("wind_east_mps")
    hind, pers = w.forcing_lead.values[i]                   # (lead, 4) each
    np.testing.assert_array_equal(hind[:, 0], f[NUMERIC_FEATURES[wind]].values[9:12, 0])   # observed after t0
    np.testing.assert_array_equal(pers[:, 0], f[NUMERIC_FEATURES[wind]].values[8, 0])     # held at t0
    # integrals since the origin: hindcast trapezoidal over the observed, persistence value x tau
    cur = NUMERIC_FEATURES.index("current_east_mps")
    c = f[NUMERIC_FEATURES[cur]].values[:, 0]
    np.testing.assert_allclose(w.forcing_integral.values[i, 0, :, 0, 0], np.cumsum(0.5 * (c[8:11] + c[9:12])))
    np.testing.assert_allclose(w.forcing_integral.values[i, 1, :, 0, 0], c[8] * np.array([1, 2, 3]))


@pytest.mark.parametrize("protocol", ["paper_random", "paper_purged"])
def test_split_studies(protocol):
    f = series_features(n=400)
    w = windows_from_features(f, embeddings(), 1, 4, 3, protocol, 0.5, 0.0, seed=2, purge_block=6)
    st = w.window_start.values
    for k in range(3):
        own = w.window_object.values == k
        tr, te = own & (w.role.values[k] == TRAIN), own & (w.role.values[k] == TEST)
        assert 0.25 < tr.sum() / own.sum() < 0.75 and te.any()
        # both halves reach across the whole record (not chronological)
        assert st[tr].min() < 200 and st[te].min() < 200 and st[tr].max() > 200 and st[te].max() > 200
        gap = np.abs(st[te][:, None] - st[tr][None, :]).min(axis=1)
        if protocol == "paper_purged":
            assert gap.min() >= 7                           # no test window shares a sample with training
        else:
            assert gap.min() == 1                           # neighbours on both sides
    assert w.attrs["inputs"] == "paper" and w.sizes["feature"] == 15
