"""Encoder/decoder windows and leave-one-object-out folds (paper §III-A, Algorithm 2, §IV-B).

Per object the numeric features are down-sampled by ``[::t_h]`` and cut into windows
(Eqs. inseq, outseq, tf):

    X^e_i   = X[i : i + l_e]                          encoder inputs
    Y^out_i = Y[i + l_e : i + l_e + l_d]               decoder targets
    Y^d_i   = [0; Y[i + l_e : i + l_e + l_d - 1]]      teacher forcing, zero start token

giving N' - (l_e + l_d) + 1 windows for a down-sampled series of N' samples.  The forecast
origin t0 of a window is its last encoder step; the encoder sees nothing after t0 (the features
are causal, :mod:`leeway.features`).

Splits (``protocol``):

* ``paper`` -- exactly Algorithm 2: the 15 Table I inputs (+ the 384-d embedding), absolute
  drift targets, a zero start token.  Such a model never sees where the object is.
* ``forecast`` -- what a search planner has: the same inputs plus the observed track up to
  the forecast origin (positions relative to the position at the origin), and targets that are
  displacements from that position, so the zero start token means "here, now".
* ``paper_random`` (ablation) -- the ``paper`` inputs, but the held-out object's windows split
  by a seeded coin flip instead of in time: overlapping neighbours (9 of 10 target steps shared)
  land on both sides.  A study of how the paper's Table IV numbers can arise, never our result.
* ``paper_purged`` (ablation) -- the same, with the held-out object's windows cut into
  ``purge_block`` equal blocks of consecutive windows, half of them (at random) training, and
  every test window closer than l_e + l_d steps to a training window dropped: a random split
  without shared samples.

Fold k holds out object k: it trains on the other objects and on part of object k (chronological
splits: the windows that end within its first ``train_fraction``; test: those that start after),
and tests on the rest; windows straddling the boundary are used by neither.  Standardisation
statistics come from each fold's training windows only.  Augmentation: one copy of every
window's numeric inputs with +-``augment`` uniform multiplicative noise (the embedding and the
targets untouched), which doubles any fold's training set.

Forcing after the origin (for the rollouts of one-step models and the baselines) is stored per
**forcing-forecast mode** (``FORCING_MODES``): ``hindcast`` (the observed forcing: a perfect
forecast, always labelled so) and ``persistence`` (the wind and current observed at t0 held).
Nothing else after t0 is stored among the inputs; the rollouts rebuild the forces of their
lead times from the forcing mode and their own predicted motion.

The embedding is stored once per object (``embedding``) rather than repeated in every window
step: p = 399 (paper) = 15 numeric + 384 embedding is assembled at batch time.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.errors import ArtifactError, ParamsError
from leeway.features import NUMERIC_FEATURES

PROTOCOLS = ("paper", "forecast")
ABLATIONS = ("paper_random", "paper_purged")
INPUTS = {"paper": "paper", "forecast": "forecast", "paper_random": "paper", "paper_purged": "paper"}
FORCING_MODES = ("hindcast", "persistence")
FORCING = ("wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")
# quantities whose integrals after the origin the physics baselines and the curve fit use
INTEGRANDS = ("current", "wind", "wind_unit", "wind_cross", "wind_unit_cross")
TRACK_FEATURES = ("track_east_rel_m", "track_north_rel_m")
UNUSED, TRAIN, TEST = 0, 1, 2


def integrands(wind: np.ndarray, current: np.ndarray) -> np.ndarray:
    """(..., 5, 2): current, wind, the downwind unit vector, and both rotated 90 deg clockwise
    (crosswind to the right of downwind) -- the terms of a leeway model."""
    speed = np.hypot(wind[..., 0], wind[..., 1])[..., None]
    unit = np.where(speed > 1e-9, wind / np.maximum(speed, 1e-9), 0.0)
    right = lambda v: np.stack([v[..., 1], -v[..., 0]], axis=-1)
    return np.stack([current, wind, unit, right(wind), right(unit)], axis=-2)


def own_roles(starts: np.ndarray, n: int, l_e: int, l_d: int, protocol: str, train_fraction: float,
              rng: np.random.Generator, purge_block: int) -> np.ndarray:
    """Roles (UNUSED / TRAIN / TEST) of the held-out object's own windows under a split."""
    span = l_e + l_d
    if protocol in PROTOCOLS:
        half = int(np.floor(train_fraction * n))
        return np.where(starts + span <= half, TRAIN, np.where(starts >= half, TEST, UNUSED))
    if protocol == "paper_random":
        return np.where(rng.random(len(starts)) < train_fraction, TRAIN, TEST)
    if protocol == "paper_purged":
        block = np.arange(len(starts)) * purge_block // len(starts)
        n_train = int(round(train_fraction * purge_block))
        if not 0 < n_train < purge_block:
            raise ParamsError(f"windows.purge_block = {purge_block} blocks cannot be split {train_fraction:g} "
                             "train / test with both sides non-empty; expected >= 2")
        train_block = np.isin(np.arange(purge_block), rng.permutation(purge_block)[:n_train])
        role = np.where(train_block[block], TRAIN, TEST)
        tr = starts[role == TRAIN]
        if len(tr):
            near = np.abs(starts[:, None] - tr[None, :]).min(axis=1) < span
            role = np.where((role == TEST) & near, UNUSED, role)
        return role
    raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS + ABLATIONS}")


