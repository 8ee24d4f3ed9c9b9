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

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.forecast.areas import with_areas
from leeway.forecast.request import RequestError, fld
from leeway.forecast.result import ForecastResult
from leeway.forecast.trajectory_ensemble import field_at
from leeway.leeway_table import LeewayCategory

WINDOWS, MODELS_DIR, PREDICTIONS = Path("data/lake/windows"), Path("data/lake/models"), Path("data/lake/predictions")
COEFFICIENTS = Path("data/coefficients/object_coefficients.nc")


def _need(path: Path, target: str) -> Path:
    if not path.is_file():
        raise RequestError("model", f"{path}: not there; `dvc repro {target}` makes it")
    return path


@dataclass(frozen=True)
class Artifacts:
    """Where the pipeline's lake outputs are (the defaults: a `dvc repro` in the working directory)."""

    windows_dir: Path = WINDOWS
    models_dir: Path = MODELS_DIR
    predictions_dir: Path = PREDICTIONS
    coefficients: Path = COEFFICIENTS


@dataclass(frozen=True)
class Plan:
    """Step 1: what the request asks of the pipeline's models, checked against params and artifacts."""

    model: str
    nets: list                 # the networks whose mean is the forecast (one, or the ensemble's members)
    object_id: str
    t_h: int
    l_e: int
    l_d: int
    n_lead: int                # leads of t_h up to the duration
    weights: dict              # network -> weights .npz
    predictions: dict          # network -> test predictions .nc
    windows: Path
    coefficients: Path
    folds: list                # the windows' folds (held-out object ids)
    ids: list                  # the windows' objects
    embedding: np.ndarray
    force_factor: np.ndarray
    category_law: np.ndarray | None
    fold: int                  # the fold that held this object out


@dataclass(frozen=True)
class Window:
    """Step 2: the new track's window exactly as the pipeline builds its windows."""

    t0: float
    frame: object              # leeway.geo.LocalFrame about the last fix
    origin: np.ndarray         # (1, 2) the last fix, metres about the site origin (the window's frame)
    x_in: np.ndarray           # the encoder inputs in the wind frame
    rot: np.ndarray
    mini: xr.Dataset           # the window as the physics reads it
    forcing_lead: np.ndarray
    vel0: np.ndarray


