"""Encoder/decoder windows and leave-one-object-out folds (paper §III-A, Algorithm 2, §IV-B).

Per object the numeric features are down-sampled by ``[::t_h]`` and cut into windows
(Eqs. inseq, outseq, tf):

    X^e_i   = X[i : i + l_e]                          encoder inputs
    Y^out_i = Y[i + l_e : i + l_e + l_d]               decoder targets
    Y^d_i   = [0; Y[i + l_e : i + l_e + l_d - 1]]      teacher forcing, zero start token

giving N' - (l_e + l_d) + 1 windows for a down-sampled series of N' samples.

Protocols:

* ``paper`` -- exactly Algorithm 2: the 15 Table I inputs (+ the 384-d embedding), absolute
  drift targets, a zero start token.  Such a model never sees where the object is.
* ``forecast`` -- what a search planner has: the same inputs plus the observed track up to
  the forecast origin (positions relative to the position at the origin, the last encoder
  step), and targets that are displacements from that position, so the zero start token
  means "here, now".

Fold k holds out object k: it trains on the other objects and on the windows of object k
that end within the first ``train_fraction`` of its series, and tests on its windows that
start after it; windows straddling the boundary are used by neither.  Standardisation
statistics come from each fold's training windows only.  Augmentation: one copy of every
window's numeric inputs with +-``augment`` uniform multiplicative noise (the embedding and
the targets untouched), which doubles any fold's training set.  Everything is stored once
per t_h and protocol; a trainer slices folds with ``role``.

The embedding is stored once per object (``embedding``) rather than repeated in every window
step: p = 399 (paper) = 15 numeric + 384 embedding is assembled at batch time.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.features import NUMERIC_FEATURES

PROTOCOLS = ("paper", "forecast")
TRACK_FEATURES = ("track_east_rel_m", "track_north_rel_m")
UNUSED, TRAIN, TEST = 0, 1, 2


def window_indices(n: int, l_e: int, l_d: int) -> np.ndarray:
    """Start indices of every full window in a series of ``n`` samples."""
    return np.arange(max(0, n - (l_e + l_d) + 1))


def cut(x: np.ndarray, y: np.ndarray, l_e: int, l_d: int, protocol: str):
    """Windows of one down-sampled series: numeric encoder inputs, decoder inputs, targets, origin,
    and the numeric inputs at the decoder steps (for rolling a one-step model forward)."""
    starts = window_indices(len(x), l_e, l_d)
    enc_idx = starts[:, None] + np.arange(l_e)
    out_idx = starts[:, None] + l_e + np.arange(l_d)
    x_enc = x[enc_idx]                                   # (W, l_e, F)
    x_future = x[out_idx]                                # (W, l_d, F) forcing at the lead times
    y_out = y[out_idx]                                   # (W, l_d, 2)
    origin = y[starts + l_e - 1]                         # position at the forecast origin
    if protocol == "forecast":
        track = y[enc_idx] - origin[:, None, :]          # observed track, relative to the origin
        x_enc = np.concatenate([x_enc, track], axis=2)
        y_out = y_out - origin[:, None, :]
    elif protocol != "paper":
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS}")
    y_dec = np.concatenate([np.zeros_like(y_out[:, :1]), y_out[:, :-1]], axis=1)
    return starts, x_enc, y_dec, y_out, origin, x_future


def cumulative_integral(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Trapezoidal int_0^t v dtau along axis 0 (the curve fit's regressors)."""
    inc = 0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None]
    return np.concatenate([np.zeros_like(v[:1]), np.cumsum(inc, axis=0)])


