"""The evaluate step: every learned model beside every baseline, per split, t_h, forcing mode and
lead, with block-bootstrap intervals -> Table IV, lead-time tables, the headline, the split
studies, metrics, figures and the reports' README.md (stage ``evaluate@<dataset>``)."""

from __future__ import annotations

import csv
import io
import json
import logging
from dataclasses import replace
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.windows import FORCING_MODES
from leeway.evaluation import paper_table_iv, table_iv
from leeway.evaluation.convergence import write_training_report
from leeway.evaluation.drift import score, scorer_for, windows_key
from leeway.evaluation.report import write_reports_readme
from leeway.evaluation.selection import choose, selection_lines, validation_ratios
from leeway.evaluation.tables import (
    MODE_TEXT,
    ablation_table,
    finite_or_raise,
    headline_metrics,
    headline_rows,
    headline_table,
    lead_table,
    verdict_summary,
)
from leeway.io import atomic_directory, atomic_write_text, read_dataset
from leeway.models.baseline_run import OWN_LAW, own_law_runs
from leeway.models.baselines import BASELINES, EXTERNAL_BASELINES, OPENDRIFT_OFF, external_baselines
from leeway.models.drift import MODELS
from leeway.models.network_ensemble import ENSEMBLE, ENSEMBLE_LABEL, ensemble_predictions, members
from leeway.models.ridge import RIDGE, RIDGE_LABEL
from leeway.params import NEW_OBJECT, Params
from leeway.plots import plot_lead_time, plot_trajectories, save_figure

log = logging.getLogger("leeway.evaluate")
TRAJECTORY_MODELS = ("mm_attention_sts_lstm", "mm_sts_transformer")
VALIDATION_TEXT = {
    "own_history": "validation windows of the training objects, never the test fold",
    "leave_sessions_out": "the held-out object's windows in campaign sessions the fold neither trains nor tests on; "
                          "the test: its windows in other sessions, never trained on"}
PRED_VARS = ["prediction", "truth", "window_index", "window_start", "fold_index", "origin_time_s"]




def new_object_section(predictions: Path, models: list[str], t_hs: list[int], modes: list[str], scores: dict,
                       kinds: dict, labels: dict, level: float) -> list[str]:
    """The headline's new-object part: the network chosen on the new-object variant's validation (an
    unseen object in unseen sessions, as its test) against the best baseline on its windows, per
    forcing mode, t_h and lead."""
    ratios = validation_ratios(predictions, models, t_hs, NEW_OBJECT)
    chosen = choose(ratios, modes)
    out = ["## A new object (`forecast_new_object`: neither the test object nor its validation object trained on)",
           "", "Fold k trains on the other three objects in the training sessions, stops early and chooses on object "
           "k + 1 in its validation sessions, and is tested on object k in its test session: what the CNN's "
           "coefficients, the object's mass and the text must carry for an object no fold has seen. The same choice "
           "rule; the baselines fit on the same training windows.", "",
           *selection_lines(ratios, chosen, modes, labels), ""]
    for mode in modes:
        for th in t_hs:
            sc = scores[(NEW_OBJECT, th)]
            base = {b: s for (m, b), s in sc.items() if m == mode and kinds.get(b) != "learned"}
            rows, names = [], {}
            if chosen:
                key = f"{chosen[mode]}@{NEW_OBJECT}"
                names[key] = f"{labels[chosen[mode]]} (`{NEW_OBJECT}`, chosen)"
                rows = headline_rows({key: replace(sc[(mode, chosen[mode])], name=key)}, base, level)
            out += [f"### {MODE_TEXT[mode]}, t_h = {th} s, a new object", "", verdict_summary(rows) + ".", "",
                    *headline_table(rows, names), ""]
    return out


def observed_targets(wfile: Path, preds) -> np.ndarray:
    """(W, L) of predictions ``preds``' windows: True where the target is an observed fix (the
    windows' ``target_observed``); a held or filled one is logged and counted, and not scored."""
    w = read_dataset(wfile, variables=["target_observed"], dims=["window", "lead"])
    obs = w.target_observed.values[preds.window_index.values] == 1
    if not obs.all():
        log.info("%s: %d of %d test targets are no observed fix (the ingest held an older one): not scored", wfile.name,
                 int((~obs).sum()), obs.size)
    return obs


