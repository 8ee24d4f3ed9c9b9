"""The forecast contract over the whole chain: observations -> features -> windows -> every model
and every baseline -> forecast.  Perturbing any observation after the origin t0 leaves every
forecast bit-identical (forcing after t0 only through a forcing-forecast mode); perturbing the
last fix at t0 changes it.  Trained quantities (weights, standardisation statistics, fitted
coefficients) are held fixed: they are the model, fitted once."""

import jax
import numpy as np
import pytest
import xarray as xr

from leeway.data.features import build_features, centred_velocity
from leeway.data.windows import FORCING_MODES, TEST, TRAIN, windows_from_features
from leeway.models.baselines import leeway_forecast, persistence, recent_error_forecast
from leeway.models.drift import MODELS, curve_fit
from leeway.models.drift.checkpoint import init_stack
from leeway.models.drift.data import load_fold_data
from leeway.models.drift.inference import predict_folds
from leeway.models.harmonic import harmonic_forecast

N, T_H, L_E, L_D = 240, 2, 4, 3
IDS = ("a", "b", "c")




class Obj:
    def __init__(self, id, air, frac, mass):
        self.id, self.air_area_m2, self.water_area_m2, self.mass_kg = id, air, air * frac, mass
        self.submersion_rate = self.water_area_m2 / (self.water_area_m2 + air)


OBJECTS = [Obj("a", 2.0, 0.1, 1.5), Obj("b", 1.0, 0.25, 4.0), Obj("c", 1.5, 0.5, 30.0)]


