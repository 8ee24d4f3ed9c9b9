"""Drift evaluation: metrics, Table IV marking, persistence, lead-time alignment (small hand-made sets)."""

import numpy as np
import pytest
import xarray as xr

from leeway.evaluation import metrics, native_leads, paper_table_iv, persistence, rank_marks, table_iv
from leeway.windows import build_windows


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
    from leeway.features import NUMERIC_FEATURES

    n, objs = 120, ["a", "b"]
    time = np.arange(n, dtype=float)
    rng = np.random.default_rng(0)
    data = {name: (("time", "object"), rng.normal(size=(n, 2))) for name in NUMERIC_FEATURES}
    drift = np.stack([np.stack([np.sin(time / 7 + j), 0.3 * time + j], 1) for j in range(2)], axis=1)  # (time, obj, 2)
    data["time_s"] = (("time", "object"), np.repeat(time[:, None], 2, 1))
    data["drift_east_m"] = (("time", "object"), drift[..., 0])
    data["drift_north_m"] = (("time", "object"), drift[..., 1])
    feats = xr.Dataset(data, coords={"time": time, "object": objs})
    emb = xr.Dataset({"embedding": (("object", "embedding_dim"), np.ones((2, 4)))}, coords={"object": objs})
    for protocol in ("paper", "forecast"):
        ds = build_windows(feats, emb, t_h, 4, 3, protocol)
        absolute = ds.y_out.values + (ds.origin.values[:, None] if protocol == "forecast" else 0)
        for w in (0, 7, ds.sizes["window"] - 1):
            j = int(ds.window_object[w])
            t_want = ds.origin_time_s.values[w] + ds.lead.values
            np.testing.assert_allclose(ds.lead.values, t_h * np.arange(1, 4))
            np.testing.assert_allclose(absolute[w], drift[t_want.astype(int), j], atol=1e-5)