def plan(model: str, object_id: str, fixes: tuple, duration_s: float, params, objects, t_h: int | None = None,
         artifacts: Artifacts = Artifacts()) -> Plan:
    """Check the model, t_h, object, duration and track against the pipeline, and find its artifacts."""
    from leeway.models.drift import MODELS
    from leeway.models.network_ensemble import ENSEMBLE
    from leeway.models.network_ensemble import members as ensemble_members

    if model == ENSEMBLE:
        nets = ensemble_members(params.train.common.models)
        if not nets:
            raise RequestError("model", f"{fld('model')} {ENSEMBLE}: the ensemble of the networks needs two of them in "
                               f"train.common.models ({params.train.common.models})")
    elif model not in MODELS or not MODELS[model].neural:
        raise RequestError("model", f"{fld('model')} {model!r}: not a neural drift model of the pipeline "
                           f"({[m for m in MODELS if MODELS[m].neural] + [ENSEMBLE]})")
    elif model not in params.train.common.models:
        raise RequestError("model", f"{fld('model')} {model}: not trained by this pipeline (train.common.models "
                           f"{params.train.common.models})")
    else:
        nets = [model]
    lake = params.dataset("lake")
    spec = lake.windows
    t_h = int(t_h or max(spec.t_h))
    if t_h not in spec.t_h or "forecast" not in lake.folds.protocols:
        raise RequestError("learned_th", f"{fld('learned_th')} {t_h}: the pipeline trains forecast-protocol models at "
                           f"t_h {spec.t_h} s")
    # nothing trained is said first: no other refusal would help before `dvc repro`
    a = artifacts
    weights = {m: _need(Path(a.models_dir) / m / f"forecast_th{t_h}.npz", f"train@lake-{m}") for m in nets}
    win = _need(Path(a.windows_dir) / f"forecast_th{t_h}.nc", "windows@lake")
    preds = {m: _need(Path(a.predictions_dir) / m / f"forecast_th{t_h}.nc", f"train@lake-{m}") for m in nets}
    coef_path = _need(Path(a.coefficients), "coefficients")
    by_id = {o.id: o for o in objects}
    if object_id not in by_id:
        raise RequestError("object_id", f"{fld('model')} {model}: {object_id!r} is not a catalogue object "
                           f"({sorted(by_id)}; a learned model forecasts the objects it was trained around; a new "
                           f"object: {fld('model')} table)")
    l_e, l_d = spec.encoder_length, spec.decoder_length
    max_s = l_d * t_h
    n_lead = int(round(duration_s / t_h))
    if n_lead < 1 or n_lead > l_d or abs(n_lead * t_h - duration_s) > 1.0:
        raise RequestError("hours", f"{fld('model')} {model}: forecasts leads of {t_h} s up to {max_s} s (its "
                           f"training); {fld('hours')} {duration_s / 3600:g} must be a multiple of {t_h} s up to "
                           f"{max_s / 3600:.4g} h")
    t = np.asarray(fixes[0], float)
    need = (l_e - 1) * t_h + spec.velocity_window_s
    if len(t) < 2 or t[-1] - t[0] < need:
        raise RequestError("fixes", f"{fld('model')} {model}: needs a track of at least {need:g} s before the last fix "
                           f"(encoder {l_e} x {t_h} s and the {spec.velocity_window_s:g} s velocity window); "
                           f"{fld('fixes')} spans {t[-1] - t[0]:g} s")
    with xr.open_dataset(win) as w:
        folds = [str(f) for f in w.fold.values]
        ids = [str(o) for o in w.object.values]
        emb, kf = w.embedding.values.astype(np.float32), w.force_factor.values.astype(np.float32)
        law = w.category_law.values[ids.index(object_id)] if "category_law" in w and object_id in ids else None
        if (int(w.attrs["encoder_length"]), int(w.attrs["decoder_length"])) != (l_e, l_d):
            raise RequestError("model", f"{win}: windows of another encoder/decoder length than params.yaml; `dvc repro`")
    if object_id not in folds:
        raise RequestError("object_id", f"{fld('model')} {model}: no fold held {object_id!r} out in {win} (folds {folds})")
    return Plan(model, nets, object_id, t_h, l_e, l_d, n_lead, weights, preds, win, coef_path, folds, ids, emb, kf, law,
                folds.index(object_id))