def window_indices(n: int, l_e: int, l_d: int) -> np.ndarray:
    """Start indices of every full window in a series of ``n`` samples."""
    return np.arange(max(0, n - (l_e + l_d) + 1))


def cut(x: np.ndarray, y: np.ndarray, l_e: int, l_d: int, protocol: str):
    """Windows of one down-sampled series: start indices, numeric encoder inputs, decoder inputs,
    targets and the position at the origin.  Nothing after the origin enters the inputs."""
    inputs = INPUTS.get(protocol)
    if inputs is None:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS + ABLATIONS}")
    starts = window_indices(len(x), l_e, l_d)
    enc_idx = starts[:, None] + np.arange(l_e)
    out_idx = starts[:, None] + l_e + np.arange(l_d)
    x_enc = x[enc_idx]                                   # (W, l_e, F)
    y_out = y[out_idx]                                   # (W, l_d, 2)
    origin = y[starts + l_e - 1]                         # position at the forecast origin
    if inputs == "forecast":
        track = y[enc_idx] - origin[:, None, :]          # observed track, relative to the origin
        x_enc = np.concatenate([x_enc, track], axis=2)
        y_out = y_out - origin[:, None, :]
    y_dec = np.concatenate([np.zeros_like(y_out[:, :1]), y_out[:, :-1]], axis=1)
    return starts, x_enc, y_dec, y_out, origin


def forcing_after_origin(wind: np.ndarray, current: np.ndarray, t: np.ndarray, origin_idx: np.ndarray,
                         lead_idx: np.ndarray):
    """Forcing at the lead times and its integrals since the origin, per forcing-forecast mode.

    Full-rate series ``wind``, ``current`` (N, 2) at times ``t`` (N,); ``origin_idx`` (W,) and
    ``lead_idx`` (W, L) full-rate indices.  Returns ``forcing`` (W, mode, L, 4) and ``integral``
    (W, mode, L, 5, 2) [m]: ``hindcast`` from the observed series (trapezoidal), ``persistence``
    from the values at the origin held.
    """
    q = integrands(wind, current)                                     # (N, 5, 2)
    inc = 0.5 * (q[1:] + q[:-1]) * np.diff(t)[:, None, None]
    cum = np.concatenate([np.zeros_like(q[:1]), np.cumsum(inc, axis=0)])
    tau = t[lead_idx] - t[origin_idx][:, None]                        # (W, L)
    hind_int = cum[lead_idx] - cum[origin_idx][:, None]
    pers_int = q[origin_idx][:, None] * tau[:, :, None, None]
    f = np.concatenate([wind, current], axis=1)                       # (N, 4)
    hind_f = f[lead_idx]
    pers_f = np.broadcast_to(f[origin_idx][:, None], hind_f.shape)
    return np.stack([hind_f, pers_f], axis=1), np.stack([hind_int, pers_int], axis=1)