def evaluate(p: Params, dataset: str, windows: Path, predictions: Path, baselines: Path, reports: Path,
             profile: str) -> None:
    """Score every forecaster of a dataset scored in metres (the learned models' predictions under
    ``predictions``, the baselines' under ``baselines``; the targets the ingest held or filled, per the
    windows under ``windows``, not scored) and write the reports under ``reports``; ``profile`` names
    the params profile in force (for the reports' README)."""
    d = p.dataset(dataset)
    ev = d.scoring
    models = list(p.train.common.models)
    protocols, t_hs = list(d.folds.protocols), list(d.windows.t_h)
    fp = protocols[-1]                 # the protocol of the correction form (the headline's)
    # the ridge correction (a baseline) corrects the correction form's physics: on fp's windows only
    ridge = [RIDGE] * (fp == "forecast")
    own = list(OWN_LAW) * own_law_runs(p, dataset)     # each object's own law (main protocols)
    external = list(external_baselines(d.baselines.opendrift))
    names = models + list(BASELINES) + own + external
    all_baselines = list(BASELINES) + own + ridge + external
    kinds = {m: "learned" if m != "curve_fit" else "physics fit (baseline)" for m in models} | \
            {b: "baseline" for b in all_baselines}
    labels = {m: MODELS[m].label for m in models} | dict(BASELINES) | dict(EXTERNAL_BASELINES) | \
        {RIDGE: RIDGE_LABEL} | OWN_LAW
    nets = members(models)             # the ensemble's (forecast protocol only)
    if nets:
        kinds[ENSEMBLE], labels[ENSEMBLE] = "learned", ENSEMBLE_LABEL
    on_fp = lambda pr, extra: list(extra) if pr == fp else []
    names_for = lambda pr: (names + on_fp(pr, ridge) if pr in protocols else
                            [n for n in models + list(BASELINES) if d.trains(n, pr)]
                            + (ridge + external) * (pr == NEW_OBJECT))
    combos = [(t, pr) for t, pr in d.combos() if not pr.endswith("_notext")]
    source = lambda n: (baselines if n in all_baselines else predictions) / n
    objects = {o.id: o.name for o in load_catalogue(d.catalogue, f"datasets.{dataset}.catalogue")}
    modes = list(FORCING_MODES)
    new_object = NEW_OBJECT if NEW_OBJECT in d.protocols() else None     # leave_sessions_out's variant
    ensemble_on = lambda pr: [ENSEMBLE] * bool(nets) if pr in (fp, new_object) else []
    names_in = lambda pr: names_for(pr) + ensemble_on(pr)        # every forecaster scored on pr's windows

    scores = {}           # (split, th) -> {(mode, name): Score}
    preds_traj = {}
    for th in sorted(set(t for t, _ in combos)):
        splits = [pr for t, pr in combos if t == th]
        loaded = {pr: {n: read_dataset(source(n) / f"{pr}_th{th}.nc", variables=PRED_VARS,
                                       dims=["mode", "window", "lead"]) for n in names_for(pr)} for pr in splits}
        for pr in (fp, new_object):
            if nets and pr in loaded:
                loaded[pr][ENSEMBLE] = ensemble_predictions(loaded[pr], nets)
        # one bootstrap draw for the splits that share their test windows (paper, forecast): paired
        scorers = {}
        for pr in splits:
            first = next(iter(loaded[pr].values()))
            k = windows_key(first)
            if k not in scorers:
                scorers[k] = scorer_for(first, ev.bootstrap_block_s, ev.bootstrap_samples, ev.confidence,
                                        [p.seed, 17, th, len(scorers)])
            obj_ids = [str(o) for o in first.fold.values]
            scores[(pr, th)] = score(loaded[pr], kinds, scorers[k], obj_ids, ev.mape_min_abs_m, modes,
                                     observed_targets(windows / f"{pr}_th{th}.nc", first))
            finite_or_raise(scores[(pr, th)])
        preds_traj[th] = loaded.get("paper", loaded[splits[0]])
    obj_list = [(o, objects.get(o, o)) for o in obj_ids]
    R = reports

    # drift_metrics.csv (long form)
    buf = io.StringIO()
    cw = csv.writer(buf, lineterminator="\n")
    cw.writerow(["protocol", "mode", "object", "model", "kind", "t_h_s", "lead_s", "rmse_m", "rmse_lo_m", "rmse_hi_m",
                 "mae_m", "mape_pct"])
    for (pr, th), sc in scores.items():
        for (mode, name), s in sc.items():
            for oid, mt in s.per_object.items():
                cw.writerow([pr, mode, oid, name, s.kind, th, "", f"{mt['rmse_m']:.6g}", "", "", f"{mt['mae_m']:.6g}",
                             "" if not np.isfinite(mt["mape_pct"]) else f"{mt['mape_pct']:.6g}"])
                rm, lo, hi = s.per_object_lead[oid]
                ma = s.per_object_mae[oid]
                for j, ls in enumerate(s.lead_s):
                    cw.writerow([pr, mode, oid, name, s.kind, th, f"{float(ls):g}", f"{rm[j]:.6g}", f"{lo[j]:.6g}",
                                 f"{hi[j]:.6g}", f"{ma[j]:.6g}", ""])
            for j, ls in enumerate(s.lead_s):
                cw.writerow([pr, mode, "all", name, s.kind, th, f"{float(ls):g}", f"{s.rmse[j]:.6g}", f"{s.lo[j]:.6g}",
                             f"{s.hi[j]:.6g}", f"{s.mae[j]:.6g}", ""])
    atomic_write_text(R / "drift_metrics.csv", buf.getvalue())

    # Table IV (native leads as the paper; persistence forcing, what is known at the origin)
    guard = (f"MAPE over the east/north components whose true |drift| >= {ev.mape_min_abs_m:g} m. One-step models "
             "(curve fit, RNN, TCN) are scored at lead 1 (t_h ahead), sequence-to-sequence models and the baselines "
             "over all their leads, as in the paper; persistence forcing (what is known at the origin). The "
             "lead-time tables compare every forecaster at equal lead, with intervals.")
    parts = ["# Table IV: drift forecasts per held-out object (RMSE and MAE in m, MAPE in %)", "",
             "Bold: best per object and column; italics: second best (point values; see lead_time.md for "
             "intervals).", ""]
    for pr in protocols:
        mlist = [(n, labels[n]) for n in names_for(pr)]
        table = {(o, n, th): s.per_object[o] for th in t_hs for (mode, n), s in scores[(pr, th)].items()
                 if mode == "persistence" for o in s.per_object}
        title = ("Ours, `paper` protocol (Algorithm 2 as written; simulated lake)" if pr == "paper"
                 else "Ours, `forecast` protocol (inputs include the observed track; simulated lake)")
        parts.append(table_iv(table, obj_list, mlist, t_hs, title, guard))
    paper = paper_table_iv()
    ptab = {(o, m, th): dict(zip(("rmse_m", "mae_m", "mape_pct"), v)) for (o, m, th), v in paper.items()}
    parts.append(table_iv(ptab, obj_list, [(m, MODELS[m].label) for m in models], [1, 3, 5, 10],
                          "The paper's Table IV (real lake data, transcribed; not our results)"))
    atomic_write_text(R / "table_iv.md", "\n".join(parts))

    # lead-time tables
    pct = f"{100 * ev.confidence:g} %"
    lt = ["# Error vs lead time (RMSE in m, all held-out objects pooled)", "",
          f"RMSE [{pct} block-bootstrap interval] at every lead, for every learned model and every baseline. "
          "One-step models are rolled forward on their own predicted motion, sequence-to-sequence models decoded "
          "from the encoder alone (the same forecast in both forcing modes). Bold: best in the column, only where "
          "its paired-bootstrap difference to every other forecaster excludes zero.", ""]
    for th in t_hs:
        for pr in protocols + [new_object] * bool(new_object):
            if (pr, th) not in scores:      # the new-object variant on its own t_h (folds.new_object_t_h)
                continue
            for mode in modes:
                sc = [scores[(pr, th)][(mode, n)] for n in names_in(pr)]
                lt += [f"## t_h = {th} s, `{pr}` protocol, {MODE_TEXT[mode]}", ""] + lead_table(sc, ev.confidence) + [""]
    atomic_write_text(R / "lead_time.md", "\n".join(lt))

    # headline: the one learned model chosen on validation data vs the best baseline (the curve fit,
    # a fitted physics law, among the baselines), per mode, t_h and lead; the per-lead best of every
    # learned model on the test set in a table of its own, labelled optimistic
    ratios = validation_ratios(predictions, models, t_hs, fp)
    chosen = choose(ratios, modes)
    hl = ["# Headline: the learned model chosen on validation data vs the best baseline", "",
          f"One learned model per forcing mode, chosen before the test fold is scored: the `{fp}`-protocol network "
          "(physics plus a learned correction) of lowest validation RMSE relative to the physics', over every t_h "
          f"and fold ({VALIDATION_TEXT.get(d.folds.rule, VALIDATION_TEXT['own_history'])}). At each lead: that model "
          f"and the lowest-RMSE baseline (the curve fit, a fitted physics law, among them), with {pct} block-"
          "bootstrap intervals, and the paired interval of their difference (negative: the learned model is "
          "better)." + (" The ridge correction is a baseline: the same physics corrected by a linear map of the "
                        "networks' inputs, so a network beats it only by learning more than a linear correction."
                        if ridge else "") + ("" if external else " " + OPENDRIFT_OFF.format(dataset=dataset)),
          "", "## The choice", "", *selection_lines(ratios, chosen, modes, labels), ""]
    oracle = ["# The per-lead best learned model on the test set (optimistic)", "",
              "At each lead the lowest-RMSE learned model of either protocol, picked on the test set itself: a "
              "choice made after seeing the answers, so it flatters the learned models. The honest comparison "
              "is headline.md (one model chosen on validation data).", ""]
    summary = {}
    learned_names = {}
    for mode in modes:
        for th in t_hs:
            base = {b: scores[(fp, th)][(mode, b)] for b in ["curve_fit"] * ("curve_fit" in models) + all_baselines}
            rows = []
            if chosen:
                c = chosen[mode]
                key = f"{c}@{fp}"
                learned_names[key] = f"{labels[c]} (`{fp}`, chosen)"
                rows = headline_rows({key: replace(scores[(fp, th)][(mode, c)], name=key)}, base, ev.confidence)
            summary[(mode, th)] = (rows, verdict_summary(rows))
            hl += [f"## {MODE_TEXT[mode]}, t_h = {th} s", "", verdict_summary(rows) + ".", "",
                   *headline_table(rows, learned_names), ""]
            every = {}
            for pr in protocols:
                for m in names_in(pr):
                    if kinds[m] == "learned":
                        every[f"{m}@{pr}"] = replace(scores[(pr, th)][(mode, m)], name=f"{m}@{pr}")
            names_o = {f"{m}@{pr}": f"{labels[m]} (`{pr}`)" for pr in protocols for m in names_in(pr)}
            orows = headline_rows(every, base, ev.confidence) if every else []
            oracle += [f"## {MODE_TEXT[mode]}, t_h = {th} s", "", verdict_summary(orows) + ".", "",
                       *headline_table(orows, names_o), ""]
    if new_object:
        hl += new_object_section(predictions, models, d.t_hs(new_object), modes, scores, kinds, labels, ev.confidence)
    trained = write_training_report(predictions, models, R / "training.md", dataset)
    hl += [f"Training (`reports/{dataset}/training.md`): {trained}", ""]
    atomic_write_text(R / "headline.md", "\n".join(hl))
    atomic_write_text(R / "headline_oracle.md", "\n".join(oracle))

    # split studies of the paper's Table IV
    abl_splits = ["paper"] + list(d.folds.ablations)
    abl_t = [t for t in d.folds.ablation_t_h]
    abl = {(sp, t, n): scores[(sp, t)][("persistence", n)] for sp in abl_splits for t in abl_t if (sp, t) in scores
           for n in models + list(BASELINES) if ("persistence", n) in scores[(sp, t)]}
    ab = ["# How Table IV's numbers can arise: the split, not the model (a study, not our result)", "",
          "RMSE over all leads (m; persistence forcing) and its ratio to the curve fit on the same split. `paper`: the "
          "held-out object's second half in time is the test set (chronological, our reading of the paper). "
          "`paper_random`: its windows split by a seeded coin flip, so overlapping neighbours (sharing 9 of 10 "
          "target steps) sit on both sides. `paper_purged`: the held-out object's windows in "
          f"{d.folds.purge_block} blocks, half of them training at random, and every test window closer than "
          "l_e + l_d steps to a training window dropped. `paper_random_clock`: `paper_random`'s windows and split "
          "exactly, but the networks also read the clock (time since the record's start, which the objects share), "
          "as the paper's inputs do: with it a network can look up where a training neighbour of the held-out "
          "window was at that time." + (
              f" The networks run the split studies only where `folds.ablation_models` names them "
              f"({', '.join(labels[m] for m in d.folds.ablation_models)}); the others are in Table IV."
              if d.folds.ablation_models else ""), "",
          *ablation_table(abl, [s for s in abl_splits if any((s, t) in scores for t in abl_t)],
                          [(n, labels[n]) for n in models + list(BASELINES)
                           if all(d.trains(n, sp) for sp in d.folds.ablations)], abl_t), ""]
    atomic_write_text(R / "ablations.md", "\n".join(ab))

    # DVC metrics and plots
    all_rmse = lambda pr, th, mode: {n: round(scores[(pr, th)][(mode, n)].all_rmse, 6)
                                     for n in names_for(pr) + ensemble_on(pr)}
    mj = {"rmse_all_leads_m": {f"{pr}": {mode: {f"th{th}": all_rmse(pr, th, mode) for th in sorted({t for t, q in combos if q == pr})}
                                           for mode in modes} for pr in dict.fromkeys(q for _, q in combos)},
          "headline": {mode: {f"th{th}": {"learned_better_leads": sum(r["verdict"] == "learned better" for r in summary[(mode, th)][0]),
                                          "baseline_better_leads": sum(r["verdict"] == "baseline better" for r in summary[(mode, th)][0]),
                                          "leads": len(summary[(mode, th)][0])} for th in t_hs} for mode in modes}}
    atomic_write_text(R / "scores.json", json.dumps(mj, indent=1) + "\n")
    # the DVC metrics (dvc.yaml `metrics:`): the headline per forcing mode and t_h
    hm = {mode: {f"th{th}": headline_metrics(summary[(mode, th)][0], "rmse_m") for th in t_hs} for mode in modes}
    atomic_write_text(R.parent / "metrics" / f"{R.name}.json", json.dumps(hm, indent=1) + "\n")
    # DVC plot data: one file per protocol and t_h (persistence forcing), one column (line) per forecaster
    with atomic_directory(R / "lead_time") as pdir:
        for th in t_hs:
            for pr in protocols:
                buf = io.StringIO()
                cw = csv.writer(buf, lineterminator="\n")
                cw.writerow(["lead_s", *names_in(pr)])
                sc = [scores[(pr, th)][("persistence", n)] for n in names_in(pr)]
                for j, ls in enumerate(sc[0].lead_s):
                    cw.writerow([f"{float(ls):g}", *(f"{s.rmse[j]:.6g}" for s in sc)])
                (pdir / f"{pr}_th{th}.csv").write_text(buf.getvalue())

    # figures
    figures = R.parent / "figures" / R.name      # reports/figures/<dataset> (leeway.data.datasets)
    with atomic_directory(figures / "evaluation") as figdir:
        for th in t_hs:
            panels = {(pr, mode): [scores[(pr, th)][(mode, n)] for n in names_in(pr)] for pr in protocols for mode in modes}
            save_figure(plot_lead_time(panels, th), figdir / f"lead_time_th{th}.png")
            loaded = preds_traj[th]
            tracks = {}
            for k, (oid, _) in enumerate(obj_list):
                tr = {}
                for m in [m for m in TRAJECTORY_MODELS if m in models] + external + ["persistence_ls"]:
                    ds = loaded[m]
                    sel = ds.fold_index.values == k
                    order = np.argsort(ds.origin_time_s.values[sel])
                    tr.setdefault("truth", ds.truth.values[sel][order, -1])
                    tr[m] = ds.prediction.values[-1][sel][order, -1]
                tracks[oid] = tr
            lead = float(loaded[names[0]].lead.values[-1])
            save_figure(plot_trajectories(tracks, th, labels, objects, lead), figdir / f"trajectories_th{th}.png")
    write_reports_readme(p, R, figures, scores, summary, learned_names, protocols, t_hs, modes, profile)
    log.info("evaluated %d forecasters on %d split x t_h sets", len(names), len(scores))