def build_window(pl: Plan, fixes: tuple, forcing, params, objects) -> Window:
    """Steps 1-2 of the module docstring: the track on the 1 Hz grid, the forcing along it, the
    Table I features and the encoder window ending at the last fix, in the networks' wind frame."""
    from leeway.data.features import NUMERIC_FEATURES, build_features
    from leeway.data.lake.ingest import hold_last
    from leeway.data.windows import TRACK_FEATURES, cut, forcing_after_origin
    from leeway.geo import LocalFrame
    from leeway.models.drift.correction import to_wind_frame, wind_frame, window_dataset
    from leeway.models.drift.data import input_columns

    spec = params.dataset("lake").windows
    t_h, l_e, l_d = pl.t_h, pl.l_e, pl.l_d
    max_s = l_d * t_h
    t, lat, lon = (np.asarray(a, float) for a in fixes)
    dt = float(params.ingest.sample_interval_s)
    t0 = t[-1]
    gaps = np.diff(t)
    if gaps.max() > params.ingest.max_gap_s:
        raise RequestError("fixes", f"{fld('fixes')}: a gap of {gaps.max():g} s between fixes (ingest.max_gap_s "
                           f"{params.ingest.max_gap_s:g})")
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
    we, wn = field_at(forcing.wind, grid, lat[-1], lon[-1])
    ce, cn = field_at(forcing.current, grid, lat[-1], lon[-1])
    tau = grid - grid[0]
    A = {"units": "1", "long_name": "x"}
    oid = pl.object_id
    obs = xr.Dataset({"wind_east_mps": ("time", we, A), "wind_north_mps": ("time", wn, A),
                      "current_east_mps": ("time", ce, A), "current_north_mps": ("time", cn, A),
                      "drift_east_m": (("time", "object"), de[:, None], A), "drift_north_m": (("time", "object"), dn[:, None], A)},
                     coords={"time": tau, "object": [oid]})
    with xr.open_dataset(pl.coefficients) as coef:
        feats = build_features(obs, coef.load(), objects, spec.velocity_window_s, spec.velocity_polyorder)
    f = feats.sel(object=oid)
    stride = int(round(t_h / dt))
    n_past = int(np.flatnonzero(past)[-1])                       # the last fix's grid index
    first = n_past % stride                                     # steps of t_h that end on the last fix
    idx = np.arange(first, grid.size, stride)
    x = np.stack([f[nm].values for nm in NUMERIC_FEATURES], axis=1)[idx]
    y = np.stack([f.drift_east_m.values, f.drift_north_m.values], axis=1)[idx]
    o = int(np.flatnonzero(idx == n_past)[0])                   # origin index at t_h
    _, x_enc, _, _, origin = cut(x[o - l_e + 1: o + l_d + 1], np.nan_to_num(y[o - l_e + 1: o + l_d + 1]), l_e, l_d, "forecast")
    if not np.isfinite(x_enc).all():
        raise RequestError("fixes", f"{fld('fixes')}/{fld('forcing')}: the encoder window has gaps (non-finite "
                           "features before the last fix)")
    wind, cur = np.stack([f.wind_east_mps.values, f.wind_north_mps.values], 1), np.stack([f.current_east_mps.values,
                                                                                          f.current_north_mps.values], 1)
    o_full = np.array([n_past])
    forcing_lead, forcing_int = forcing_after_origin(wind, cur, tau, o_full, o_full[:, None] + np.arange(1, l_d + 1) * stride)
    vel0 = np.array([[f.object_vel_east_mps.values[n_past], f.object_vel_north_mps.values[n_past]]], np.float32)
    # the window as every network reads it (the same for each member of the ensemble)
    track_enc = np.nan_to_num(y[o - l_e + 1: o + 1])[None]
    mini = window_dataset(origin.astype(float), track_enc, forcing_lead, forcing_int, float(t_h), pl.category_law)
    cols = input_columns(NUMERIC_FEATURES + TRACK_FEATURES)
    rot = wind_frame(x_enc[..., cols])
    x_in = to_wind_frame(x_enc[..., cols].astype(np.float32), rot)
    return Window(float(t0), frame, origin, x_in, rot, mini, forcing_lead, vel0)


def network_point(pl: Plan, win: Window, m: str) -> np.ndarray:
    """Step 3: network ``m``'s forecast of every lead (l_d, 2), metres about the site origin: the
    physics of the fold that held the object out plus that fold's weighted correction."""
    from leeway.models.drift.checkpoint import load_stack
    from leeway.models.drift.correction import decoder_inputs, physics_arrays
    from leeway.models.drift.data import FoldData
    from leeway.models.drift.inference import predict_folds

    stats = dict(np.load(pl.weights[m]))
    if "__physics_coef" not in stats or "__correction_weight" not in stats:
        raise RequestError("model", f"{pl.weights[m]}: weights of an older pipeline (no physics coefficients or "
                           f"correction weights); `dvc repro train@lake-{m}`")
    K, k, l_d = len(pl.folds), pl.fold, pl.l_d
    # the physics this fold's network corrects (the recent-error baseline with the fold's coefficients),
    # then the correction's decoder inputs, exactly as the train stage builds them
    base, r0 = physics_arrays(win.mini, stats["__physics_coef"])
    dec = np.stack([decoder_inputs(win.forcing_lead, base[j], r0[j], stats["__x_mean"][j, :4], stats["__x_std"][j, :4],
                                   stats["__lead_scale"][j], float(stats["__r0_scale"][j]), win.rot) for j in range(K)])
    physics = {"base": base, "scale": stats["__lead_scale"], "coef": stats["__physics_coef"], "r0": r0,
               "r0_scale": stats["__r0_scale"], "rot": win.rot}
    data = FoldData("forecast", float(pl.t_h), pl.folds, np.concatenate([win.x_in, win.x_in]).astype(np.float32),
                    win.forcing_lead.astype(np.float32), np.zeros((1, l_d, 2), np.float32), win.origin.astype(np.float32),
                    np.array([pl.ids.index(pl.object_id)], np.int32), pl.embedding, stats["__x_mean"], stats["__x_std"],
                    stats["__y_mean"], stats["__y_std"], [np.array([0])] * K, [np.array([0])] * K, [np.array([0])] * K,
                    pl.force_factor, win.vel0, physics=physics, dec=dec)
    graphdef, state = load_stack(m, pl.weights[m], win.x_in.shape[-1], l_d, K, pl.embedding.shape[1], correction=True)
    point = predict_folds(m, graphdef, state, data, idx_list=[np.array([0])] * K)[k][0, 0]   # forcing-forecast mode
    # the correction weighted per lead as the train stage fitted it on validation windows
    phys = base[k, 0, 0].astype(float) + win.origin[0]
    return phys + stats["__correction_weight"][k, 0][:, None] * (point - phys)


