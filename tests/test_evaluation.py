"""Drift evaluation: metrics, Table IV marking, persistence, lead-time alignment (small hand-made sets)."""

import numpy as np
import pytest
import xarray as xr

from leeway.data.windows import windows_from_features
from leeway.evaluation import metrics, native_leads, paper_table_iv, rank_marks, table_iv
from leeway.models.baselines import two_fix_persistence as persistence


def test_metrics_on_hand_computed_arrays():
    truth = np.array([[10.0, -4.0], [2.0, 0.5]])
    pred = np.array([[11.0, -2.0], [2.0, 0.0]])
    m = metrics(pred, truth, mape_min_abs_m=1.0)
    assert m["rmse_m"] == pytest.approx(np.sqrt((1 + 4 + 0 + 0.25) / 4))
    assert m["mae_m"] == pytest.approx((1 + 2 + 0 + 0.5) / 4)
    # |truth| = 0.5 < 1 m is left out of the MAPE: (10 % + 50 % + 0 %) / 3
    assert m["mape_pct"] == pytest.approx((10 + 50 + 0) / 3)
    assert m["mape_excluded"] == pytest.approx(0.25)
    with pytest.raises(ValueError, match="same non-empty shape"):
        metrics(pred[:1], truth)


def test_mape_is_nan_not_infinite_when_every_target_is_near_zero():
    m = metrics(np.ones(4), np.zeros(4))
    assert np.isnan(m["mape_pct"]) and m["rmse_m"] == 1.0


def test_rank_marks_best_and_second_lowest():
    assert rank_marks([3.0, 1.0, 2.0, np.nan]) == ["", "best", "second", ""]
    assert rank_marks([1.0, 1.0, 2.0]) == ["best", "best", "second"]


def test_table_writer_marks_best_and_second_per_object_and_column():
    rows = {("a", "m1", 1): {"rmse_m": 2.0, "mae_m": 1.0, "mape_pct": 5.0},
            ("a", "m2", 1): {"rmse_m": 1.0, "mae_m": 3.0, "mape_pct": 4.0},
            ("a", "m3", 1): {"rmse_m": 3.0, "mae_m": 2.0, "mape_pct": 6.0}}
    md = table_iv(rows, [("a", "Object A")], [("m1", "M1"), ("m2", "M2"), ("m3", "M3")], [1], "T")
    body = [line for line in md.splitlines() if line.split("|")[2:3] in ([" M1 "], [" M2 "], [" M3 "])]
    assert body[0] == "| Object A | M1 | _2.0000_ | **1.0000** | _5.0000_ |"
    assert body[1] == "|  | M2 | **1.0000** | 3.0000 | **4.0000** |"
    assert body[2] == "|  | M3 | 3.0000 | _2.0000_ | 6.0000 |"


def test_persistence_is_exact_on_a_straight_line_track():
    t = np.arange(50.0)
    track = np.stack([3.0 + 0.4 * t, -1.0 - 0.25 * t], axis=1)
    o = np.arange(1, 40)                                       # origins
    fc = persistence(track[o - 1], track[o], 10)
    np.testing.assert_allclose(fc, track[o[:, None] + np.arange(1, 11)], atol=1e-12)


def test_native_leads():
    assert native_leads(False, 10) == slice(0, 1) and native_leads(True, 10) == slice(0, 10)


def test_paper_table_iv_is_complete():
    tab = paper_table_iv()
    assert len(tab) == 5 * 6 * 4
    assert tab[("deformed_inflatable", "mm_sts_transformer", 1)] == (1.2803, 1.0008, 1.3560)
    assert tab[("red_black_3d_printed", "curve_fit", 10)][0] == pytest.approx(36.8037)