def observations(seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(N, dtype=float)
    wind = np.stack([2 + 0.3 * np.sin(t / 30), 1 + 0.2 * rng.normal(size=N)], 1)
    cur = np.stack([np.repeat(0.1 + 0.02 * rng.normal(size=N // 60), 60), np.full(N, -0.05)], 1)
    drift = np.cumsum(0.03 * wind[:, None] + cur[:, None] + 0.05 * rng.normal(size=(N, 3, 2)), axis=0)
    return xr.Dataset({"wind_east_mps": ("time", wind[:, 0]), "wind_north_mps": ("time", wind[:, 1]),
                       "current_east_mps": ("time", cur[:, 0]), "current_north_mps": ("time", cur[:, 1]),
                       "drift_east_m": (("time", "object"), drift[..., 0]),
                       "drift_north_m": (("time", "object"), drift[..., 1])},
                      coords={"time": t, "object": list(IDS)})


def coefficients():
    return xr.Dataset({"cd_air": ("object", [0.8, 1.0, 1.2]), "cl_air": ("object", [0.2, -0.1, 0.05]),
                       "cd_water": ("object", [1.1, 0.9, 1.0]), "cl_water": ("object", [-0.1, 0.1, 0.0])},
                      coords={"object": list(IDS)})


EMB = xr.Dataset({"embedding": (("object", "embedding_dim"), np.eye(3, 384, dtype=np.float32))},
                 coords={"object": list(IDS)})


def perturb_after(obs, t0, what):
    """A copy of ``obs`` with ``what`` ('track', 'forcing' or 'origin fix') changed after/at t0."""
    o = obs.copy(deep=True)
    rng = np.random.default_rng(99)
    late = o.time.values > t0
    if what == "track":
        for v in ("drift_east_m", "drift_north_m"):
            o[v].values[late] += rng.normal(0, 3.0, o[v].values[late].shape)
    elif what == "forcing":
        for v in ("wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps"):
            o[v].values[late] += rng.normal(0, 1.0, late.sum())
    elif what == "origin fix":
        at = o.time.values == t0
        o["drift_east_m"].values[at] += 0.7
    return o


def chain(obs, protocol, velocity=None, frozen=None):
    kw = {} if velocity is None else {"velocity": velocity}
    f = build_features(obs, coefficients(), OBJECTS, 10.0, **kw)
    return windows_from_features(f, EMB, T_H, L_E, L_D, protocol, 0.5, 0.0, seed=3)


def forecasts(ds, ref, w):
    """Every model's and baseline's forecast (mode, l_d, 2) of window ``w`` of ``ds``, with the
    trained quantities of the reference windows ``ref`` (fold 0 holds out object a)."""
    out = {}
    data = load_fold_data(ds, 0.2)
    data_ref = load_fold_data(ref, 0.2)
    for name in ("x_mean", "x_std", "y_mean", "y_std"):
        setattr(data, name, getattr(data_ref, name))           # standardisation belongs to the model
    for name, spec in MODELS.items():
        if not spec.neural:
            continue
        graphdef, params, rest = init_stack(name, data.x.shape[-1], L_D, [11, 12, 13], 384, data.correction)
        if data.correction:        # a correction that is not zero (the untrained one is the physics alone)
            rng = np.random.default_rng(5)
            params = jax.tree.map(lambda v, r=rng: v + 0.05 * r.normal(size=v.shape).astype(v.dtype), params)
        out[name] = predict_folds(name, graphdef, (params, rest), data, chunk=4,
                                  idx_list=[np.array([w])] * 3)[0][:, 0]
    c = curve_fit.fit(curve_fit.regressors(ref, mode="hindcast")[:, 0], ref.y_out.values[:, 0] -
                      (ref.object_start.values[ref.window_object.values] if ref.attrs["inputs"] == "paper" else 0))
    out["curve_fit"] = curve_fit.forecast(ds, c, np.array([w]))[:, 0]
    out["leeway_fit"] = leeway_forecast(ds, np.array([0.03, 0.01, 0.005, -0.002]), np.array([w]))[:, 0]
    out["recent_error"] = recent_error_forecast(ds, np.array([0.03, 0.01, 0.005, -0.002]), 20.0, np.array([w]))[:, 0]
    for lam, T in ((0.01, 20.0), (np.inf, np.inf)):        # harmonics fitted to the encoder; the mean alone
        out[f"recent_harmonic_{lam}"] = np.stack([harmonic_forecast(ds, np.array([0.03, 0.01, 0.005, -0.002]), lam, T,
                                                                    np.array([w]), m, lat=50.0)[0] for m in FORCING_MODES])
    out["persistence_ls"] = persistence(ds, True)[w][None]
    out["persistence_naive"] = persistence(ds, False)[w][None]
    return out


def origin_window(ds):
    test = np.flatnonzero(ds.role.values[0] == TEST)
    return int(test[len(test) // 2]), float(ds.origin_time_s.values[test[len(test) // 2]])


@pytest.mark.parametrize("protocol", ["paper", "forecast"])
def test_no_observation_after_the_origin_reaches_any_forecast(protocol):
    obs = observations()
    ref = chain(obs, protocol)
    w, t0 = origin_window(ref)
    base = forecasts(ref, ref, w)
    assert len(base) == 12
    for what in ("track", "forcing"):
        moved = chain(perturb_after(obs, t0, what), protocol)
        np.testing.assert_array_equal(moved.x_enc.values[w], ref.x_enc.values[w])
        got = forecasts(moved, ref, w)
        for name, f in base.items():
            # persistence forcing (the last mode) never sees the future; hindcast forcing is the
            # observed future forcing by definition, so only a perturbed track must leave it alone
            modes = slice(None) if what == "track" else slice(-1, None)
            np.testing.assert_array_equal(got[name][modes], f[modes], err_msg=f"{name}: {what} after t0 leaked")
    # the hindcast mode does use the forcing after the origin (it is a labelled perfect forecast)
    moved = forecasts(chain(perturb_after(obs, t0, "forcing"), protocol), ref, w)
    for name in ("leeway_fit", "recent_error", "recent_harmonic_0.01", "curve_fit", "rnn", "tcn"):     # rolled / integrated
        assert not np.array_equal(moved[name][0], base[name][0]), f"{name} ignores the hindcast forcing"


@pytest.mark.parametrize("protocol", ["paper", "forecast"])
def test_the_last_fix_before_the_origin_changes_every_forecast(protocol):
    obs = observations()
    ref = chain(obs, protocol)
    w, t0 = origin_window(ref)
    base = forecasts(ref, ref, w)
    got = forecasts(chain(perturb_after(obs, t0, "origin fix"), protocol), ref, w)
    for name, f in base.items():
        if name == "curve_fit" and protocol == "paper":
            continue          # the paper-protocol curve fit reads only the first fix and the forcing
        assert not np.array_equal(got[name], f), f"{name} ignores the fix at the origin"


def test_the_check_fails_on_the_old_centred_velocity():
    obs = observations()
    ref = chain(obs, "paper", velocity=centred_velocity)
    w, t0 = origin_window(ref)
    moved = chain(perturb_after(obs, t0, "track"), "paper", velocity=centred_velocity)
    assert not np.array_equal(moved.x_enc.values[w], ref.x_enc.values[w])
    assert not np.array_equal(forecasts(moved, ref, w)["rnn"], forecasts(ref, ref, w)["rnn"])


def test_ingest_holds_the_last_reading_and_never_interpolates_towards_the_next():
    from leeway.data.lake.ingest import hold_last

    times = np.array([0.0, 300.0, 600.0])
    vals = np.array([0.1, 0.5, 0.2])
    grid = np.arange(0.0, 700.0, 50.0)
    held = hold_last(grid, times, vals)
    np.testing.assert_array_equal(held[grid < 300], 0.1)          # 0.1 until the next reading is taken
    np.testing.assert_array_equal(held[(grid >= 300) & (grid < 600)], 0.5)
    later = hold_last(grid, times, np.array([0.1, 0.5, 9.9]))      # change a later reading ...
    np.testing.assert_array_equal(later[grid < 600], held[grid < 600])  # ... nothing before it moves
    with pytest.raises(ValueError, match="before the first record"):
        hold_last(np.array([-1.0]), times, vals)


def _fold0_test_start(ds):
    test = np.flatnonzero(ds.role.values[0] == TEST)
    return float(ds.origin_time_s.values[test].min()) - (L_E - 1) * T_H


def test_no_training_window_reaches_into_a_test_period_on_any_object():
    ds = chain(observations(), "forecast")
    t0, obj = ds.origin_time_s.values, ds.window_object.values
    for k in range(ds.sizes["fold"]):
        test = ds.role.values[k] == TEST
        start = t0[test].min() - (L_E - 1) * T_H
        train = (ds.role.values[k] == TRAIN) & (obj != k)
        assert train.any()
        assert (t0[train] + L_D * T_H <= start + 1e-9).all(), f"fold {k}: a training window overlaps the test period"


def test_the_other_objects_future_does_not_reach_a_test_forecast_after_retraining():
    """Fold 0 holds out object a. Replace objects b and c's positions after a's first test window
    begins, then fit everything again (windows, standardisation, physics, a network): a's test
    forecasts are bit-identical."""
    from leeway.models.baselines import recent_error_folds
    from leeway.models.drift.train import TrainConfig, train_folds

    obs = observations()
    ref = chain(obs, "forecast")
    start = _fold0_test_start(ref)
    moved_obs = obs.copy(deep=True)
    late = moved_obs.time.values > start
    rng = np.random.default_rng(7)
    for v in ("drift_east_m", "drift_north_m"):
        moved_obs[v].values[late, 1:] += rng.normal(0, 5.0, moved_obs[v].values[late, 1:].shape)
    moved = chain(moved_obs, "forecast")
    assert not np.array_equal(moved.y_out.values, ref.y_out.values)     # the others' windows did change
    from leeway.models.drift.correction import correction_weights, weighted
    from leeway.models.drift.run import physics_of

    cfg = TrainConfig(batch_size=8, max_epochs=3, patience=10, steps_per_epoch=4, seed=2)
    out = []
    for ds in (ref, moved):
        data = load_fold_data(ds, 0.2)
        res = train_folds("sts_lstm", data, cfg)
        # the correction's weight, fitted on the validation windows as the train stage does
        w = correction_weights(res.predict(data, idx_list=data.val_idx), physics_of(data, data.val_idx),
                               [data.absolute(data.y_out[i], i) for i in data.val_idx])
        test = weighted(res.predict(data), physics_of(data, data.test_idx), w)[0]
        out.append((res.predict(data)[0], recent_error_folds(ds)[2][0], w[0], test))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])
    np.testing.assert_array_equal(out[0][2], out[1][2])      # fold 0's correction weights
    np.testing.assert_array_equal(out[0][3], out[1][3])      # and its weighted test forecasts


def test_an_untrained_correction_is_the_physics():
    from leeway.models.baselines import recent_error_folds

    ds = chain(observations(), "forecast")
    data = load_fold_data(ds, 0.2)
    _, idx, phys = recent_error_folds(ds)
    for name, spec in MODELS.items():
        if not spec.neural:
            continue
        graphdef, params, rest = init_stack(name, data.x.shape[-1], L_D, [1, 2, 3], 384, True)
        got = predict_folds(name, graphdef, (params, rest), data, chunk=16)
        for k in range(3):
            np.testing.assert_allclose(got[k], phys[k], atol=1e-3, err_msg=f"{name}, fold {k}")


def test_the_category_law_physics_sees_no_future():
    """The recent-error physics on the objects' category laws (the windows' ``category_law``): a track
    or forcing changed after the origin leaves the test forecast as it is (the forcing: under
    persistence forcing), and fold 0's fit (law choice, T) and forecast too."""
    from leeway.models.baselines import law_coefficients, recent_error_folds

    laws = np.array([[0.03, 0.01, 0.005, -0.002], [0.02, 0.02, -0.004, 0.003], [0.04, 0.0, 0.0, 0.01]])
    with_laws = lambda ds: ds.assign(category_law=(("object", "leeway_term"), laws))
    obs = observations()
    ref = with_laws(chain(obs, "forecast"))
    w, t0 = origin_window(ref)
    row = np.array([0.0, 0.0, 0.0, 0.0, 20.0, 1.0])            # the category laws, T = 20 s
    base = recent_error_forecast(ref, law_coefficients(ref, row), 20.0, np.array([w]))[:, 0]
    coef, idx, preds = recent_error_folds(ref)
    j = int(np.flatnonzero(idx[0] == w)[0])
    for what in ("track", "forcing"):
        moved = with_laws(chain(perturb_after(obs, t0, what), "forecast"))
        modes = slice(None) if what == "track" else slice(-1, None)
        got = recent_error_forecast(moved, law_coefficients(moved, row), 20.0, np.array([w]))[:, 0]
        np.testing.assert_array_equal(got[modes], base[modes], err_msg=f"category law: {what} after t0 leaked")
        c, i, p = recent_error_folds(moved)
        np.testing.assert_array_equal(c[0], coef[0])
        np.testing.assert_array_equal(p[0][modes, j], preds[0][modes, j], err_msg=f"fitted physics: {what} leaked")