def residual_ensemble(pl: Plan, win: Window, point: np.ndarray, members: int, seed: int):
    """Step 4: (times (K,), lat (K, M), lon (K, M), info): the point forecast plus whole residual
    trajectories of the same model's test forecasts on the *other* held-out objects, drawn with
    replacement."""
    test = []
    for m in pl.nets:
        with xr.open_dataset(pl.predictions[m]) as p:
            test.append(p.prediction.values[0].astype(np.float64))
            truth, other = p.truth.values, p.fold_index.values != pl.fold
    resid = (truth - np.mean(test, axis=0))[other]                      # (N, l_d, 2)
    rng = np.random.default_rng(seed)
    draw = resid[rng.integers(0, len(resid), members)]                 # (M, l_d, 2)
    origin = win.origin[0]
    disp = point[None] - origin[None, None] + draw                      # metres from the last fix
    disp = np.concatenate([np.zeros((members, 1, 2)), disp], axis=1)[:, : pl.n_lead + 1]
    la, lo, _ = win.frame.to_geodetic(disp[..., 0].T, disp[..., 1].T)
    times = win.t0 + np.arange(pl.n_lead + 1) * pl.t_h
    info = {"t_h_s": pl.t_h, "fold": pl.object_id, "residuals_from": f"{int(other.sum())} test forecasts of the other objects",
            "point_displacement_end_m": float(np.hypot(*point[pl.n_lead - 1] - origin))}
    return times, np.asarray(la), np.asarray(lo), info


def learned_forecast(model: str, object_id: str, fixes: tuple, forcing, duration_s: float, members: int, seed: int,
                     params, objects, t_h: int | None = None, windows_dir=WINDOWS, models_dir=MODELS_DIR,
                     predictions_dir=PREDICTIONS, coefficients=COEFFICIENTS):
    """(times (K,), lat (K, M), lon (K, M), the point forecast (l_d, 2) in metres east/north of the
    last fix, info): the fix and every lead up to ``duration_s``; the four steps in a row.
    ``--model ensemble``: the mean of its networks' forecasts, as the evaluate stage scores it."""
    pl = plan(model, object_id, fixes, duration_s, params, objects, t_h,
              Artifacts(Path(windows_dir), Path(models_dir), Path(predictions_dir), Path(coefficients)))
    win = build_window(pl, fixes, forcing, params, objects)
    point = np.mean([network_point(pl, win, m) for m in pl.nets], axis=0)
    times, la, lo, info = residual_ensemble(pl, win, point, members, seed)
    return times, la, lo, point - win.origin[0], info


def learned_ensemble(model: str, object_id: str, fixes: tuple, forcing, duration_s: float, settings, params, objects,
                     t_h: int | None = None, artifacts: Artifacts = Artifacts()) -> ForecastResult:
    """A learned drift model of the pipeline as the forecaster, as a :class:`ForecastResult`."""
    if settings.members < 2:
        raise RequestError("members", f"{fld('members')} must be at least 2 (an ensemble)")
    a = artifacts
    times, la, lo, _, info = learned_forecast(model, object_id, fixes, forcing, duration_s, settings.members,
                                              settings.seed, params, objects, t_h, a.windows_dir, a.models_dir,
                                              a.predictions_dir, a.coefficients)
    law = LeewayCategory(f"LEARNED-{model}", f"the pipeline's {model} (fold without {object_id}) plus its residuals on "
                         "the other held-out objects", *([0.0] * 9))
    s = replace(settings, dt_s=float(info["t_h_s"]), wind_error_mps=0.0, current_error_mps=0.0, jibe_per_hour=0.0)
    return with_areas(ForecastResult(law, object_id, times, la, lo, s, forcing, model=model, info=info))
