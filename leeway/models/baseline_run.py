"""Every baseline of a dataset on its windows -> ``data/<dataset>/baselines/<baseline>/<protocol>_th<t_h>.nc``
(the format of the learned models' predictions, :mod:`leeway.io.predictions`):

* persistence (naive, least squares) and the fitted leeway model (per object kind, or over every
  training window: ``datasets.<name>.baselines.leeway_fit_by``) on every windows file but the
  text ablation's (the same windows);
* current + a fixed wind fraction (``baselines.wind_fraction``; the rule of thumb, no fit), where set;
* each object's own fitted law + the persistence of its recent error (``recent_error_own``; a
  dataset whose folds train on the held-out object's own history, the lake): the recent-error
  baseline fitted on the held-out object's own training windows only, on the main windows sets;
* the ridge correction (:mod:`leeway.models.ridge`): the networks' physics plus a ridge regression
  of its residual on the networks' numeric inputs, on the correction form's windows (the last main
  protocol, ``forecast``, and its new-object variant), its penalty chosen on the networks' validation
  windows;
* a drifter set's physics + its recent error with fitted M2 and inertial harmonics
  (:mod:`leeway.models.harmonic`, ``recent_harmonic``), on the main windows sets;
* OpenDrift's Leeway with each object's category (its own ``opendrift_category`` or its kind's,
  ``opendrift``), on the main windows sets and the new-object variant (not the split studies), run
  once per t_h for the protocols that share their test windows.
"""

from __future__ import annotations

import logging
import shutil
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.windows import TEST
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.io.predictions import predictions_dataset
from leeway.models.baselines import (
    BASELINES,
    EXTERNAL_BASELINES,
    RULE_BASELINES,
    baseline_folds,
    external_baselines,
    recent_error_folds,
    wind_fraction,
)
from leeway.models.harmonic import HARMONIC, HARMONIC_LABEL, harmonic_folds
from leeway.models.ridge import RIDGE, RIDGE_LABEL
from leeway.params import NEW_OBJECT, Params, ParamsError, params_hash

log = logging.getLogger("leeway.models.baselines")
VARS = ["y_out", "origin", "role", "window_object", "window_start", "origin_time_s", "track_enc",
        "forcing_integral", "forcing_lead"]
HARMONIC_VARS = ["x_enc", "window_segment", "segment_origin_lat"]    # the encoder's forcing, each window's latitude
# OpenDrift's virtual sites for a drifter set's forecasts (per-segment frames): 2 deg apart, farther
# than anything drifts in a day; forecasts chunked by day
TRACK_SITES = {"spacing_deg": 2.0, "row": 60, "chunk_s": 86400.0}
# where the held-out object's own early windows train (fold rule own_history): its own law
OWN_LAW = {"recent_error_own": "Object's own fitted law + persistence of its recent error"}


def baseline_names(p: Params, dataset: str) -> list[str]:
    """The baselines a dataset is scored beside, in the order of its tables."""
    d = p.dataset(dataset)
    return list(BASELINES) + (list(RULE_BASELINES) if d.baselines.wind_fraction is not None else []) + \
        list(OWN_LAW) * own_law_runs(p, dataset) + [RIDGE] * ridge_runs(p, dataset) + \
        [HARMONIC] * harmonic_runs(p, dataset) + list(external_baselines(d.baselines.opendrift))


def harmonic_runs(p: Params, dataset: str) -> bool:
    """Whether the dataset is a drifter set at SAR horizons (hours), where tides and inertial
    oscillations are in the residual (a lake's seconds-long windows see neither)."""
    return p.dataset(dataset).source.kind == "trajectories"


def own_law_runs(p: Params, dataset: str) -> bool:
    """Whether the dataset's folds train on the held-out object's own windows (its own history, or its other
    sessions of a campaign), so that its own law can be fitted."""
    return p.dataset(dataset).folds.rule in ("own_history", "leave_sessions_out")


def ridge_runs(p: Params, dataset: str) -> bool:
    """Whether the dataset has the correction form's windows the ridge correction runs on."""
    return p.dataset(dataset).folds.protocols[-1] == "forecast"


def fit_groups(p: Params, dataset: str, ids: list[str]) -> np.ndarray | None:
    """The leeway law's fit groups of a dataset's objects (``baselines.leeway_fit_by``): each object's
    kind index (a planner's table per category), or None (one fit over every training window)."""
    d = p.dataset(dataset)
    if d.baselines.leeway_fit_by != "kind":
        return None
    objects = load_catalogue(d.catalogue, f"datasets.{dataset}.catalogue")
    by_id = {o.id: o for o in objects}
    kinds = sorted({o.kind for o in objects})
    return np.array([kinds.index(by_id[i].kind) for i in ids])


