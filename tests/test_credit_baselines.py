"""The baselines that could take a network's credit: the ridge correction (the linear baseline on
the networks' inputs: known answers, the physics when nothing linear helps, the forecast
contract) and each object's own law + recent error (fitted on its own history only)."""

import numpy as np
import pytest
from test_no_future import _fold0_test_start, chain, observations

from leeway.models.drift.correction import rotate
from leeway.models.drift.data import load_fold_data
from leeway.models.ridge import LAMBDA_GRID, features, fit_ridge, ridge_folds, targets


def test_fit_ridge_recovers_an_exactly_linear_map_and_chooses_the_smallest_penalty():
    rng = np.random.default_rng(0)
    x, xv = rng.normal(size=(400, 12)), rng.normal(size=(100, 12))
    b, c = rng.normal(size=(12, 6)), rng.normal(size=6)
    coef, icpt, lam, errs = fit_ridge(x, x @ b + c, xv, xv @ b + c, np.ones(6))
    assert lam == LAMBDA_GRID[0] and len(errs) == len(LAMBDA_GRID) + 1
    np.testing.assert_allclose(xv @ coef + icpt, xv @ b + c, atol=1e-4)


def test_fit_ridge_falls_back_to_no_correction_when_validation_says_so():
    rng = np.random.default_rng(1)
    x, xv = rng.normal(size=(200, 5)), rng.normal(size=(80, 5))
    coef, icpt, lam, errs = fit_ridge(x, rng.normal(size=(200, 4)), xv, np.zeros((80, 4)), np.ones(4))
    assert coef is None and lam == np.inf and (icpt == 0).all()
    assert errs[-1] == 0.0


@pytest.fixture(scope="module")
def fold_data():
    return load_fold_data(chain(observations(), "forecast"), 0.3)


def test_a_residual_linear_in_the_networks_inputs_is_forecast_to_round_off(fold_data):
    """Truth = physics + a linear map of the networks' inputs (hindcast mode, wind frame, lead
    scales) that the training windows identify (in the span of their inputs: the toy current is
    piecewise constant, so the test windows see currents the training windows do not): the
    ridge's hindcast test forecasts are the truth."""
    d = fold_data
    W, k, m = d.n_windows, 0, 0
    every = np.arange(W)
    x = features(d, k, every, m)
    tr = np.unique(d.train_idx[k][d.train_idx[k] < W])
    xc = x[tr] - x[tr].mean(axis=0)
    _, s, vt = np.linalg.svd(xc, full_matrices=False)
    span = vt[s > 1e-6 * s[0]]
    beta = span.T @ span @ np.random.default_rng(2).normal(0, 0.02, (x.shape[1], d.l_d * 2))
    corr = (x @ beta).reshape(W, d.l_d, 2) * d.physics["scale"][k][None, :, None]
    d.y_out = (d.physics["base"][k, m] + rotate(corr, d.physics["rot"], inverse=True)).astype(np.float32)
    np.testing.assert_allclose(targets(d, k, every, m), x @ beta, atol=1e-4)
    r = ridge_folds(d)
    truth = d.absolute(d.y_out[d.test_idx[k]], d.test_idx[k])
    assert np.isfinite(r["lambda"][k, m]) and r["lambda"][k, m] <= 1e-4
    np.testing.assert_allclose(r["preds"][k][m], truth, atol=1e-4)


def test_the_ridge_is_the_physics_when_the_residual_is_the_physics_own():
    """Truth = physics exactly in every fold and mode: no correction, the forecast is the physics."""
    from leeway.models.drift.run import physics_of

    d = load_fold_data(chain(observations(), "forecast"), 0.3)
    d.y_out = d.physics["base"][0, 0].astype(np.float32)
    r = ridge_folds(d)
    np.testing.assert_allclose(r["preds"][0][0], physics_of(d, d.test_idx)[0][0], atol=1e-5)


def test_the_ridge_sees_no_other_objects_future():
    """Fold 0 holds out object a: the others' positions after a's first test window begins are
    replaced and the ridge fitted again: a's test forecasts are bit-identical."""
    obs = observations()
    ref = chain(obs, "forecast")
    start = _fold0_test_start(ref)
    moved_obs = obs.copy(deep=True)
    late = moved_obs.time.values > start
    rng = np.random.default_rng(7)
    for v in ("drift_east_m", "drift_north_m"):
        moved_obs[v].values[late, 1:] += rng.normal(0, 5.0, moved_obs[v].values[late, 1:].shape)
    moved = chain(moved_obs, "forecast")
    assert not np.array_equal(moved.y_out.values, ref.y_out.values)
    a, b = (ridge_folds(load_fold_data(ds, 0.2)) for ds in (ref, moved))
    np.testing.assert_array_equal(a["preds"][0], b["preds"][0])
    np.testing.assert_array_equal(a["lambda"][0], b["lambda"][0])


def test_the_paper_protocol_has_no_physics_to_correct():
    d = load_fold_data(chain(observations(), "paper"), 0.3)
    with pytest.raises(ValueError, match="forecast protocol"):
        ridge_folds(d)