@pytest.mark.parametrize("t_h", [1, 3])
def test_lead_k_target_is_the_truth_k_t_h_seconds_after_the_origin(t_h):
    """Step k of a window's targets (and so of a forecast compared with them) is the drift k t_h s later."""
    from leeway.data.features import NUMERIC_FEATURES

    n, objs = 120, ["a", "b"]
    time = np.arange(n, dtype=float)
    rng = np.random.default_rng(0)
    data = {name: (("time", "object"), rng.normal(size=(n, 2))) for name in NUMERIC_FEATURES}
    drift = np.stack([np.stack([np.sin(time / 7 + j), 0.3 * time + j], 1) for j in range(2)], axis=1)  # (time, obj, 2)
    data["time_s"] = (("time", "object"), np.repeat(time[:, None], 2, 1))
    data["drift_east_m"] = (("time", "object"), drift[..., 0])
    data["drift_north_m"] = (("time", "object"), drift[..., 1])
    data["object_vel_east_mps"] = data["object_vel_north_mps"] = (("time", "object"), np.zeros((n, 2)))
    data["force_factor"] = (("object", "force_term"), np.ones((2, 4)))
    feats = xr.Dataset(data, coords={"time": time, "object": objs, "force_term": list("abcd")})
    emb = xr.Dataset({"embedding": (("object", "embedding_dim"), np.ones((2, 4)))}, coords={"object": objs})
    for protocol in ("paper", "forecast"):
        ds = windows_from_features(feats, emb, t_h, 4, 3, protocol)
        absolute = ds.y_out.values + (ds.origin.values[:, None] if protocol == "forecast" else 0)
        for w in (0, 7, ds.sizes["window"] - 1):
            j = int(ds.window_object[w])
            t_want = ds.origin_time_s.values[w] + ds.lead.values
            np.testing.assert_allclose(ds.lead.values, t_h * np.arange(1, 4))
            np.testing.assert_allclose(absolute[w], drift[t_want.astype(int), j], atol=1e-5)


def _windows_on_a_line(protocol="forecast", leeway=(0.03, 0.01, 0.02, -0.005), n=200):
    """Windows of objects that drift exactly as a leeway model in a steady, turning wind."""
    from leeway.data.features import NUMERIC_FEATURES
    from leeway.data.windows import integrands

    objs = ["a", "b"]
    t = np.arange(n, dtype=float)
    wind = np.stack([2 + np.sin(t / 40), 1 + 0.5 * np.cos(t / 25)], 1)
    cur = np.stack([np.full(n, 0.1), np.full(n, -0.05)], 1)
    q = integrands(wind, cur)                                   # (n, 5, 2)
    vel = q[:, 0] + np.einsum("ntx,t->nx", q[:, 1:], np.array(leeway))
    drift = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (vel[1:] + vel[:-1]), 0)])
    data = {name: (("time", "object"), np.zeros((n, 2))) for name in NUMERIC_FEATURES}
    for i, name in enumerate(("wind_east_mps", "wind_north_mps")):
        data[name] = (("time", "object"), np.repeat(wind[:, i:i + 1], 2, 1))
    for i, name in enumerate(("current_east_mps", "current_north_mps")):
        data[name] = (("time", "object"), np.repeat(cur[:, i:i + 1], 2, 1))
    data["drift_east_m"] = (("time", "object"), np.stack([drift[:, 0], drift[:, 0] + 5], 1))
    data["drift_north_m"] = (("time", "object"), np.stack([drift[:, 1], drift[:, 1] - 5], 1))
    data["object_vel_east_mps"] = data["object_vel_north_mps"] = (("time", "object"), np.zeros((n, 2)))
    data["force_factor"] = (("object", "force_term"), np.ones((2, 4)))
    feats = xr.Dataset(data, coords={"time": t, "object": objs, "force_term": list("abcd")})
    emb = xr.Dataset({"embedding": (("object", "embedding_dim"), np.ones((2, 4)))}, coords={"object": objs})
    return windows_from_features(feats, emb, 1, 5, 4, protocol)


@pytest.mark.parametrize("protocol,groups", [("paper", None), ("forecast", None), ("forecast", [0, 1])])
def test_leeway_baseline_recovers_its_coefficients_and_forecasts_exactly_in_hindcast(protocol, groups):
    from leeway.models.baselines import baseline_folds, displacement

    ds = _windows_on_a_line(protocol)
    idx, preds, coef = baseline_folds("leeway_fit", ds, None if groups is None else np.array(groups))
    np.testing.assert_allclose(coef[0], [0.03, 0.01, 0.02, -0.005], atol=1e-6)   # float32 targets
    truth = displacement(ds)[idx[0]] + ds.origin.values[idx[0]][:, None]
    np.testing.assert_allclose(preds[0][0], truth, atol=1e-4)                 # hindcast: perfect forcing
    assert np.abs(preds[0][1] - truth).max() > 1e-3                           # persistence: the wind turns


