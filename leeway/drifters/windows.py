"""Table I features per drifter segment and leave-one-type-out windows (paper §III-A, Algorithm 2).

The features are the lake's (:func:`leeway.features.table_i_rows`, the causal least-squares track
velocity of :func:`leeway.features.causal_velocity`), per segment on its own clock (``time_s``
since the segment's first sample) with its type's force factors; the windows are cut by
:func:`leeway.windows.cut` under the ``forecast`` inputs (the observed track up to the origin,
targets relative to the last fix) and carry the forcing after the origin per forcing mode
(:func:`leeway.windows.forcing_after_origin`), so the drift trainers, the baselines and OpenDrift
read them as they read the lake's.  Differences, each for a reason:

* **folds leave one type out**: fold k tests on every window of type k and trains on every window
  of the other types (none of its own);
* a window's forecast origin is a real fix (not a sample filled across a gap);
* ``window_start`` counts on one axis across segments with a gap of l_e + l_d between them, so the
  trainers' validation slice (the last windows of every training type) never shares a sample with
  a training window;
* ``forecast_notext`` is the same windows with the text embedding replaced by zeros: the text
  ablation (a constant input carries no information about the type).

In a drifter set the ``hindcast`` forcing mode is the dataset's forcing product after the origin
(for the synthetic ocean set a *model* of the truth with stated errors), not the truth.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.errors import ParamsError
from leeway.features import NUMERIC_FEATURES, causal_velocity, force_factors, table_i_rows
from leeway.windows import FORCING, FORCING_MODES, INTEGRANDS, TEST, TRACK_FEATURES, TRAIN, cut, forcing_after_origin


def segment_rows(obs: xr.Dataset) -> list[slice]:
    edges = np.concatenate([[0], np.cumsum(obs.rowSize.values)])
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def obs_seconds(obs: xr.Dataset) -> np.ndarray:
    t = obs.time.values
    if np.issubdtype(t.dtype, np.datetime64):
        return (t.astype("datetime64[ns]") - np.datetime64("1970-01-01T00:00:00", "ns")) / np.timedelta64(1, "s")
    return np.asarray(t, float)


def build_drifter_windows(obs: xr.Dataset, types: list, coef: np.ndarray, emb: np.ndarray, t_h: int, l_e: int,
                          l_d: int, protocol: str = "forecast", augment: float = 0.05, seed: int = 0,
                          velocity_window_s: float = 10800.0, velocity_polyorder: int = 1) -> xr.Dataset:
    """Windows of every segment of a ragged observations dataset, folds leaving one type out."""
    if protocol not in ("forecast", "forecast_notext"):
        raise ValueError(f"drifter windows: protocol {protocol!r}; expected forecast or forecast_notext")
    ids = [t.id for t in types]
    dt = float(obs.attrs["sample_interval_s"])
    stride = int(round(t_h / dt))
    if stride < 1 or abs(stride * dt - t_h) > 1e-6:
        raise ParamsError(f"drifters.t_h = {t_h} s is not a whole number of the {dt:g} s grid (drifters.sample_interval_s)")
    k = force_factors(coef[:, 0], coef[:, 0], coef[:, 1], coef[:, 1], np.array([t.air_area_m2 for t in types]),
                      np.array([t.water_area_m2 for t in types]))
    mass = np.array([t.mass_kg for t in types])
    gamma = np.array([t.submersion_rate for t in types])
    t_all = obs_seconds(obs)
    otype = [str(x) for x in obs.object_type.values]
    parts, offset = [], 0
    for s_i, rows in enumerate(segment_rows(obs)):
        j = ids.index(otype[s_i])
        t = t_all[rows]
        y_full = np.stack([obs.east_m.values[rows], obs.north_m.values[rows]], 1)
        wind = np.stack([obs.wind_east_mps.values[rows], obs.wind_north_mps.values[rows]], 1)
        cur = np.stack([obs.current_east_mps.values[rows], obs.current_north_mps.values[rows]], 1)
        vel = np.stack([causal_velocity(y_full[:, c], dt, velocity_window_s, velocity_polyorder) for c in range(2)], 1)
        x_full = table_i_rows(wind, cur, vel, k[j][None], t - t[0], mass[j], gamma[j])
        x, y = x_full[::stride], y_full[::stride]
        if len(x) < l_e + l_d:
            continue
        starts, x_enc, y_dec, y_out, origin = cut(x, y, l_e, l_d, "forecast")
        o_full = (starts + l_e - 1) * stride
        real = obs.real_fix.values[rows][o_full] == 1
        starts, x_enc, y_dec, y_out, origin, o_full = (a[real] for a in (starts, x_enc, y_dec, y_out, origin, o_full))
        if len(starts) == 0:
            continue
        lead_full = o_full[:, None] + np.arange(1, l_d + 1) * stride
        forcing, integral = forcing_after_origin(wind, cur, t, o_full, lead_full)
        q = np.stack([cur, wind], axis=1)
        cum = np.concatenate([np.zeros_like(q[:1]), np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t)[:, None, None], 0)])
        enc_idx = starts[:, None] + np.arange(l_e)
        parts.append({"obj": np.full(len(starts), j), "seg": np.full(len(starts), s_i), "start": starts + offset,
                      "x_enc": x_enc, "y_dec": y_dec, "y_out": y_out, "origin": origin, "forcing": forcing,
                      "integral": integral, "integral_origin": cum[o_full], "elapsed_origin": t[o_full] - t[0],
                      "track": y[enc_idx], "v0": vel[o_full], "t0": t[o_full]})
        offset += len(x) + l_e + l_d
    if not parts:
        raise ParamsError(f"no drifter segment holds a window of drifters.encoder_length + decoder_length = {l_e + l_d} "
                          f"steps at t_h = {t_h} s")
    cat = lambda key, dtype=np.float64: np.concatenate([p[key] for p in parts]).astype(dtype)
    obj, x_enc, y_out = cat("obj", np.int32), cat("x_enc", np.float32), cat("y_out", np.float32)
    present = sorted(set(obj.tolist()))
    if len(present) < 2:
        raise ParamsError(f"drifter windows of only {len(present)} type(s): leave-one-type-out needs two or more")
    role = np.where(obj[None, :] == np.arange(len(ids))[:, None], TEST, TRAIN).astype(np.int8)
    rng = np.random.default_rng([seed, 13, t_h])
    x_aug = (x_enc * (1.0 + rng.uniform(-augment, augment, x_enc.shape))).astype(np.float32)
    F = x_enc.shape[2]
    x_mean, x_std = np.zeros((len(ids), F), np.float32), np.ones((len(ids), F), np.float32)
    y_mean, y_std = np.zeros((len(ids), 2), np.float32), np.ones((len(ids), 2), np.float32)
    for f in range(len(ids)):
        tr = role[f] == TRAIN
        xs = x_enc[tr].reshape(-1, F)
        x_mean[f], sd = xs.mean(0), xs.std(0)
        x_std[f] = np.where(sd > 1e-12, sd, 1.0)
        ys = y_out[tr].reshape(-1, 2)
        y_mean[f], y_std[f] = ys.mean(0), np.maximum(ys.std(0), 1e-6)
    if protocol == "forecast_notext":
        emb = np.zeros_like(emb)
    A = lambda u, n: {"units": u, "long_name": n}
    target = "displacement from the position at the forecast origin"
    seg = cat("seg", np.int32)
    ds = xr.Dataset(
        {
            "x_enc": (("window", "step", "feature"), x_enc, A("various", "encoder inputs X^e (numeric part)")),
            "x_enc_aug": (("window", "step", "feature"), x_aug, A("various", f"X^e with +-{100 * augment:g} % noise")),
            "y_dec": (("window", "lead", "xy"), cat("y_dec", np.float32), A("m", f"teacher-forcing decoder input ({target})")),
            "y_out": (("window", "lead", "xy"), y_out, A("m", f"decoder target ({target})")),
            "y_next": (("window", "xy"), y_out[:, 0], A("m", f"one-step-ahead target ({target})")),
            "forcing_lead": (("window", "mode", "lead", "forcing"), cat("forcing", np.float32),
                             A("m s-1", "wind and current at the lead times, per forcing-forecast mode")),
            "forcing_integral": (("window", "mode", "lead", "integrand", "xy"), cat("integral"),
                                 A("m", "integral since the origin of current, wind, downwind unit vector and their "
                                        "crosswind rotations, per forcing-forecast mode")),
            "integral_origin": (("window", "term", "xy"), cat("integral_origin"),
                                A("m", "int v dtau of current and wind from the segment's first sample to the origin")),
            "elapsed_origin_s": ("window", cat("elapsed_origin"), A("s", "time since the segment's first sample")),
            "track_enc": (("window", "step", "xy"), cat("track", np.float32), A("m", "observed track at the encoder steps")),
            "origin_velocity": (("window", "xy"), cat("v0", np.float32), A("m s-1", "causal velocity at the origin")),
            "origin": (("window", "xy"), cat("origin", np.float32), A("m", "position at the forecast origin (segment frame)")),
            "window_object": ("window", obj, A("1", "index of the window's object type")),
            "window_segment": ("window", seg, A("1", "index of the window's segment (trajectory of the observations)")),
            "window_start": ("window", cat("start", np.int64).astype(np.int32),
                             A("1", "first encoder sample on one axis across segments")),
            "origin_time_s": ("window", cat("t0"), A("s", "forecast origin, seconds since 1970-01-01T00:00:00Z")),
            "role": (("fold", "window"), role, A("1", "1 train, 2 test (the held-out type)")),
            "x_mean": (("fold", "feature"), x_mean, A("various", "encoder input mean of the fold's training windows")),
            "x_std": (("fold", "feature"), x_std, A("various", "encoder input std of the fold's training windows")),
            "y_mean": (("fold", "xy"), y_mean, A("m", "target mean of the fold's training windows")),
            "y_std": (("fold", "xy"), y_std, A("m", "target std of the fold's training windows")),
            "embedding": (("object", "embedding_dim"), emb.astype(np.float32),
                          A("1", "sentence-transformer embedding of the type's description"
                                 + (" (zeros: the text ablation)" if protocol == "forecast_notext" else ""))),
            "force_factor": (("object", "force_term"), k.astype(np.float32),
                             A("N s2 m-2", "1/2 rho C A of air drag, water drag, air lift, water lift")),
            "object_start": (("object", "xy"), np.zeros((len(ids), 2), np.float32), A("m", "unused (forecast inputs)")),
            "type_cd": ("object", coef[:, 0], A("1", "C_D of the type (given or the CNN's)")),
            "type_cl": ("object", coef[:, 1], A("1", "C_L of the type (given or the CNN's)")),
            "segment_origin_lat": ("segment", obs.origin_lat.values, A("degrees_north", "latitude of the segment frame's origin")),
            "segment_origin_lon": ("segment", obs.origin_lon.values, A("degrees_east", "longitude of the segment frame's origin")),
            "segment_track": ("segment", np.array([str(x) for x in obs.track_id.values], dtype=object), A("1", "track of the segment")),
        },
        coords={
            "object": ("object", ids, A("1", "object type")),
            "fold": ("fold", ids, A("1", "held-out object type of the fold")),
            "feature": ("feature", list(NUMERIC_FEATURES) + list(TRACK_FEATURES), A("1", "numeric input name")),
            "mode": ("mode", list(FORCING_MODES), A("1", "forcing-forecast mode after the origin")),
            "forcing": ("forcing", list(FORCING), A("1", "forcing component")),
            "integrand": ("integrand", list(INTEGRANDS), A("1", "integrated quantity")),
            "term": ("term", ["current", "wind"], A("1", "curve-fit regressor")),
            "force_term": ("force_term", ["k_drag_air", "k_drag_water", "k_lift_air", "k_lift_water"], A("1", "force factor")),
            "xy": ("xy", ["east", "north"], A("1", "component")),
            "lead": ("lead", np.arange(1, l_d + 1) * float(t_h), A("s", "lead time after the forecast origin")),
            "step": ("step", np.arange(-l_e + 1, 1) * float(t_h), A("s", "encoder step time relative to the origin")),
            "segment": ("segment", [str(x) for x in obs.trajectory_id.values], A("1", "segment identifier")),
        },
        attrs={"protocol": protocol, "inputs": "forecast", "t_h_s": t_h, "encoder_length": l_e, "decoder_length": l_d,
               "train_fraction": 0.0, "augment": augment, "purge_block": 0, "p": F + emb.shape[1],
               "dataset": "drifters", "folds": "leave one object type out"},
    )
    return ds