def write_baselines(p: Params, dataset: str, windows_dir: Path, out_dir: Path) -> None:
    from leeway.models.opendrift_leeway import category_names, leeway_forecasts

    d = p.dataset(dataset)
    objects = load_catalogue(d.catalogue, f"datasets.{dataset}.catalogue")
    known = category_names()
    by_kind = {"inflatable": p.opendrift.inflatable, "rigid": p.opendrift.rigid}
    for kind, cat in by_kind.items():
        if cat not in known:
            raise ParamsError(f"params.yaml: opendrift.{kind} = {cat!r}: not an OpenDrift Leeway object category "
                              f"(e.g. {', '.join(list(known)[:4])}; see opendrift/models/OBJECTPROP.DAT)")
    category = {o.id: o.category(by_kind) for o in objects}
    phash = params_hash({"seed": p.seed, "dataset": d.model_dump(), "opendrift": p.opendrift.model_dump(),
                         "val_fraction": p.train.common.val_fraction})
    names = baseline_names(p, dataset)
    combos = [(th, pr) for th, pr in d.combos() if not pr.endswith("_notext")]
    last = d.folds.protocols[-1]
    summary = {}                                   # (name, t_h) -> predictions of the last main protocol, logged
    with ExitStack() as stack:
        opened = {n: stack.enter_context(atomic_directory(out_dir / n)) for n in names}
        loaded = {}
        for th, pr in combos:
            ds = read_dataset(windows_dir / f"{pr}_th{th}.nc", variables=VARS + HARMONIC_VARS * (HARMONIC in names),
                              dims=["window", "fold", "mode"])
            ids = [str(o) for o in ds.object.values]
            if ids != [o.id for o in objects if o.id in ids]:      # the catalogue's, less types without a window
                raise ParamsError(f"{windows_dir}/{pr}_th{th}.nc: objects {ids}, the catalogue has {[o.id for o in objects]}")
            loaded[(th, pr)] = ds
            groups = fit_groups(p, dataset, ids)
            for name, label in BASELINES.items():
                idx, preds, coef = baseline_folds(name, ds, groups)
                terms = "a_d (-), b_d (m/s), a_c (-), b_c (m/s)" + (
                    ", T (s), law (0: these fitted coefficients, 1: each object's category law)"
                    if name == "recent_error" else "")
                dim = "leeway_term" if name == "leeway_fit" else f"{name}_term"
                extra = {} if coef is None else {"coefficient": (("fold", dim), coef, "various", f"{terms} per fold")}
                out = predictions_dataset(name, label, ds, idx, preds, extra, seq2seq=True,
                                          uses_forcing=name == "leeway_fit")
                write_dataset(out, opened[name] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                if pr == last:
                    summary[(name, th)] = out
                if coef is not None:
                    log.info("%s_th%d %s per fold (%s): %s", pr, th, name, terms, np.round(coef, 4).tolist())
            idx = [np.flatnonzero(ds.role.values[k] == TEST) for k in range(ds.sizes["fold"])]
            if d.baselines.wind_fraction is not None:
                wf = wind_fraction(ds, d.baselines.wind_fraction).astype(np.float32)
                out = predictions_dataset("wind_fraction", RULE_BASELINES["wind_fraction"], ds, idx,
                                          [wf[:, i] for i in idx], {}, seq2seq=True, uses_forcing=True)
                write_dataset(out, opened["wind_fraction"] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                if pr == last:
                    summary[("wind_fraction", th)] = out
            if "recent_error_own" in names and pr in d.folds.protocols:
                # the recent-error baseline with every object a fit group of its own
                c, idx_o, preds_o = recent_error_folds(ds, np.arange(len(ids)))
                out = predictions_dataset("recent_error_own", OWN_LAW["recent_error_own"], ds, idx_o, preds_o, {
                    "coefficient": (("fold", "recent_error_own_term"), c, "various",
                                    "a_d (-), b_d (m/s), a_c (-), b_c (m/s), T (s), law (0: fitted, 1: category) per "
                                    "fold, fitted on the held-out object's own training windows")},
                                          seq2seq=True, uses_forcing=True)
                write_dataset(out, opened["recent_error_own"] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                if pr == last:
                    summary[("recent_error_own", th)] = out
                log.info("%s_th%d recent_error_own per fold: %s", pr, th, np.round(c, 4).tolist())
            if HARMONIC in names and pr in d.folds.protocols:
                chosen, idx_h, preds_h = harmonic_folds(ds, groups)
                out = predictions_dataset(HARMONIC, HARMONIC_LABEL, ds, idx_h, preds_h, {
                    "harmonic_lambda": (("fold", "mode"), np.where(np.isfinite(chosen[..., 0]), chosen[..., 0], -1.0),
                                        "1", "ridge penalty of the harmonic amplitudes chosen on the fold's training "
                                        "windows, relative to the mean squared basis entry (-1: no harmonics)"),
                    "mean_decay_s": (("fold", "mode"), np.where(np.isfinite(chosen[..., 1]), chosen[..., 1], 0.0), "s",
                                     "decay time T of the mean residual, chosen there (0: it persists)")},
                                          seq2seq=True, uses_forcing=True)
                write_dataset(out, opened[HARMONIC] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                if pr == last:
                    summary[(HARMONIC, th)] = out
                log.info("%s_th%d %s (lambda, T s) per fold and mode: %s", pr, th, HARMONIC, chosen.tolist())
            if RIDGE in names and pr in (last, NEW_OBJECT):     # the correction form's windows
                out = ridge_predictions(p, dataset, windows_dir / f"{pr}_th{th}.nc", groups)
                write_dataset(out, opened[RIDGE] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                if pr == last:
                    summary[(RIDGE, th)] = out
        sites = TRACK_SITES if d.source.kind == "trajectories" else {}
        for th in d.windows.t_h if d.baselines.opendrift else []:
            done = []      # (windows set, test windows, forecasts): one simulation per distinct test set
            for pr in [q for q in d.folds.protocols + [NEW_OBJECT] if (th, q) in loaded]:
                dd = loaded[(th, pr)]
                idx = [np.flatnonzero(dd.role.values[k] == TEST) for k in range(dd.sizes["fold"])]
                same = [(q, f) for q, i0, f in done if len(i0) == len(idx) and all(
                    np.array_equal(a, b) for a, b in zip(i0, idx)) and np.array_equal(
                    loaded[(th, q)].origin_time_s.values, dd.origin_time_s.values)]
                if same:
                    preds = same[0][1]
                else:
                    every = np.concatenate(idx)
                    ids = [str(o) for o in dd.object.values]
                    cat = [category[ids[j]] for j in dd.window_object.values[every]]
                    fc = leeway_forecasts(dd.origin.values[every].astype(float),
                                          dd.origin_time_s.values[every].astype(float),
                                          dd.forcing_lead.values[every].astype(float), cat, dd.lead.values.astype(float),
                                          float(th), members=d.baselines.opendrift_members,
                                          seed=p.seed + th + 7919 * len(done), progress=True, **sites)
                    preds = np.split(fc.astype(np.float32), np.cumsum([len(i) for i in idx])[:-1], axis=1)
                    done.append((pr, idx, preds))
                out = predictions_dataset("opendrift_leeway", EXTERNAL_BASELINES["opendrift_leeway"], dd, idx, preds, {},
                                          seq2seq=True, uses_forcing=True)
                out.attrs["categories"] = "; ".join(f"{o.id}: {category[o.id]}" for o in objects)
                write_dataset(out, opened["opendrift_leeway"] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                if pr == last:
                    summary[("opendrift_leeway", th)] = out
        for n in names:
            for th in d.windows.t_h:
                o = summary[(n, th)]
                err = np.hypot(*np.moveaxis(o.prediction.values - o.truth.values[None], -1, 0))   # (mode, W, L)
                log.info("%-18s t_h=%d: mean error at the first/last lead, hindcast forcing: %s m; persistence: %s m",
                         n, th, np.round(err[0].mean(0)[[0, -1]], 2).tolist(), np.round(err[-1].mean(0)[[0, -1]], 2).tolist())
    # the folders of baselines this run no longer makes (one switched off): gone, as DVC would remove them
    every = set(BASELINES) | set(RULE_BASELINES) | set(OWN_LAW) | {RIDGE, HARMONIC} | set(EXTERNAL_BASELINES)
    for stale in sorted(n for n in every - set(names) if (out_dir / n).is_dir()):
        shutil.rmtree(out_dir / stale)
        log.info("%s: removed (the %s baseline is not run under these params)", out_dir / stale, stale)


def ridge_predictions(p: Params, dataset: str, wfile: Path, groups: np.ndarray | None):
    """The ridge correction's test forecasts of one forecast-protocol windows file, with its
    penalties and validation figures per fold (:func:`leeway.models.ridge.ridge_folds`)."""
    from leeway.models.drift.data import WINDOW_VARS, load_fold_data
    from leeway.models.ridge import ridge_folds

    ds = read_dataset(wfile, variables=WINDOW_VARS, dims=["window", "fold", "lead"])
    d = load_fold_data(ds, p.train.common.val_fraction, groups)
    r = ridge_folds(d)
    log.info("%s %s: penalty per fold (relative; inf: the physics) %s; validation RMSE / physics' %s", wfile.name,
             RIDGE, r["lambda"].tolist(),
             np.round(r["validation_rmse_m"].mean(axis=1) / r["physics_validation_rmse_m"].mean(axis=1), 3).tolist())
    return predictions_dataset(RIDGE, RIDGE_LABEL, ds, d.test_idx, r["preds"], {
        "ridge_lambda": (("fold", "mode"), np.where(np.isfinite(r["lambda"]), r["lambda"], 0.0), "1",
                         "ridge penalty chosen on the fold's validation windows, relative to the mean squared "
                         "singular value of the training inputs (0 where ridge_corrects is 0)"),
        "ridge_corrects": (("fold", "mode"), np.isfinite(r["lambda"]).astype(np.int8), "1",
                           "1: the ridge correction did best on validation; 0: no correction did, the physics kept"),
        "validation_rmse_m": (("mode", "fold"), r["validation_rmse_m"], "m",
                              "RMSE over the fold's validation windows and leads (the penalty chosen there)"),
        "physics_validation_rmse_m": (("mode", "fold"), r["physics_validation_rmse_m"], "m",
                                      "the physics' RMSE over the same validation windows")},
                               seq2seq=True, uses_forcing=True)
