"""Stage evaluate: Table IV, lead-time errors with the persistence baseline, figures, metrics, reports/README.md."""

import csv
import io
import json
import logging
from pathlib import Path

import numpy as np

from leeway.drift import MODELS
from leeway.evaluation import fmt, metrics, native_leads, paper_table_iv, persistence, rank_marks, table_iv
from leeway.evaluation.report import write_reports_readme
from leeway.io import atomic_directory, atomic_write_text, read_dataset
from leeway.objects import load_objects
from leeway.params import load_params
from leeway.plots import plot_lead_time, plot_trajectories, save_figure
from leeway.stage import run_stage

WINDOWS = Path("data/windows")
PRED = Path("data/predictions")
REPORTS = Path("reports")
FIGDIR = REPORTS / "figures" / "evaluation"
log = logging.getLogger("leeway.evaluate")
TRAJECTORY_MODELS = ("mm_attention_sts_lstm", "mm_sts_transformer")


def main() -> None:
    p = load_params()
    ev = p.evaluate
    models = list(p.train.common.models)
    protocols, t_hs = list(p.windows.protocols), list(p.windows.t_h)
    objects = {o.id: o.name for o in load_objects()}
    labels = {m: MODELS[m].label for m in MODELS} | {"persistence": "Persistence (constant velocity)"}

    preds = {(m, pr, th): read_dataset(PRED / m / f"{pr}_th{th}.nc", variables=["prediction", "truth", "window_index",
                                                                          "fold_index"], dims=["window", "lead", "xy"])
             for m in models for pr in protocols for th in t_hs}
    track = {}
    if "forecast" in protocols:
        for th in t_hs:
            w = read_dataset(WINDOWS / f"forecast_th{th}.nc", variables=["x_enc", "origin"], dims=["window", "feature"])
            fi = list(w.feature.values)
            prev = w.x_enc.values[:, -2, [fi.index("track_east_rel_m"), fi.index("track_north_rel_m")]]
            track[th] = (w.origin.values + prev, w.origin.values)

    rows = []            # long form: protocol, object, model, t_h_s, lead_s, metrics
    whole = {}           # (protocol, object, model, t_h) -> metrics over the native leads
    lead_curves = {}     # (t_h) -> protocol -> model -> (lead_s, rmse)
    for pr in protocols:
        for th in t_hs:
            sets = {}
            for m in models:
                ds = preds[(m, pr, th)]
                sets[m] = (ds.prediction.values, ds.truth.values, ds.fold_index.values, bool(ds.attrs["seq2seq"]))
            if th in track:
                ds = preds[(models[0], pr, th)]
                w = ds.window_index.values
                prev, origin = track[th]
                sets["persistence"] = (persistence(prev[w], origin[w], ds.sizes["lead"]), ds.truth.values,
                                       ds.fold_index.values, True)
            lead_s = preds[(models[0], pr, th)].lead.values
            for m, (pd_, tr, fold, seq) in sets.items():
                curve = []
                for k, oid in enumerate(preds[(models[0], pr, th)].fold.values):
                    sel = fold == k
                    if not sel.any():
                        continue
                    nat = native_leads(seq, len(lead_s))
                    mt = metrics(pd_[sel][:, nat], tr[sel][:, nat], ev.mape_min_abs_m)
                    whole[(pr, str(oid), m, th)] = mt
                    rows.append((pr, str(oid), m, th, "", mt))
                    for j, ls in enumerate(lead_s):
                        rows.append((pr, str(oid), m, th, ls, metrics(pd_[sel][:, j], tr[sel][:, j], ev.mape_min_abs_m)))
                for j, ls in enumerate(lead_s):
                    mt = metrics(pd_[:, j], tr[:, j], ev.mape_min_abs_m)
                    rows.append((pr, "all", m, th, ls, mt))
                    curve.append(mt["rmse_m"])
                lead_curves.setdefault(th, {}).setdefault(pr, {})[m] = (lead_s, np.array(curve))

    for r in rows:
        bad = [k for k in ("rmse_m", "mae_m") if not np.isfinite(r[5][k])]
        if bad:
            raise ValueError(f"evaluate: non-finite {bad} for {r[:5]}; the predictions hold NaN or Inf")

    # drift_metrics.csv (long form)
    buf = io.StringIO()
    cw = csv.writer(buf, lineterminator="\n")
    cw.writerow(["protocol", "object", "model", "t_h_s", "lead_s", "rmse_m", "mae_m", "mape_pct"])
    for pr, oid, m, th, ls, mt in rows:
        cw.writerow([pr, oid, m, th, "" if ls == "" else f"{float(ls):g}", f"{mt['rmse_m']:.6g}", f"{mt['mae_m']:.6g}",
                     "" if not np.isfinite(mt["mape_pct"]) else f"{mt['mape_pct']:.6g}"])
    atomic_write_text(REPORTS / "drift_metrics.csv", buf.getvalue())

    # Table IV: ours (simulated lake) and the paper's (real lake), never in one column
    obj_list = [(o, objects.get(o, o)) for o in preds[(models[0], protocols[0], t_hs[0])].fold.values.astype(str)]
    mlist = [(m, MODELS[m].label) for m in models]
    guard = (f"MAPE over the east/north components whose true |drift| >= {ev.mape_min_abs_m:g} m. "
             "One-step models (curve fit, RNN, TCN) are scored at lead 1 (t_h ahead), sequence-to-sequence "
             "models over all their leads, as in the paper; the lead-time tables compare at equal lead.")
    parts = ["# Table IV: drift forecasts per held-out object (RMSE and MAE in m, MAPE in %)", "",
             "Bold: best per object and column; italics: second best.", ""]
    for pr in protocols:
        table = {(o, m, th): v for (p_, o, m, th), v in whole.items() if p_ == pr}
        title = ("Ours, `paper` protocol (Algorithm 2 as written; simulated lake)" if pr == "paper"
                 else "Ours, `forecast` protocol (inputs include the observed track; simulated lake)")
        parts.append(table_iv(table, obj_list, mlist, t_hs, title, guard))
    paper = paper_table_iv()
    ptab = {(o, m, th): dict(zip(("rmse_m", "mae_m", "mape_pct"), v)) for (o, m, th), v in paper.items()}
    parts.append(table_iv(ptab, obj_list, mlist, [t for t in (1, 3, 5, 10)],
                          "The paper's Table IV (real lake data, transcribed; not our results)"))
    atomic_write_text(REPORTS / "table_iv.md", "\n".join(parts))

    # lead-time tables
    lt = ["# Error vs lead time (RMSE in m, all held-out objects pooled)", "",
          "Every model at the same lead: one-step models rolled forward (known forcing, their own "
          "predicted positions fed back), sequence-to-sequence models decoded autoregressively, and the "
          "persistence baseline (constant velocity from the last two observed positions). Bold: best "
          "per column; italics: second best.", ""]
    for th in t_hs:
        for pr in protocols:
            curves = lead_curves[th][pr]
            lead_s = next(iter(curves.values()))[0]
            lt += [f"## t_h = {th} s, `{pr}` protocol", "",
                   "| Model | " + " | ".join(f"{float(ls):g} s" for ls in lead_s) + " |",
                   "|---|" + "---|" * len(lead_s)]
            names = list(curves)
            marks = [rank_marks([curves[m][1][j] for m in names]) for j in range(len(lead_s))]
            for i, m in enumerate(names):
                lt.append(f"| {labels[m]} | " + " | ".join(fmt(curves[m][1][j], marks[j][i]) for j in range(len(lead_s))) + " |")
            lt.append("")
    atomic_write_text(REPORTS / "lead_time.md", "\n".join(lt))

    # DVC metrics and plots
    mj = {pr: {f"th{th}": {m: round(float(np.mean([whole[(pr, o, m, th)]["rmse_m"] for o, _ in obj_list
                                                   if (pr, o, m, th) in whole])), 6)
                           for m in list(models) + (["persistence"] if th in track else [])}
               for th in t_hs} for pr in protocols}
    atomic_write_text(REPORTS / "metrics.json", json.dumps({"mean_rmse_m": mj}, indent=1) + "\n")
    buf = io.StringIO()
    cw = csv.writer(buf, lineterminator="\n")
    cw.writerow(["series", "lead_s", "rmse_m"])
    for th in t_hs:
        for pr in protocols:
            for m, (lead_s, r) in lead_curves[th][pr].items():
                for ls, v in zip(lead_s, r):
                    cw.writerow([f"{pr} t_h={th}s {m}", f"{float(ls):g}", f"{v:.6g}"])
    atomic_write_text(REPORTS / "lead_time_rmse.csv", buf.getvalue())

    # figures
    with atomic_directory(FIGDIR) as figdir:
        for th in t_hs:
            save_figure(plot_lead_time(lead_curves[th], th, labels), figdir / f"lead_time_th{th}.png")
            pr = "paper" if "paper" in protocols else protocols[0]
            tracks = {}
            for k, oid in enumerate(obj_list):
                tr = {}
                for m in [m for m in TRAJECTORY_MODELS if m in models]:
                    ds = preds[(m, pr, th)]
                    sel = ds.fold_index.values == k
                    order = np.argsort(ds.origin_time_s.values[sel])
                    tr.setdefault("truth", ds.truth.values[sel][order, -1])
                    tr[m] = ds.prediction.values[sel][order, -1]
                if tr:
                    tracks[oid[0]] = tr
            if tracks:
                lead = float(preds[(models[0], pr, th)].lead.values[-1])
                save_figure(plot_trajectories(tracks, th, labels, objects, lead), figdir / f"trajectories_th{th}.png")
    write_reports_readme(p, REPORTS, whole, obj_list, mlist, t_hs, protocols)
    log.info("Table IV, lead-time tables, %d metric rows, figures for t_h %s", len(rows), t_hs)


if __name__ == "__main__":
    run_stage("evaluate", main)