def build_windows(features: xr.Dataset, embeddings: xr.Dataset, t_h: int, l_e: int, l_d: int,
                  protocol: str, train_fraction: float = 0.5, augment: float = 0.05,
                  seed: int = 0, purge_block: int = 40) -> xr.Dataset:
    """All windows of every object, their fold roles and per-fold standardisation statistics."""
    if t_h < 1 or l_e < 1 or l_d < 1:
        raise ParamsError(f"windows: t_h, l_e and l_d must be >= 1, got {t_h}, {l_e}, {l_d}")
    if protocol not in INPUTS:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS + ABLATIONS}")
    ids = [str(o) for o in features.object.values]
    emb_ids = [str(o) for o in embeddings.object.values]
    if set(ids) - set(emb_ids):
        raise ArtifactError(f"no text embedding for objects {sorted(set(ids) - set(emb_ids))}")
    dt = float(np.median(np.diff(features.time.values)))
    stride = int(round(t_h / dt))
    if stride < 1 or abs(stride * dt - t_h) > 1e-6:
        raise ParamsError(f"windows.t_h = {t_h} s is not a whole number of the features' {dt:g} s samples")
    time = features.time.values[::stride]
    parts = []
    for j, oid in enumerate(ids):
        f = features.sel(object=oid)
        x = np.stack([f[name].values for name in NUMERIC_FEATURES], axis=1)[::stride]
        y_full = np.stack([f.drift_east_m.values, f.drift_north_m.values], axis=1)
        y = y_full[::stride]
        t_full = features.time.values.astype(float)
        wind = np.stack([f.wind_east_mps.values, f.wind_north_mps.values], 1)
        cur = np.stack([f.current_east_mps.values, f.current_north_mps.values], 1)
        vel = np.stack([f.object_vel_east_mps.values, f.object_vel_north_mps.values], 1)
        starts, x_enc, y_dec, y_out, origin = cut(x, y, l_e, l_d, protocol)
        if len(starts) == 0:
            raise ParamsError(f"object {oid}: {len(x)} samples at windows.t_h = {t_h} s are fewer than "
                              f"windows.encoder_length + decoder_length = {l_e + l_d}")
        o_full = (starts + l_e - 1) * stride                                  # origin, full-rate index
        lead_full = o_full[:, None] + np.arange(1, l_d + 1) * stride
        forcing, integral = forcing_after_origin(wind, cur, t_full, o_full, lead_full)
        # int_{first sample}^{t0} of current and wind (the paper-protocol curve fit's regressors)
        q = integrands(wind, cur)[:, :2]
        cum = np.concatenate([np.zeros_like(q[:1]), np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t_full)[:, None, None], 0)])
        rng = np.random.default_rng([seed, 11, t_h, j, list(INPUTS).index(protocol)])
        own = own_roles(starts, len(x), l_e, l_d, protocol, train_fraction, rng, purge_block)
        enc_idx = starts[:, None] + np.arange(l_e)
        parts.append({"obj": np.full(len(starts), j), "start": starts, "x_enc": x_enc, "y_dec": y_dec,
                      "y_out": y_out, "origin": origin, "own": own, "forcing": forcing, "integral": integral,
                      "integral_origin": cum[o_full], "elapsed_origin": t_full[o_full] - t_full[0],
                      "track": y[enc_idx], "v0": vel[o_full]})
    cat = lambda k, dtype=None: np.concatenate([p[k] for p in parts]).astype(dtype or np.float64)
    obj, start, own = cat("obj", np.int32), cat("start", np.int64), cat("own", np.int8)
    x_enc, y_dec, y_out = cat("x_enc", np.float32), cat("y_dec", np.float32), cat("y_out", np.float32)
    origin = cat("origin", np.float32)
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

    inputs = INPUTS[protocol]
    feats = list(NUMERIC_FEATURES) + (list(TRACK_FEATURES) if inputs == "forecast" else [])
    emb = embeddings.sel(object=ids).embedding.values.astype(np.float32)
    A = lambda u, n: {"units": u, "long_name": n}
    target = "drift" if inputs == "paper" else "displacement from the position at the forecast origin"
    first = np.stack([features.drift_east_m.values[0], features.drift_north_m.values[0]], axis=1)
    ds = xr.Dataset(
        {
            "x_enc": (("window", "step", "feature"), x_enc, A("various", "encoder inputs X^e (numeric part)")),
            "x_enc_aug": (("window", "step", "feature"), x_aug,
                          A("various", f"X^e with +-{100 * augment:g} % uniform multiplicative noise")),
            "y_dec": (("window", "lead", "xy"), y_dec, A("m", f"teacher-forcing decoder input Y^d ({target})")),
            "y_out": (("window", "lead", "xy"), y_out, A("m", f"decoder target Y^out ({target})")),
            "y_next": (("window", "xy"), y_out[:, 0], A("m", f"one-step-ahead target ({target})")),
            "forcing_lead": (("window", "mode", "lead", "forcing"), cat("forcing", np.float32),
                             A("m s-1", "wind and current at the lead times, per forcing-forecast mode")),
            "forcing_integral": (("window", "mode", "lead", "integrand", "xy"), cat("integral"),
                                 A("m", "integral since the origin of current, wind, downwind unit vector and "
                                        "their crosswind rotations, per forcing-forecast mode")),
            "integral_origin": (("window", "term", "xy"), cat("integral_origin"),
                                A("m", "int v dtau of current and wind from the object's first sample to the origin")),
            "elapsed_origin_s": ("window", cat("elapsed_origin"), A("s", "time since the object's first sample at the origin")),
            "track_enc": (("window", "step", "xy"), cat("track", np.float32),
                          A("m", "observed absolute drift at the encoder steps (fixes <= origin)")),
            "origin_velocity": (("window", "xy"), cat("v0", np.float32),
                                A("m s-1", "causal velocity estimate at the origin (features)")),
            "origin": (("window", "xy"), origin, A("m", "absolute drift at the forecast origin (last encoder step)")),
            "window_object": ("window", obj, A("1", "index of the window's object")),
            "window_start": ("window", start.astype(np.int32), A("1", "first encoder sample (down-sampled index)")),
            "origin_time_s": ("window", time[start + l_e - 1], A("s", "time of the forecast origin")),
            "role": (("fold", "window"), role, A("1", "0 unused (straddles the split), 1 train, 2 test")),
            "x_mean": (("fold", "feature"), x_mean, A("various", "encoder input mean of the fold's training windows")),
            "x_std": (("fold", "feature"), x_std, A("various", "encoder input std of the fold's training windows")),
            "y_mean": (("fold", "xy"), y_mean, A("m", "target mean of the fold's training windows")),
            "y_std": (("fold", "xy"), y_std, A("m", "target std of the fold's training windows")),
            "embedding": (("object", "embedding_dim"), emb, A("1", "sentence-transformer embedding of the description")),
            "force_factor": (("object", "force_term"), features.force_factor.sel(object=ids).values.astype(np.float32),
                             A("N s2 m-2", "1/2 rho C A of air drag, water drag, air lift, water lift")),
            "object_start": (("object", "xy"), first.astype(np.float32), A("m", "absolute drift at the object's first sample")),
        },
        coords={
            "object": ("object", ids, A("1", "object identifier")),
            "fold": ("fold", ids, A("1", "held-out object of the fold")),
            "feature": ("feature", feats, A("1", "numeric input name")),
            "mode": ("mode", list(FORCING_MODES), A("1", "forcing-forecast mode after the origin")),
            "forcing": ("forcing", list(FORCING), A("1", "forcing component")),
            "integrand": ("integrand", list(INTEGRANDS), A("1", "integrated quantity")),
            "term": ("term", ["current", "wind"], A("1", "curve-fit regressor: water current or wind")),
            "force_term": ("force_term", list(features.force_term.values), A("1", "force factor")),
            "xy": ("xy", ["east", "north"], A("1", "component")),
            "lead": ("lead", np.arange(1, l_d + 1) * float(t_h), A("s", "lead time after the forecast origin")),
            "step": ("step", np.arange(-l_e + 1, 1) * float(t_h), A("s", "encoder step time relative to the origin")),
        },
        attrs={"protocol": protocol, "inputs": inputs, "t_h_s": t_h, "encoder_length": l_e, "decoder_length": l_d,
               "train_fraction": train_fraction, "augment": augment, "purge_block": purge_block,
               "p": n_feat + emb.shape[1]},
    )
    return ds
