"""A learned drift model of the pipeline as a forecaster of a new track, strictly causally.

The models are trained on the lake (stage ``train@<model>``, forecast protocol): 1 Hz records,
steps of t_h seconds, leads up to ``l_d t_h`` (100 s at the default t_h = 10 s). A forecast here
is one of their windows built around the new track exactly as the pipeline builds its windows:

1. the fixes (at least ``(l_e - 1) t_h`` plus the velocity window of seconds before the last fix)
   are held on a 1 Hz grid (the last fix before each sample, never an interpolation towards a later
   one), in metres about the last fix; the forcing file gives the wind and current on that grid
   (the past: the analysis) and after the last fix (the forecast, forcing mode ``forcing-forecast``);
2. the Table I features (:func:`leeway.data.features.build_features`, the object's CNN coefficients from
   the pipeline) and the encoder window ending at the last fix (:func:`leeway.data.windows.cut`), with the
   standardisation of the fold that held this object out;
3. the physics of that fold (the leeway law and its recent-error persistence, with the fold's
   fitted coefficients) forecasts every lead, and that fold's network adds its correction
   (:mod:`leeway.models.drift.correction`, :func:`leeway.models.drift.inference.predict_folds`):
   the object's own drift after its training half never entered them.

``--model ensemble``: the ensemble of the networks (every network of ``train.common.models``),
the mean of their forecasts of the window, as the evaluate stage scores it.

The ensemble of trajectories: the prediction plus whole residual trajectories (truth - prediction at every lead)
of the same model's test forecasts on the *other* held-out objects (``data/lake/predictions/<model>``),
drawn with replacement -- the learned model's error on objects it never saw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from leeway.errors import UsageError

WINDOWS, MODELS_DIR, PREDICTIONS = Path("data/lake/windows"), Path("data/lake/models"), Path("data/lake/predictions")
COEFFICIENTS = Path("data/coefficients/object_coefficients.nc")


def _need(path: Path, target: str) -> Path:
    if not path.is_file():
        raise UsageError(f"{path}: not there; `dvc repro {target}` makes it")
    return path


def _field_at(field, t: np.ndarray, lat: float, lon: float) -> tuple[np.ndarray, np.ndarray]:
    """The field's east/north components at times ``t`` (POSIX s) and one position (bilinear, linear in time)."""
    def axis(grid, x):
        if len(grid) == 1:
            return 0, 0, 0.0
        i = int(np.clip(np.searchsorted(grid, x, side="right") - 1, 0, len(grid) - 2))
        return i, i + 1, float(np.clip((x - grid[i]) / (grid[i + 1] - grid[i]), 0, 1))

    y0, y1, wy = axis(field.lat, lat)
    x0, x1, wx = axis(field.lon, lon)
    out = []
    for a in (field.u, field.v):
        s = ((1 - wy) * (1 - wx) * a[:, y0, x0] + (1 - wy) * wx * a[:, y0, x1] + wy * (1 - wx) * a[:, y1, x0]
             + wy * wx * a[:, y1, x1])
        out.append(np.interp(t, field.time, s))
    return out[0], out[1]