def test_each_objects_own_law_is_fitted_on_its_own_training_windows_only():
    """recent_error with every object its own fit group: fold k's law and T come from object k's
    own training windows; replacing the other objects' whole tracks leaves fold 0 bit-identical,
    where the pooled recent-error baseline changes."""
    from leeway.models.baselines import recent_error_folds

    obs = observations()
    ref = chain(obs, "forecast")
    other = obs.copy(deep=True)
    rng = np.random.default_rng(5)
    for v in ("drift_east_m", "drift_north_m"):
        other[v].values[:, 1:] = np.cumsum(rng.normal(0, 0.3, other[v].values[:, 1:].shape), axis=0)
    moved = chain(other, "forecast")
    own = [recent_error_folds(ds, np.arange(3)) for ds in (ref, moved)]
    pooled = [recent_error_folds(ds) for ds in (ref, moved)]
    np.testing.assert_array_equal(own[0][0][0], own[1][0][0])
    np.testing.assert_array_equal(own[0][2][0], own[1][2][0])
    assert not np.array_equal(pooled[0][0][0], pooled[1][0][0])
    assert not np.array_equal(own[0][0][0], pooled[0][0][0])


def test_an_exact_m2_and_inertial_residual_is_forecast_to_round_off(tmp_path):
    """Drifters moving with a mean velocity plus an M2 tidal and an inertial oscillation of their own
    (each track its amplitudes and phases), in no wind and no current: every law is zero, the residual
    is exactly the harmonic model, so the fit of the six encoder fixes (penalty 0, chosen on the
    training windows) forecasts the whole 12-h decoder to round-off, in both forcing modes."""
    from test_drifters import T0, H, types, write_track

    from leeway.data.drifters.ingest import ingest_directory
    from leeway.data.windows import FORCING_MODES, protocol_spec, windows_from_observations
    from leeway.geo import LocalFrame
    from leeway.models.harmonic import M2_PERIOD_S, frequencies, harmonic_folds

    rng = np.random.default_rng(4)
    w_m2, w_f = frequencies(np.array([50.0]))[0]
    assert w_m2 == pytest.approx(2 * np.pi / M2_PERIOD_S) and w_f == pytest.approx(1.117e-4, rel=1e-3)
    t = T0 + np.arange(60) * H
    for j in range(3):
        for k in range(2):
            m, a, b = rng.normal(0, 0.1, 2), rng.normal(0, 0.1, (2, 2)), rng.normal(0, 0.1, (2, 2))
            s = t - t[0]
            pos = m * s[:, None] + sum((a[i] * np.sin(w * s)[:, None] + b[i] * (1 - np.cos(w * s))[:, None]) / w
                                       for i, w in enumerate((w_m2, w_f)))
            lat, lon, _ = LocalFrame(50.0, -20.0 + 5 * (2 * j + k)).to_geodetic(pos[:, 0], pos[:, 1])
            write_track(tmp_path / f"t{j}{k}.nc", t, lat, lon, np.zeros((60, 2)), np.zeros((60, 2)), f"type_{j}")
    obs = ingest_directory(tmp_path, [o.id for o in types()], H, 600.0, 18, 5.0, 0.11, 2 * H)
    emb = np.zeros((3, 384), np.float32)
    ds = windows_from_observations(obs, types(), np.ones((3, 2)), emb,
                                   protocol_spec("forecast", "leave_type_out", 3600, 6, 12))
    chosen, idx, preds = harmonic_folds(ds)
    # no penalty and no decay of the mean: the exact model wins on the training windows
    assert (chosen[:, :, 0] == 0).all() and np.isinf(chosen[:, :, 1]).all()
    for k in range(ds.sizes["fold"]):
        truth = ds.origin.values[idx[k]][:, None] + ds.y_out.values[idx[k]]
        for mode in range(len(FORCING_MODES)):
            # the windows store positions in float32 (2 mm at 27 km) and the five-interval fit amplifies
            # that round-off (condition number ~2e3; exact in float64: the test below)
            err = np.abs(preds[k][mode] - truth)
            assert np.median(err) < 0.5 and err.max() < 10.0, (np.median(err), err.max())


def test_the_harmonic_fit_of_exact_interval_displacements_is_exact_in_float64():
    """The fit and extrapolation alone, in float64: five hourly intervals of a mean + M2 + inertial
    velocity (exactly integrated) give the next 24 h of positions to micrometres."""
    from leeway.models.harmonic import fit_residual, frequencies, interval_basis, residual_displacement

    rng = np.random.default_rng(5)
    w, H = frequencies(np.array([42.0])), 3600.0
    m, a, b = rng.normal(0, 0.1, 2), rng.normal(0, 0.1, (2, 2)), rng.normal(0, 0.1, (2, 2))
    pos = lambda s: m * s[:, None] + sum((a[i] * np.sin(x * s)[:, None] + b[i] * (1 - np.cos(x * s))[:, None]) / x
                                         for i, x in enumerate(w[0]))
    x = pos(np.arange(-5, 1) * H)
    t1 = -H * np.arange(4, -1, -1.0)
    beta = fit_residual(interval_basis(w, (t1 - H)[None], t1[None]), np.diff(x, axis=0)[None], 0.0)
    tau = np.arange(1, 25) * H
    np.testing.assert_allclose(x[-1] + residual_displacement(beta, w, tau, np.inf)[0], pos(tau), atol=1e-4)
