"""The train step (one per model): fit a drift model on every t_h x protocol x fold and write its
weights, training curves, test predictions and figure (stage ``train@<model>``).

Writes ``<models>/<model>/`` (weights per protocol and t_h, training curves) and
``<predictions>/<model>/<protocol>_th<t_h>.nc`` (test predictions in absolute east/north metres for
every fold's held-out windows, with the truth), and ``<figures>/train_<model>.png``.
"""

from __future__ import annotations

import csv
import io
import logging
from pathlib import Path

import numpy as np

from leeway.data.windows import FORCING_MODES
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.io.predictions import predictions_dataset
from leeway.models.drift import MODELS
from leeway.models.drift.data import WINDOW_VARS
from leeway.params import Params, ParamsError, params_hash
from leeway.plots import plot_curve_fit_coefficients, plot_training_curves, save_figure

log = logging.getLogger("leeway.train")


def validation_rmse(data, preds: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(model, physics) RMSE in metres over each fold's validation windows and leads, (mode, fold):
    the figures the learned model is chosen by (never the test fold's)."""
    model, phys = [], []
    bases = physics_of(data, data.val_idx) if data.correction else [np.full_like(pr, np.nan) for pr in preds]
    for i, pr, base in zip(data.val_idx, preds, bases):
        truth = data.absolute(data.y_out[i], i)[None]
        model.append(np.sqrt(np.mean((pr - truth) ** 2, axis=(1, 2, 3))))
        phys.append(np.sqrt(np.mean((base - truth) ** 2, axis=(1, 2, 3))))
    return np.stack(model, axis=1), np.stack(phys, axis=1)


def validation_halves(data) -> list[np.ndarray]:
    """Per fold, over its validation windows: True for the first half in time of each object's."""
    obj, start = data.ds.window_object.values, data.ds.window_start.values
    out = []
    for i in data.val_idx:
        first = np.zeros(len(i), bool)
        for o in np.unique(obj[i]):
            pos = np.flatnonzero(obj[i] == o)
            first[pos[np.argsort(start[i][pos], kind="stable")][: len(pos) // 2]] = True
        out.append(first)
    return out


def physics_of(data, idx_list: list[np.ndarray]) -> list[np.ndarray]:
    """Per fold, the physics forecast (mode, n, l_d, 2) of windows ``idx_list[k]``, absolute metres."""
    return [data.absolute(data.physics["base"][k][:, i], i) for k, i in enumerate(idx_list)]


def train_combo(p: Params, model: str, dataset: str, pr: str, th: int, wfile: Path, cap: int, vcap: int,
                mdir: Path, pdir: Path, phash: str) -> list[list]:
    """Train ``model`` on one windows file (protocol ``pr``, t_h ``th``) on every fold; write its weights
    to ``mdir`` and test predictions to ``pdir``; return its training-curve rows."""
    from leeway.models.baseline_run import fit_groups
    from leeway.models.drift.checkpoint import save_stack
    from leeway.models.drift.data import load_fold_data
    from leeway.models.drift.train import TrainConfig, train_folds
    spec = MODELS[model]
    ds = read_dataset(wfile, variables=WINDOW_VARS, dims=["window", "fold", "lead"])
    d = load_fold_data(ds, p.train.common.val_fraction, fit_groups(p, dataset, [str(o) for o in ds.object.values]))
    cfg = TrainConfig.from_params(p, model, cap, vcap, dataset)
    res = train_folds(model, d, cfg, progress=True, desc=f"{model} {pr} t_h={th}")
    preds = res.predict(d, capacity=cap)
    extra = {"x_mean": d.x_mean, "x_std": d.x_std, "y_mean": d.y_mean, "y_std": d.y_std}
    val_vars = {}
    if d.correction:
        from leeway.models.drift.correction import correction_weights, cross_fitted, weighted
        # the correction's weight per fold, mode and lead, fitted on the validation windows
        val_preds = res.predict(d, capacity=cap, idx_list=d.val_idx)
        val_base = physics_of(d, d.val_idx)
        val_truth = [d.absolute(d.y_out[i], i) for i in d.val_idx]
        weight = correction_weights(val_preds, val_base, val_truth)
        preds = weighted(preds, physics_of(d, d.test_idx), weight)
        extra.update({"physics_coef": d.physics["coef"], "lead_scale": d.physics["scale"],
                      "r0_scale": d.physics["r0_scale"], "correction_weight": weight})
        # the model choice's figure: each half of the validation windows weighted as the other half says
        val_cf = cross_fitted(val_preds, val_base, val_truth, validation_halves(d))
        v_model, v_phys = validation_rmse(d, val_cf)
        log.info("%s %s t_h=%d: the correction's weight per lead (validation; fold mean, %s): %s", model, pr, th,
                 " / ".join(FORCING_MODES), "; ".join(np.array2string(weight.mean(axis=0)[m], precision=2)
                                                      for m in range(weight.shape[1])))
        val_vars = {
            "correction_weight": (("fold", "mode", "lead"), weight, "1",
                                  "weight of the learned correction (forecast = physics + w (network - physics)), "
                                  "fitted on the fold's validation windows"),
            "validation_rmse_m": (("mode", "fold"), v_model, "m",
                                  "RMSE over the fold's validation windows and leads (restored weights; the "
                                  "correction weighted, each half of the windows with the weights fitted on the "
                                  "other half)"),
            "physics_validation_rmse_m": (("mode", "fold"), v_phys, "m",
                                          "the physics' RMSE over the same validation windows"),
            # the validation forecasts themselves (cross-fitted as above): the ensemble of the networks
            # is scored on them (leeway.evaluation.selection)
            "validation_prediction": (("mode", "validation_window", "lead", "xy"),
                                      np.concatenate(val_cf, axis=1).astype(np.float32), "m",
                                      "forecast of the fold's validation windows (absolute east/north; the "
                                      "correction weighted as in validation_rmse_m)"),
            "validation_truth": (("validation_window", "lead", "xy"), np.concatenate(val_truth).astype(np.float32),
                                 "m", "observed drift at the validation windows' leads"),
            "validation_window_index": ("validation_window", np.concatenate(d.val_idx).astype(np.int32), "1",
                                        "index into the windows file"),
            "validation_fold_index": ("validation_window", np.concatenate(
                [np.full(len(i), k, np.int32) for k, i in enumerate(d.val_idx)]), "1",
                "fold whose validation window it is")}
        log.info("%s %s t_h=%d: validation RMSE / physics' %s", model, pr, th,
                 np.round(v_model.mean(axis=1) / v_phys.mean(axis=1), 3).tolist())
    save_stack(res.state, Path(mdir) / f"{pr}_th{th}.npz", extra)
    for m, st in enumerate(res.mode_states or []):      # each forcing mode's own early-stopped weights
        if m:
            save_stack(st, Path(mdir) / f"{pr}_th{th}_{FORCING_MODES[m]}.npz", extra)
    rows = []
    for k, fold in enumerate(d.folds):
        if np.isfinite(res.history["initial_val_loss"][k]):      # epoch 0: the physics
            rows.append([pr, th, fold, 0, "", f"{res.history['initial_val_loss'][k]:.6g}"])
        for e in range(res.epochs_run):
            tl, vl = res.history["train_loss"][e, k], res.history["val_loss"][e, k]
            if np.isfinite(tl):
                rows.append([pr, th, fold, e + 1, f"{tl:.6g}", f"{vl:.6g}"])
    out = predictions_dataset(model, spec.label, d.ds, d.test_idx, preds, {
        "best_epoch": ((("mode", "fold"), res.best_epoch.T.astype(np.int32)) if res.best_epoch.ndim == 2 else
                       ("fold", res.best_epoch.astype(np.int32))) + (
            "1", "epoch of the restored weights (per forcing mode in the correction form; 0: the untrained "
            "correction, the physics)"),
        "epochs_run": ("fold", np.array([int(np.isfinite(res.history["train_loss"][:, k]).sum())
                                         for k in range(len(d.folds))], np.int32),
                       "1", "epochs trained before early stopping"), **val_vars},
                              seq2seq=spec.seq2seq or d.correction,
                              uses_forcing=d.correction or not spec.seq2seq)
    out.attrs.update(max_epochs=cfg.max_epochs, patience=cfg.patience)     # the budget the epochs ran under
    write_dataset(out, Path(pdir) / f"{pr}_th{th}.nc", provenance("train", phash))
    rmse = float(np.sqrt(np.mean((out.prediction.values[-1] - out.truth.values) ** 2)))
    log.info("%s %s t_h=%d: %d epochs of %d (best %s), %.1f s (first epoch incl. compile %.1f s), "
             "%.0f windows/s, test RMSE over all leads (persistence forcing) %.3f m", model, pr, th, res.epochs_run,
             cfg.max_epochs, res.best_epoch.tolist(), res.seconds, res.compile_seconds,
             res.windows_seen / max(res.seconds, 1e-9), rmse)
    return rows


def map_in_processes(fn, tasks: list[tuple], workers: int = 0, cost: list[float] | None = None) -> list:
    """``[fn(*t) for t in tasks]``, the tasks side by side in ``workers`` processes (0: one per CPU
    core; one: in this process). A training run keeps about one core busy, so two windows sets
    train in the time of one on two cores. ``cost`` orders the submissions (largest first) so the
    processes finish together; the results keep the tasks' order, and each task is seeded on its
    own, so the artifacts do not depend on ``workers``. A task's error is raised here, the
    remaining tasks cancelled."""
    import os
    n = min(workers or os.cpu_count() or 1, len(tasks))
    if n <= 1:
        return [fn(*t) for t in tasks]
    import multiprocessing as mp

    from leeway.runtime import configure_process
    order = sorted(range(len(tasks)), key=lambda i: -(cost[i] if cost else 0.0))
    log.info("%d tasks in %d processes", len(tasks), n)
    # a Pool, not a ProcessPoolExecutor: leaving the block on an error terminates the workers
    # (public API), where the executor can only cancel what has not started
    with mp.get_context("spawn").Pool(n, initializer=configure_process) as pool:
        pending = {i: pool.apply_async(fn, tasks[i]) for i in order}      # queued largest first
        out = [pending[i].get() for i in range(len(tasks))]
        pool.close()
        pool.join()
    return out


def train_model(p: Params, model: str, windows_dir: Path, models_dir: Path, predictions_dir: Path,
                figures_dir: Path, dataset: str = "lake") -> None:
    """Train ``model`` on every windows file of the dataset's combos (``datasets.<dataset>``: t_h x
    protocols, the split studies, the text ablation) and write its artifacts."""
    tc = p.train.common
    d = p.dataset(dataset)
    if model not in tc.models:
        raise ParamsError(f"--model {model}: not in train.common.models {tc.models}")
    combos = [(pr, th) for th, pr in d.combos() if d.trains(model, pr)]
    windows_params = {"windows": d.windows.model_dump(), "folds": d.folds.model_dump()}
    spec = MODELS[model]
    if not spec.text:      # the text ablation only differs for models that read text
        combos = [c for c in combos if not c[0].endswith("_notext")]
    files = {c: Path(windows_dir) / f"{c[0]}_th{c[1]}.nc" for c in combos}
    # the curve fit fits here; the networks' worker processes read their own file, so here only
    # what sizes the padding
    light = ["role", "window_object", "window_start"]
    windows = {c: read_dataset(f, variables=light, dims=["window", "fold"], only=True) if spec.neural else
               read_dataset(f, variables=WINDOW_VARS, dims=["window", "fold", "lead"]) for c, f in files.items()}
    section = getattr(p.train, model)
    phash = params_hash({"seed": p.seed, "common": tc.model_dump(), "training": d.training.model_dump(),
                         model: section.model_dump(),
                         "windows": windows_params, "leeway_fit_by": d.baselines.leeway_fit_by})
    curves = io.StringIO()
    cw = csv.writer(curves, lineterminator="\n")
    cw.writerow(["protocol", "t_h_s", "fold", "epoch", "train_loss", "val_loss"])
    with atomic_directory(Path(models_dir) / model) as mdir, atomic_directory(Path(predictions_dir) / model) as pdir:
        if not spec.neural:
            from leeway.models.drift.curve_fit import fit_folds
            fitted = {}
            for (pr, th), ds in windows.items():
                coef, idx, preds = fit_folds(ds, section.terms)
                fitted[(pr, th)] = coef
                terms = list(section.terms)
                np.savez(mdir / f"{pr}_th{th}.npz", coefficients=coef, terms=np.array(terms))
                out = predictions_dataset(model, spec.label, ds, idx, preds, {
                    "coefficient": (("fold", "term", "xy"), coef, "1", "curve-fit coefficients c_1..c_3 "
                                    "(current, wind: -; time: m/s)")}, seq2seq=False, uses_forcing=True)
                out = out.assign_coords(term=("term", terms, {"units": "1", "long_name": "regressor"}))
                write_dataset(out, pdir / f"{pr}_th{th}.nc", provenance("train", phash))
                log.info("%s %s t_h=%d: c (fold 1) = %s", model, pr, th, np.round(coef[0], 4).tolist())
            save_figure(plot_curve_fit_coefficients(fitted, list(section.terms)), Path(figures_dir) / f"train_{model}.png")
        else:
            from leeway.models.drift.data import validation_sizes
            # every windows file padded to the same capacity: one compilation of the training and
            # prediction functions per input shape (paper inputs, forecast inputs) and process, not per file
            cap = max(ds.sizes["window"] for ds in windows.values())
            vcap = max(validation_sizes(ds, tc.val_fraction) for ds in windows.values())
            tasks = [(p, model, dataset, pr, th, files[(pr, th)], cap, vcap, mdir, pdir, phash) for pr, th in combos]
            for rows in map_in_processes(train_combo, tasks, p.train.workers,
                                         cost=[files[c].stat().st_size for c in combos]):
                cw.writerows(rows)
            (mdir / "curves.csv").write_text(curves.getvalue())
            save_figure(plot_training_curves(curves.getvalue(), spec.label), Path(figures_dir) / f"train_{model}.png")