def build_windows(features: xr.Dataset, embeddings: xr.Dataset, t_h: int, l_e: int, l_d: int,
                  protocol: str, train_fraction: float = 0.5, augment: float = 0.05,
                  seed: int = 0) -> xr.Dataset:
    """All windows of every object, their fold roles and per-fold standardisation statistics."""
    if t_h < 1 or l_e < 1 or l_d < 1:
        raise ValueError(f"t_h, l_e and l_d must be >= 1, got {t_h}, {l_e}, {l_d}")
    ids = [str(o) for o in features.object.values]
    emb_ids = [str(o) for o in embeddings.object.values]
    if set(ids) - set(emb_ids):
        raise ValueError(f"no text embedding for objects {sorted(set(ids) - set(emb_ids))}")
    dt = float(np.median(np.diff(features.time.values)))
    stride = int(round(t_h / dt))
    if stride < 1 or abs(stride * dt - t_h) > 1e-6:
        raise ValueError(f"t_h = {t_h} s is not a whole number of {dt:g} s samples")
    time = features.time.values[::stride]
    parts = []
    for j, oid in enumerate(ids):
        f = features.sel(object=oid)
        x = np.stack([f[name].values for name in NUMERIC_FEATURES], axis=1)[::stride]
        y = np.stack([f.drift_east_m.values, f.drift_north_m.values], axis=1)[::stride]
        # int_0^t v_w and int_0^t v_a at the full sampling rate, then sampled like the rest
        t_full = f.time_s.values
        i_cur = cumulative_integral(np.stack([f.current_east_mps.values, f.current_north_mps.values], 1), t_full)
        i_wind = cumulative_integral(np.stack([f.wind_east_mps.values, f.wind_north_mps.values], 1), t_full)
        integ = np.stack([i_cur, i_wind], axis=1)[::stride]        # (N', 2 terms, 2 xy)
        starts, x_enc, y_dec, y_out, origin, x_future = cut(x, y, l_e, l_d, protocol)
        if len(starts) == 0:
            raise ValueError(f"object {oid}: {len(x)} samples at t_h = {t_h} s are fewer than l_e + l_d = {l_e + l_d}")
        half = int(np.floor(train_fraction * len(x)))
        own = np.where(starts + l_e + l_d <= half, TRAIN, np.where(starts >= half, TEST, UNUSED))
        lead_idx = starts[:, None] + l_e - 1 + np.arange(l_d + 1)   # origin, then each lead
        parts.append((j, starts, x_enc, y_dec, y_out, origin, own, x_future, integ[lead_idx],
                      (t_full[::stride] - t_full[0])[lead_idx]))
    obj = np.concatenate([np.full(len(p[1]), p[0]) for p in parts])
    start = np.concatenate([p[1] for p in parts])
    x_enc = np.concatenate([p[2] for p in parts]).astype(np.float32)
    y_dec = np.concatenate([p[3] for p in parts]).astype(np.float32)
    y_out = np.concatenate([p[4] for p in parts]).astype(np.float32)
    origin = np.concatenate([p[5] for p in parts]).astype(np.float32)
    own = np.concatenate([p[6] for p in parts])
    x_future = np.concatenate([p[7] for p in parts]).astype(np.float32)
    integ = np.concatenate([p[8] for p in parts])                      # (W, l_d + 1, 2, 2)
    elapsed = np.concatenate([p[9] for p in parts])                    # (W, l_d + 1)
    role = np.where(obj[None, :] == np.arange(len(ids))[:, None], own[None, :], TRAIN).astype(np.int8)

    rng = np.random.default_rng([seed, 5, t_h])
    x_aug = (x_enc * (1.0 + rng.uniform(-augment, augment, x_enc.shape))).astype(np.float32)

    n_feat = x_enc.shape[2]
    x_mean = np.zeros((len(ids), n_feat), np.float32)
    x_std = np.ones_like(x_mean)
    y_mean = np.zeros((len(ids), 2), np.float32)
    y_std = np.ones_like(y_mean)
    for k in range(len(ids)):
        tr = role[k] == TRAIN
        xs = x_enc[tr].reshape(-1, n_feat)
        x_mean[k], sd = xs.mean(axis=0), xs.std(axis=0)
        x_std[k] = np.where(sd > 1e-12, sd, 1.0)      # constant features (mass, gamma of one object)
        ys = y_out[tr].reshape(-1, 2)
        y_mean[k], y_std[k] = ys.mean(axis=0), np.maximum(ys.std(axis=0), 1e-6)

    feats = list(NUMERIC_FEATURES) + (list(TRACK_FEATURES) if protocol == "forecast" else [])
    emb = embeddings.sel(object=ids).embedding.values.astype(np.float32)
    A = lambda u, n: {"units": u, "long_name": n}  # noqa: E731
    target = "drift" if protocol == "paper" else "displacement from the position at the forecast origin"
    ds = xr.Dataset(
        {
            "x_enc": (("window", "step", "feature"), x_enc, A("various", "encoder inputs X^e (numeric part)")),
            "x_enc_aug": (("window", "step", "feature"), x_aug,
                          A("various", f"X^e with +-{100 * augment:g} % uniform multiplicative noise")),
            "y_dec": (("window", "lead", "xy"), y_dec, A("m", f"teacher-forcing decoder input Y^d ({target})")),
            "y_out": (("window", "lead", "xy"), y_out, A("m", f"decoder target Y^out ({target})")),
            "y_next": (("window", "xy"), y_out[:, 0], A("m", f"one-step-ahead target ({target})")),
            "x_future": (("window", "lead", "feature_numeric"), x_future,
                          A("various", "numeric inputs at the lead times (forcing; for rolling one-step models)")),
            "integral_origin": (("window", "term", "xy"), integ[:, 0],
                                A("m", "int_0^t v dtau of current and wind at the forecast origin")),
            "integral_lead": (("window", "lead", "term", "xy"), integ[:, 1:],
                              A("m", "int_0^t v dtau of current and wind at each lead time")),
            "elapsed_origin_s": ("window", elapsed[:, 0], A("s", "time since the object's first sample at the origin")),
            "elapsed_lead_s": (("window", "lead"), elapsed[:, 1:],
                               A("s", "time since the object's first sample at each lead time")),
            "origin": (("window", "xy"), origin, A("m", "absolute drift at the forecast origin (last encoder step)")),
            "window_object": ("window", obj.astype(np.int32), A("1", "index of the window's object")),
            "window_start": ("window", start.astype(np.int32), A("1", "first encoder sample (down-sampled index)")),
            "origin_time_s": ("window", time[start + l_e - 1], A("s", "time of the forecast origin")),
            "role": (("fold", "window"), role, A("1", "0 unused (straddles the split), 1 train, 2 test")),
            "x_mean": (("fold", "feature"), x_mean, A("various", "encoder input mean of the fold's training windows")),
            "x_std": (("fold", "feature"), x_std, A("various", "encoder input std of the fold's training windows")),
            "y_mean": (("fold", "xy"), y_mean, A("m", "target mean of the fold's training windows")),
            "y_std": (("fold", "xy"), y_std, A("m", "target std of the fold's training windows")),
            "embedding": (("object", "embedding_dim"), emb, A("1", "sentence-transformer embedding of the description")),
        },
        coords={
            "object": ("object", ids, A("1", "object identifier")),
            "fold": ("fold", ids, A("1", "held-out object of the fold")),
            "feature": ("feature", feats, A("1", "numeric input name")),
            "feature_numeric": ("feature_numeric", list(NUMERIC_FEATURES), A("1", "Table I numeric input name")),
            "term": ("term", ["current", "wind"], A("1", "curve-fit regressor: water current or wind")),
            "xy": ("xy", ["east", "north"], A("1", "component")),
            "lead": ("lead", np.arange(1, l_d + 1) * float(t_h), A("s", "lead time after the forecast origin")),
            "step": ("step", np.arange(-l_e + 1, 1) * float(t_h), A("s", "encoder step time relative to the origin")),
        },
        attrs={"protocol": protocol, "t_h_s": t_h, "encoder_length": l_e, "decoder_length": l_d,
               "train_fraction": train_fraction, "augment": augment,
               "p": n_feat + emb.shape[1]},
    )
    return ds