def learned_forecast(model: str, object_id: str, fixes: tuple, forcing, duration_s: float, members: int, seed: int,
                     params, objects, t_h: int | None = None, windows_dir=WINDOWS, models_dir=MODELS_DIR,
                     predictions_dir=PREDICTIONS, coefficients=COEFFICIENTS):
    """(times (K,), lat (K, M), lon (K, M), the point forecast (l_d, 2) in metres east/north of the
    last fix, info): the fix and every lead up to ``duration_s``."""
    from leeway.data.features import NUMERIC_FEATURES, build_features
    from leeway.data.lake.ingest import hold_last
    from leeway.data.windows import TRACK_FEATURES, cut, forcing_after_origin
    from leeway.geo import LocalFrame
    from leeway.models.drift import MODELS
    from leeway.models.drift.checkpoint import load_stack
    from leeway.models.drift.correction import (
        decoder_inputs,
        physics_arrays,
        to_wind_frame,
        wind_frame,
        window_dataset,
    )
    from leeway.models.drift.data import FoldData, input_columns
    from leeway.models.drift.inference import predict_folds
    from leeway.models.ensemble import ENSEMBLE
    from leeway.models.ensemble import members as ensemble_members

    if model == ENSEMBLE:
        nets = ensemble_members(params.train.common.models)
        if not nets:
            raise UsageError(f"--model {ENSEMBLE}: the ensemble of the networks needs two of them in "
                             f"train.common.models ({params.train.common.models})")
    elif model not in MODELS or not MODELS[model].neural:
        raise UsageError(f"--model {model!r}: not a neural drift model of the pipeline "
                         f"({[m for m in MODELS if MODELS[m].neural] + [ENSEMBLE]})")
    elif model not in params.train.common.models:
        raise UsageError(f"--model {model}: not trained by this pipeline (train.common.models {params.train.common.models})")
    else:
        nets = [model]
    lake = params.dataset("lake")
    spec = lake.windows
    t_h = int(t_h or max(spec.t_h))
    if t_h not in spec.t_h or "forecast" not in lake.folds.protocols:
        raise UsageError(f"--learned-th {t_h}: the pipeline trains forecast-protocol models at t_h {spec.t_h} s")
    by_id = {o.id: o for o in objects}
    if object_id not in by_id:
        raise UsageError(f"--model {model}: {object_id!r} is not a catalogue object ({sorted(by_id)}; a learned model "
                         "forecasts the objects it was trained around; a new object: --model table)")
    l_e, l_d = spec.encoder_length, spec.decoder_length
    max_s = l_d * t_h
    n_lead = int(round(duration_s / t_h))
    if n_lead < 1 or n_lead > l_d or abs(n_lead * t_h - duration_s) > 1.0:
        raise UsageError(f"--model {model}: forecasts leads of {t_h} s up to {max_s} s (its training); "
                         f"--hours {duration_s / 3600:g} must be a multiple of {t_h} s up to {max_s / 3600:.4g} h")
    t, lat, lon = (np.asarray(a, float) for a in fixes)
    need = (l_e - 1) * t_h + spec.velocity_window_s
    if len(t) < 2 or t[-1] - t[0] < need:
        raise UsageError(f"--model {model}: needs a track of at least {need:g} s before the last fix "
                         f"(encoder {l_e} x {t_h} s and the {spec.velocity_window_s:g} s velocity window); "
                         f"--fix spans {t[-1] - t[0]:g} s")
    weights = {m: _need(Path(models_dir) / m / f"forecast_th{t_h}.npz", f"train@lake-{m}") for m in nets}
    win = _need(Path(windows_dir) / f"forecast_th{t_h}.nc", "windows@lake")
    preds = {m: _need(Path(predictions_dir) / m / f"forecast_th{t_h}.nc", f"train@lake-{m}") for m in nets}
    coef_path = _need(Path(coefficients), "coefficients")
    with xr.open_dataset(win) as w:
        folds = [str(f) for f in w.fold.values]
        ids = [str(o) for o in w.object.values]
        emb, kf = w.embedding.values.astype(np.float32), w.force_factor.values.astype(np.float32)
        law = w.category_law.values[ids.index(object_id)] if "category_law" in w and object_id in ids else None
        if (int(w.attrs["encoder_length"]), int(w.attrs["decoder_length"])) != (l_e, l_d):
            raise UsageError(f"{win}: windows of another encoder/decoder length than params.yaml; `dvc repro`")
    if object_id not in folds:
        raise UsageError(f"--model {model}: no fold held {object_id!r} out in {win} (folds {folds})")
    k = folds.index(object_id)
    dt = float(params.ingest.sample_interval_s)
    t0 = t[-1]
    gaps = np.diff(t)
    if gaps.max() > params.ingest.max_gap_s:
        raise UsageError(f"--fix: a gap of {gaps.max():g} s between fixes (ingest.max_gap_s {params.ingest.max_gap_s:g})")
    # 1 Hz grid ending at the last fix, then l_d t_h seconds of forecast (no positions there)
    start = t0 - np.floor((t0 - t[0]) / dt) * dt
    grid = np.arange(start, t0 + max_s + dt / 2, dt)
    past = grid <= t0 + 1e-9
    frame = LocalFrame(float(lat[-1]), float(lon[-1]), 0.0)
    e, n, _ = frame.to_enu(lat, lon)
    de, dn = np.full(grid.size, np.nan), np.full(grid.size, np.nan)
    de[past], dn[past] = hold_last(grid[past], t, e), hold_last(grid[past], t, n)
    for f in (forcing.wind, forcing.current):
        f.check_covers(grid[0], grid[-1], lat[-1], lon[-1])
    we, wn = _field_at(forcing.wind, grid, lat[-1], lon[-1])
    ce, cn = _field_at(forcing.current, grid, lat[-1], lon[-1])
    tau = grid - grid[0]
    A = {"units": "1", "long_name": "x"}
    obs = xr.Dataset({"wind_east_mps": ("time", we, A), "wind_north_mps": ("time", wn, A),
                      "current_east_mps": ("time", ce, A), "current_north_mps": ("time", cn, A),
                      "drift_east_m": (("time", "object"), de[:, None], A), "drift_north_m": (("time", "object"), dn[:, None], A)},
                     coords={"time": tau, "object": [object_id]})
    with xr.open_dataset(coef_path) as coef:
        feats = build_features(obs, coef.load(), objects, spec.velocity_window_s, spec.velocity_polyorder)
    f = feats.sel(object=object_id)
    stride = int(round(t_h / dt))
    n_past = int(np.flatnonzero(past)[-1])                       # the last fix's grid index
    first = n_past % stride                                     # steps of t_h that end on the last fix
    idx = np.arange(first, grid.size, stride)
    x = np.stack([f[nm].values for nm in NUMERIC_FEATURES], axis=1)[idx]
    y = np.stack([f.drift_east_m.values, f.drift_north_m.values], axis=1)[idx]
    o = int(np.flatnonzero(idx == n_past)[0])                   # origin index at t_h
    _, x_enc, _, _, origin = cut(x[o - l_e + 1: o + l_d + 1], np.nan_to_num(y[o - l_e + 1: o + l_d + 1]), l_e, l_d, "forecast")
    if not np.isfinite(x_enc).all():
        raise UsageError("--fix/--forcing: the encoder window has gaps (non-finite features before the last fix)")
    wind, cur = np.stack([f.wind_east_mps.values, f.wind_north_mps.values], 1), np.stack([f.current_east_mps.values,
                                                                                          f.current_north_mps.values], 1)
    o_full = np.array([n_past])
    forcing_lead, forcing_int = forcing_after_origin(wind, cur, tau, o_full, o_full[:, None] + np.arange(1, l_d + 1) * stride)
    vel0 = np.array([[f.object_vel_east_mps.values[n_past], f.object_vel_north_mps.values[n_past]]], np.float32)
    # the window as every network reads it (the same for each member of the ensemble)
    K = len(folds)
    track_enc = np.nan_to_num(y[o - l_e + 1: o + 1])[None]
    mini = window_dataset(origin.astype(float), track_enc, forcing_lead, forcing_int, float(t_h), law)
    cols = input_columns(NUMERIC_FEATURES + TRACK_FEATURES)
    rot = wind_frame(x_enc[..., cols])
    x_in = to_wind_frame(x_enc[..., cols].astype(np.float32), rot)

    def point_of(m: str) -> np.ndarray:
        """Network ``m``'s forecast of every lead (l_d, 2), metres about the site origin."""
        stats = dict(np.load(weights[m]))
        if "__physics_coef" not in stats or "__correction_weight" not in stats:
            raise UsageError(f"{weights[m]}: weights of an older pipeline (no physics coefficients or correction "
                             f"weights); `dvc repro train@lake-{m}`")
        # the physics this fold's network corrects (the recent-error baseline with the fold's coefficients),
        # then the correction's decoder inputs, exactly as the train stage builds them
        base, r0 = physics_arrays(mini, stats["__physics_coef"])
        dec = np.stack([decoder_inputs(forcing_lead, base[j], r0[j], stats["__x_mean"][j, :4], stats["__x_std"][j, :4],
                                       stats["__lead_scale"][j], float(stats["__r0_scale"][j]), rot) for j in range(K)])
        physics = {"base": base, "scale": stats["__lead_scale"], "coef": stats["__physics_coef"], "r0": r0,
                   "r0_scale": stats["__r0_scale"], "rot": rot}
        data = FoldData("forecast", float(t_h), folds, np.concatenate([x_in, x_in]).astype(np.float32),
                        forcing_lead.astype(np.float32), np.zeros((1, l_d, 2), np.float32), origin.astype(np.float32),
                        np.array([ids.index(object_id)], np.int32), emb, stats["__x_mean"], stats["__x_std"],
                        stats["__y_mean"], stats["__y_std"], [np.array([0])] * K, [np.array([0])] * K, [np.array([0])] * K,
                        kf, vel0, physics=physics, dec=dec)
        graphdef, state = load_stack(m, weights[m], x_in.shape[-1], l_d, K, emb.shape[1], correction=True)
        point = predict_folds(m, graphdef, state, data, idx_list=[np.array([0])] * K)[k][0, 0]   # forcing-forecast mode
        # the correction weighted per lead as the train stage fitted it on validation windows
        phys = base[k, 0, 0].astype(float) + origin[0]
        return phys + stats["__correction_weight"][k, 0][:, None] * (point - phys)

    # the ensemble of the networks: the mean of its members' forecasts, as the evaluate stage scores it
    point = np.mean([point_of(m) for m in nets], axis=0)
    test = []
    for m in nets:
        with xr.open_dataset(preds[m]) as p:
            test.append(p.prediction.values[0].astype(np.float64))
            truth, other = p.truth.values, p.fold_index.values != k
    resid = (truth - np.mean(test, axis=0))[other]                      # (N, l_d, 2)
    rng = np.random.default_rng(seed)
    draw = resid[rng.integers(0, len(resid), members)]                 # (M, l_d, 2)
    disp = point[None] - origin[0][None, None] + draw                   # metres from the last fix
    disp = np.concatenate([np.zeros((members, 1, 2)), disp], axis=1)[:, : n_lead + 1]
    la, lo, _ = frame.to_geodetic(disp[..., 0].T, disp[..., 1].T)
    times = t0 + np.arange(n_lead + 1) * t_h
    info = {"t_h_s": t_h, "fold": object_id, "residuals_from": f"{int(other.sum())} test forecasts of the other objects",
            "point_displacement_end_m": float(np.hypot(*point[n_lead - 1] - origin[0]))}
    return times, np.asarray(la), np.asarray(lo), point - origin[0], info