def test_least_squares_persistence_is_exact_on_a_line_and_averages_noise():
    from leeway.models.baselines import ls_velocity

    t = np.arange(10.0)
    track = np.stack([3 + 0.4 * t, -1 - 0.25 * t], 1)[None]
    np.testing.assert_allclose(ls_velocity(track, 1.0), [[0.4, -0.25]])
    rng = np.random.default_rng(0)
    noisy = track + rng.normal(0, 0.3, (2000, 10, 2))
    ls = ls_velocity(noisy, 1.0)
    naive = noisy[:, -1] - noisy[:, -2]
    assert ls.std(0).max() < 0.4 * naive.std(0).min()


def test_block_bootstrap_interval_covers_and_pairs():
    from leeway.evaluation.bootstrap import Bootstrap, block_ids, resample_counts, significant_best

    rng = np.random.default_rng(1)
    W = 600
    fold = np.repeat([0, 1, 2], W // 3)
    start = np.tile(np.arange(W // 3), 3)
    blocks = block_ids(fold, start, 1.0, 20.0)
    assert blocks.max() + 1 == 30 and all(len(set(fold[blocks == b])) == 1 for b in range(30))
    counts = resample_counts(blocks, fold, 500, 7)
    assert (counts.sum(1) == 30).all()
    per_object = np.stack([counts[:, np.unique(blocks[fold == f])].sum(1) for f in range(3)], 1)
    assert (per_object == 10).all()         # stratified: each object keeps its 10 blocks
    sc = Bootstrap(blocks, counts, 0.95)
    common = rng.normal(0, 1, W)
    a = (1.0 + 0.3 * common) ** 2          # errors of two forecasters that share most of their error
    b = (1.1 + 0.3 * common) ** 2
    pa, ra = sc.replicates(a[:, None])
    pb, rb = sc.replicates(b[:, None])
    lo, hi = sc.interval(ra)
    assert lo[0] < pa[0] < hi[0]
    assert significant_best([pa[0], pb[0]], [ra[:, 0], rb[:, 0]], 0.95) == 0     # paired: separable
    assert significant_best([pa[0], pa[0] + 1e-9], [ra[:, 0], ra[:, 0] + 1e-9 * rng.normal(size=500)], 0.95) is None


def test_the_recent_error_baseline_is_the_physics_when_the_track_follows_it_and_corrects_a_steady_error():
    """Known answers: a track that moves exactly as the fitted law gives r0 = 0 (the forecast is the
    law's); a steady extra velocity u seen in the last fixes is carried on as u T (1 - exp(-tau/T)),
    and the fit picks a long T when that error truly persists."""
    from leeway.models.baselines import error_decay, law_velocity_at_origin, leeway_folds, recent_error_folds, recent_error_forecast

    ds = _windows_on_a_line("forecast")
    c, idx, base = leeway_folds(ds)
    law = law_velocity_at_origin(ds, c[0])
    t_h = float(ds.attrs["t_h_s"])
    steps = ds.step.values.astype(float)
    # a synthetic track moving with the law's velocity at t0 (then with an extra 0.2 m/s east)
    for extra in (np.zeros(2), np.array([0.2, 0.0])):
        d = ds.copy(deep=True)
        d["track_enc"].values[:] = (d.origin.values[:, None] + (law + extra)[:, None] * steps[None, :, None])
        got = recent_error_forecast(d, c[0], 50.0, idx[0])
        want = base[0] + (extra[None, None] * error_decay(ds.lead.values, 50.0)[None, :, None])[None]
        np.testing.assert_allclose(got, want, atol=1e-3)
    assert t_h == 1.0
    coef, idx2, preds = recent_error_folds(ds)
    assert coef.shape[1] == 6 and np.all(coef[:, 4] > 0) and len(preds) == len(idx2) == ds.sizes["fold"]
    assert np.all(coef[:, 5] == 0)                  # no category laws in these windows: the fitted law


def test_the_recent_error_baseline_takes_the_category_laws_where_they_beat_the_fitted_law():
    """Two objects drifting with different laws: one law fitted over both cannot follow either, their
    own category laws are exact, so the fold takes them (law 1) and its hindcast is the truth. Category
    laws that are wrong (no leeway at all) lose to a law that fits (law 0)."""
    from leeway.leeway_table import category
    from leeway.models.baselines import category_law, displacement, recent_error_folds

    l1, l2 = (0.03, 0.01, 0.02, -0.005), (0.01, 0.05, -0.01, 0.02)
    ds, other = _windows_on_a_line("forecast", l1), _windows_on_a_line("forecast", l2)
    b = ds.window_object.values == 1
    for v in ("y_out", "track_enc", "origin"):
        ds[v].values[b] = other[v].values[b]
    mixed = ds.assign(category_law=(("object", "leeway_term"), np.array([l1, l2])))
    coef, idx, preds = recent_error_folds(mixed)
    assert np.all(coef[:, 5] == 1)
    for k in range(mixed.sizes["fold"]):
        truth = displacement(mixed)[idx[k]] + mixed.origin.values[idx[k]][:, None]
        np.testing.assert_allclose(preds[k][0], truth, atol=2e-3)             # hindcast: the objects' own laws
    coef_fit, _, _ = recent_error_folds(ds)                                     # no category laws: the fit
    assert np.all(coef_fit[:, 5] == 0)
    same = _windows_on_a_line("forecast", l1)
    wrong = same.assign(category_law=(("object", "leeway_term"), np.zeros((2, 4))))
    assert np.all(recent_error_folds(wrong)[0][:, 5] == 0)
    # a category's law in SI: a few % of the wind downwind; a raft as likely on either tack has no mean crosswind
    raft = category("LIFE-RAFT-NB-2")
    law = category_law(raft)
    assert 0.01 < law[0] < 0.1 and law[0] == pytest.approx(raft.dw_slope / 100) and law[1] == pytest.approx(raft.dw_offset / 100)
    np.testing.assert_allclose(law[2:], 0.0, atol=1e-12)


def test_the_recent_error_time_scale_is_fitted_on_the_windows_of_the_law_it_corrects():
    """With the law fitted per category, T models that law's residual: a steady extra velocity on
    the other category's windows (whose law this is not) must not change the held-out object's T,
    while on one fit over every window it pulls T to the grid's longest."""
    from leeway.models.baselines import recent_error_fit

    ds = _windows_on_a_line("forecast")
    d = ds.copy(deep=True)
    b = d.window_object.values == 1
    u = np.array([0.3, -0.2])
    steps = d.step.values.astype(float) - d.step.values[-1]
    d["track_enc"].values[b] += (u[None, :] * steps[:, None])[None].astype(d.track_enc.dtype)
    d["y_out"].values[b] += (u[None, :] * d.lead.values[:, None])[None].astype(d.y_out.dtype)
    groups = np.array([0, 1])
    np.testing.assert_array_equal(recent_error_fit(d, groups)[0][0], recent_error_fit(ds, groups)[0][0])
    t_h = float(ds.attrs["t_h_s"])
    assert recent_error_fit(d)[0][0, 4] == pytest.approx(400.0 * t_h)


def _score(name, rmse, reps, kind):
    from leeway.evaluation.drift import Score
    rmse, reps = np.asarray(rmse, float), np.asarray(reps, float)
    return Score(name, name, kind, np.array([1.0, 2.0, 3.0]), rmse, reps, rmse - 0.1, rmse + 0.1,
                 float(rmse.mean()), reps.mean(axis=1))


def test_headline_verdicts_on_known_differences():
    """Lead 1: the learned model better in every replicate; lead 2: the baseline better; lead 3: a
    difference whose interval straddles zero."""
    from leeway.evaluation.tables import headline_rows, verdict_summary

    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.01, (200, 3))
    base_reps = 1.0 + noise
    learned_reps = base_reps + np.array([-0.5, 0.5, 0.0]) + np.stack([np.zeros(200), np.zeros(200),
                                                                      rng.normal(0, 0.2, 200)], 1)
    learned = {"m": _score("m", [0.5, 1.5, 1.0], learned_reps, "learned")}
    base = {"b": _score("b", [1.0, 1.0, 1.0], base_reps, "baseline"),
            "worse": _score("worse", [3.0, 3.0, 3.0], base_reps + 2.0, "baseline")}
    rows = headline_rows(learned, base, 0.95)
    assert [r["verdict"] for r in rows] == ["learned better", "baseline better", "no significant difference"]
    assert all(r["baseline"].name == "b" for r in rows)            # the best baseline, not any
    assert verdict_summary(rows).startswith("a learned model beats the best baseline at 1 of 3 leads (1 s)")
    from leeway.evaluation.tables import headline_metrics
    assert headline_metrics(rows, "rmse_m") == {
        "learned_better_leads": 1, "baseline_better_leads": 1, "leads": 3, "learned_rmse_m_1s": 0.5,
        "baseline_rmse_m_1s": 1.0, "learned_rmse_m_3s": 1.0, "baseline_rmse_m_3s": 1.0}


def test_the_learned_model_is_chosen_on_validation_figures(tmp_path):
    """The candidate of lowest validation RMSE relative to the physics' wins, per mode; the test
    fold's scores are not read."""

    from leeway.evaluation.selection import choose, validation_ratios

    def write(model, th, ratio):
        phys = np.full((2, 3), 2.0)
        _validation_file(tmp_path, model, th, phys * np.array(ratio)[:, None], phys, np.zeros((6, 4, 2)),
                         np.full((2, 6, 4, 2), 10.0), np.repeat([0, 1, 2], 2))

    write("rnn", 1, [0.9, 1.0]), write("rnn", 10, [0.9, 1.0])
    write("sts_lstm", 1, [1.0, 0.7]), write("sts_lstm", 10, [0.95, 0.8])
    r = validation_ratios(tmp_path, ["curve_fit", "rnn", "sts_lstm"], [1, 10])
    assert set(r) == {"rnn", "sts_lstm", "ensemble"}           # the curve fit is physics, not a candidate
    np.testing.assert_allclose(r["sts_lstm"], [0.975, 0.75])
    np.testing.assert_allclose(r["ensemble"], [5.0, 5.0])      # both members 10 m off: 10 / 2
    assert choose(r, ["hindcast", "persistence"]) == {"hindcast": "rnn", "persistence": "sts_lstm"}


def _validation_file(root, model, th, rmse, phys, truth, pred, fold, window=None):
    import xarray as xr
    d = root / model
    d.mkdir(exist_ok=True)
    n = len(truth)
    xr.Dataset({"validation_rmse_m": (("mode", "fold"), rmse), "physics_validation_rmse_m": (("mode", "fold"), phys),
                "validation_prediction": (("mode", "validation_window", "lead", "xy"), pred),
                "validation_truth": (("validation_window", "lead", "xy"), truth),
                "validation_window_index": ("validation_window", np.arange(n) if window is None else window),
                "validation_fold_index": ("validation_window", fold)}).to_netcdf(d / f"forecast_th{th}.nc")


def test_the_ensemble_is_scored_on_the_mean_of_its_members_validation_forecasts(tmp_path):
    """Two members wrong by +e and -e: each scores |e| / physics, their mean is exact (ratio 0) and
    is chosen; per fold, the mean of the fold's RMSE ratios. Members of other validation windows:
    an error naming the file set."""
    from leeway.errors import ArtifactError
    from leeway.evaluation.selection import choose, validation_ratios
    from leeway.models.network_ensemble import ensemble_predictions

    rng = np.random.default_rng(5)
    truth, fold = rng.normal(0, 50, (8, 3, 2)), np.repeat([0, 1], 4)
    e = np.concatenate([np.full((1, 4, 3, 2), 3.0), np.full((1, 4, 3, 2), 1.0)], axis=1)     # fold 0: 3 m, fold 1: 1 m
    e = np.concatenate([e, 2 * e])                                                           # persistence: twice
    phys = np.full((2, 2), 4.0)
    for m, sign in (("rnn", 1.0), ("tcn", -1.0)):
        rmse = np.sqrt((e ** 2).reshape(2, 2, -1).mean(-1))
        _validation_file(tmp_path, m, 1, rmse, phys, truth, truth[None] + sign * e, fold)
    r = validation_ratios(tmp_path, ["rnn", "tcn"], [1])
    np.testing.assert_allclose(r["rnn"], [0.5, 1.0])            # mean of 3/4 and 1/4; twice that
    np.testing.assert_allclose(r["ensemble"], [0.0, 0.0], atol=1e-12)
    assert choose(r, ["hindcast", "persistence"]) == {"hindcast": "ensemble", "persistence": "ensemble"}
    a, b = (_predictions(truth + s, truth, fold, np.arange(8)) for s in (2.0, -1.0))
    np.testing.assert_allclose(ensemble_predictions({"rnn": a, "tcn": b}, ["rnn", "tcn"]).prediction.values,
                               truth[None] + 0.5, rtol=1e-6)
    _validation_file(tmp_path, "tcn", 1, phys, phys, truth, truth[None] + e, fold, window=np.arange(8)[::-1])
    with pytest.raises(ArtifactError, match="tcn forecasts other windows than rnn"):
        validation_ratios(tmp_path, ["rnn", "tcn"], [1])


def test_track_bootstrap_means_leave_unobserved_targets_out():
    from leeway.evaluation.bootstrap import Bootstrap

    track = np.array(["a", "a", "b", "b", "c"])
    values = np.array([[1.0, 2.0], [3.0, np.nan], [5.0, 6.0], [7.0, 8.0], [9.0, 10.0]])
    boot = Bootstrap.over_tracks(track, 200, 0.95, [0])
    point, reps = boot.mean(values)
    np.testing.assert_allclose(point, [5.0, 6.5])                    # lead 2 over its four observed targets
    assert np.isfinite(reps).all()
    full, full_reps = boot.mean(np.nan_to_num(values, nan=4.0))
    np.testing.assert_allclose(full, [5.0, 6.0])
    np.testing.assert_array_equal(reps[:, 0], full_reps[:, 0])      # lead 1 untouched by lead 2's gap


def _predictions(pred: np.ndarray, truth: np.ndarray, fold: np.ndarray, start: np.ndarray) -> xr.Dataset:
    W, L = truth.shape[:2]
    return xr.Dataset({"prediction": (("mode", "window", "lead", "xy"), pred[None]),
                       "truth": (("window", "lead", "xy"), truth), "fold_index": ("window", fold),
                       "window_index": ("window", np.arange(W)), "window_start": ("window", start)},
                      coords={"lead": np.arange(1, L + 1) * 1.0},
                      attrs={"seq2seq": 1, "label": "m", "model": "m", "t_h_s": 1.0})


def test_a_target_the_ingest_held_is_not_scored_on_the_lake():
    """A held (not observed) target carrying a large error leaves every figure of the metre scoring
    as it is without that error; scored, it would move them."""
    from leeway.evaluation.drift import score, scorer_for

    rng = np.random.default_rng(3)
    W, L = 40, 3
    fold, start = np.repeat([0, 1], W // 2), np.tile(np.arange(W // 2), 2)
    truth = rng.normal(0, 5, (W, L, 2))
    pred = truth + rng.normal(0, 1, (W, L, 2))
    bad = pred.copy()
    bad[7, 2] += 1000.0                                    # window 7, lead 3: a held fix, far off
    observed = np.ones((W, L), bool)
    observed[7, 2] = False
    scorer = scorer_for(_predictions(pred, truth, fold, start), 5.0, 200, 0.95, [0])
    run = lambda p, obs: score({"m": _predictions(p, truth, fold, start)}, {"m": "learned"}, scorer, ["a", "b"],
                               1.0, ["hindcast"], obs)[("hindcast", "m")]
    clean, held, scored = run(pred, observed), run(bad, observed), run(bad, None)
    np.testing.assert_array_equal(held.rmse, clean.rmse)
    np.testing.assert_array_equal(held.reps, clean.reps)
    np.testing.assert_array_equal(held.mae, clean.mae)
    assert held.all_rmse == clean.all_rmse and held.per_object == clean.per_object
    keep = np.arange(W) != 7
    np.testing.assert_allclose(clean.rmse[2], np.sqrt(np.mean((pred - truth)[keep, 2] ** 2)))
    assert scored.rmse[2] > 50 and scored.per_object["a"]["rmse_m"] > 50
    np.testing.assert_array_equal(scored.rmse[:2], clean.rmse[:2])     # the other leads: untouched


def test_the_headline_per_type_table_is_each_types_own_mean_against_the_rows_baseline():
    """A model better on type a and much worse on type b (whose windows dominate the mean) shows as
    lower on 1 of 2 types at every lead, with each type's own means."""
    from types import SimpleNamespace

    from leeway.evaluation.tracks import per_type_lines

    lead_h = np.arange(1, 25, dtype=float)
    obj = np.array([0, 0, 1])
    model = np.stack([np.full(24, 1.0), np.full(24, 3.0), np.full(24, 20.0)])
    base = np.stack([np.full(24, 2.0), np.full(24, 2.0), np.full(24, 5.0)])
    sep = {("persistence", "tcn"): model, ("persistence", "recent_error"): base}
    rows = [{"baseline": SimpleNamespace(name="recent_error", label="Recent error")} for _ in lead_h]
    lines = per_type_lines(sep, "persistence", "tcn", rows, obj, ["a", "b"], lead_h, {"tcn": "TCN"})
    assert "| a (2) | 2.00 / 2.00 | 2.00 / 2.00 | 2.00 / 2.00 |" in lines
    assert "| b (1) | 20.00 / 5.00 | 20.00 / 5.00 | 20.00 / 5.00 |" in lines
    sep[("persistence", "tcn")] = np.stack([np.full(24, 1.0), np.full(24, 1.0), np.full(24, 20.0)])
    lines = per_type_lines(sep, "persistence", "tcn", rows, obj, ["a", "b"], lead_h, {"tcn": "TCN"})
    assert "| a (2) | 1.00 / 2.00 (lower) | 1.00 / 2.00 (lower) | 1.00 / 2.00 (lower) |" in lines
    assert "lower on 1 of 2 types at 6 h, 1 of 2 types at 12 h, 1 of 2 types at 24 h." in lines[-2]


def test_the_training_report_counts_the_runs_the_budget_ended(tmp_path):
    """A run ends by early stopping when its best epoch plus the patience lies within the epochs its
    fold ran (or the fold stopped before the cap); else the budget ended it, still improving."""
    import xarray as xr

    from leeway.errors import ArtifactError
    from leeway.evaluation.convergence import run_ends, write_training_report

    # fold 0 ran 12 of 40 epochs (stopped), fold 1 ran all 40: mode 0 best at 30 (+8 <= 40: stopped), mode 1 at 35
    best, run = np.array([[4, 30], [4, 35]]), np.array([12, 40])
    np.testing.assert_array_equal(run_ends(best, run, 40, 8), [[True, True], [True, False]])
    np.testing.assert_array_equal(run_ends(np.array([5, 20]), np.array([11, 20]), 20, 6), [[True, False]])
    d = tmp_path / "predictions" / "tcn"
    d.mkdir(parents=True)
    ds = xr.Dataset({"best_epoch": (("mode", "fold"), best), "epochs_run": ("fold", run)},
                    attrs={"max_epochs": 40, "patience": 8})
    ds.to_netcdf(d / "forecast_th3600.nc")
    verdict = write_training_report(tmp_path / "predictions", ["curve_fit", "tcn"], tmp_path / "training.md", "ocean")
    assert verdict.startswith("**1 of 4 training runs were ended by the epoch budget**")
    text = (tmp_path / "training.md").read_text()
    assert "| TCN | forecast_th3600 | 40, 8 | 40 | 17, 35 | 3 of 4 |" in text
    ds.assign(best_epoch=(("mode", "fold"), np.array([[4, 30], [4, 31]]))).to_netcdf(d / "forecast_th3600.nc")
    assert write_training_report(tmp_path / "predictions", ["tcn"], tmp_path / "t.md", "ocean").startswith(
        "Early stopping ended all 4 training runs")
    ds.attrs = {}
    ds.to_netcdf(d / "forecast_th3600.nc")
    with pytest.raises(ArtifactError, match="forecast_th3600.nc: no max_epochs attribute"):
        write_training_report(tmp_path / "predictions", ["tcn"], tmp_path / "t.md", "ocean")
