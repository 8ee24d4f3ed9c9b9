"""Stage evaluate_drifters: separation (km) and Liu-Weisberg skill per lead for every learned model
(with and without the text embedding) and every baseline on the drifter set, track-bootstrap
intervals, the headline (at which leads a learned model beats the best baseline), the text
ablation, and the persistence-vs-physics sanity check -> ``reports/drifters/``."""

import argparse
import csv
import io
import json
import logging
from pathlib import Path

import numpy as np

from leeway.drift import MODELS
from leeway.drifters.evaluate import liu_weisberg, mean_with_interval, path_length_km, separation_km, track_bootstrap
from leeway.io import atomic_write_text, read_dataset
from leeway.params import load_params
from leeway.plots import save_figure
from leeway.stage import run_stage

log = logging.getLogger("leeway.drifters")
BASELINES = {"persistence_naive": "Persistence, last 2 fixes", "persistence_ls": "Persistence, least-squares velocity",
             "leeway_fit": "Leeway model, fitted on the other types", "wind_fraction": "Current + fixed wind fraction",
             "opendrift_leeway": "OpenDrift Leeway (type's category)"}
MODES = {"hindcast": "the dataset's forcing product after the origin (synthetic set: a model with stated errors)",
         "persistence": "the forcing at the origin held"}
SHOW_H = [1, 2, 3, 6, 9, 12, 18, 24]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--windows", type=Path, default=Path("data/drifters/windows"))
    ap.add_argument("--predictions", type=Path, default=Path("data/drifters/predictions"))
    ap.add_argument("--reports", type=Path, default=Path("reports/drifters"))
    ap.add_argument("--figure", type=Path, default=Path("reports/figures/drifters_lead_time.png"))
    args = ap.parse_args()
    p = load_params()
    d = p.drifters
    R = args.reports
    R.mkdir(parents=True, exist_ok=True)
    rows = io.StringIO()
    cw = csv.writer(rows, lineterminator="\n")
    cw.writerow(["t_h_s", "mode", "forecaster", "kind", "lead_h", "sep_km", "sep_lo_km", "sep_hi_km",
                 "skill", "skill_lo", "skill_hi", "n_forecasts"])
    lines = ["# Drifter set: separation and skill vs lead (leave one type out)", "",
             f"Dataset `{d.raw_dir}` (catalogue `{d.catalogue}`). Every forecast from a real fix, at every window "
             f"of the held-out type; mean geodesic separation (km) with {100 * d.confidence:g} % intervals from a "
             f"bootstrap over tracks ({d.bootstrap_samples} resamples), Liu-Weisberg skill (n = 1).", ""]
    head = ["# Drifter headline", ""]
    abl = ["# Text ablation on the drifter set", "",
           "The multi-modal models trained again with the text embedding replaced by zeros (`forecast_notext`); "
           "difference = with text - without (km; negative: the text helps), paired track-bootstrap intervals.", ""]
    metrics = {}
    figs = {}
    for th in d.t_h:
        w = read_dataset(args.windows / f"forecast_th{th}.nc", variables=["window_segment", "segment_origin_lat",
                                                                         "segment_origin_lon", "segment_track", "origin"])
        seg = w.window_segment.values
        lat0, lon0 = w.segment_origin_lat.values, w.segment_origin_lon.values
        tracks = np.array([str(x) for x in w.segment_track.values])[seg]     # the track of every window
        names = {n: (lab, "baseline", "forecast") for n, lab in BASELINES.items()}
        for m in d.models:
            names[m] = (MODELS[m].label, "learned", "forecast")
            if MODELS[m].text and d.text_ablation:
                names[f"{m}_notext"] = (MODELS[m].label + ", no text", "learned", "forecast_notext")
        lead_h = None
        sep, skill = {}, {}
        for n, (_, _, pr) in names.items():
            src = n.removesuffix("_notext")
            ds = read_dataset(args.predictions / src / f"{pr}_th{th}.nc", variables=["prediction", "truth", "window_index"])
            wi = ds.window_index.values
            order = np.argsort(wi)
            if not np.array_equal(wi[order], np.arange(w.sizes["window"])):
                raise ValueError(f"{src}/{pr}_th{th}.nc: does not forecast every window once")
            truth = ds.truth.values[order]
            lead_h = ds.lead.values / 3600
            path = path_length_km(w.origin.values, truth, seg, lat0, lon0)
            for k, mode in enumerate(ds.mode.values):
                s = separation_km(ds.prediction.values[k][order], truth, seg, lat0, lon0)
                sep[(str(mode), n)] = s
                skill[(str(mode), n)] = liu_weisberg(s, path)
        res = track_bootstrap(tracks, d.bootstrap_samples, p.seed)
        for mode in MODES:
            table = {}
            for n, (lab, kind, _) in names.items():
                m, lo, hi = mean_with_interval(sep[(mode, n)], res, d.confidence)
                sm, slo, shi = mean_with_interval(skill[(mode, n)], res, d.confidence)
                table[n] = {"label": lab, "kind": kind, "sep": m, "sep_lo": lo, "sep_hi": hi,
                            "skill": sm, "skill_lo": slo, "skill_hi": shi}
                for i, L in enumerate(lead_h):
                    cw.writerow([th, mode, n, kind, f"{L:g}", f"{m[i]:.4f}", f"{lo[i]:.4f}", f"{hi[i]:.4f}",
                                 f"{sm[i]:.4f}", f"{slo[i]:.4f}", f"{shi[i]:.4f}", sep[(mode, n)].shape[0]])
                metrics[f"th{th}/{mode}/{n}"] = {"sep_km_6h": float(m[min(5, len(m) - 1)]), "sep_km_last": float(m[-1]),
                                                 "skill_last": float(sm[-1])}
            figs[(th, mode)] = (table, lead_h)
            show = [i for i, L in enumerate(lead_h) if round(L) in SHOW_H] or list(range(len(lead_h)))
            lines += [f"## t_h = {th / 3600:g} h, forcing: {MODES[mode]}", "",
                      "| forecaster | " + " | ".join(f"{lead_h[i]:g} h" for i in show) + " | skill at "
                      f"{lead_h[-1]:g} h |", "|---|" + "---|" * (len(show) + 1)]
            for s in sorted(table.values(), key=lambda v: v["sep"][-1]):
                cells = [f"{s['sep'][i]:.2f} [{s['sep_lo'][i]:.2f}, {s['sep_hi'][i]:.2f}]" for i in show]
                lines.append(f"| {s['label']}{' (learned)' if s['kind'] == 'learned' else ''} | " + " | ".join(cells)
                             + f" | {s['skill'][-1]:.2f} [{s['skill_lo'][-1]:.2f}, {s['skill_hi'][-1]:.2f}] |")
            lines.append("")
            # headline: best learned vs best baseline at each lead, paired intervals on the difference
            learned = [n for n in names if names[n][1] == "learned"]
            base = list(BASELINES)
            wins, losses = [], []
            per_lead = []
            for i, L in enumerate(lead_h):
                bl = min(learned, key=lambda n: table[n]["sep"][i])
                bb = min(base, key=lambda n: table[n]["sep"][i])
                diff = sep[(mode, bl)][:, i] - sep[(mode, bb)][:, i]
                boot = np.array([diff[r].mean() for r in res])
                a = (1 - d.confidence) / 2
                lo, hi = np.quantile(boot, a), np.quantile(boot, 1 - a)
                per_lead.append((L, bl, bb, diff.mean(), lo, hi))
                if hi < 0:
                    wins.append(L)
                elif lo > 0:
                    losses.append(L)
            fmt = lambda hs: ", ".join(f"{h:g}" for h in hs) if hs else "none"
            head += [f"## t_h = {th / 3600:g} h, forcing: {MODES[mode]}", "",
                     f"A learned model beats the best baseline (paired {100 * d.confidence:g} % interval of the "
                     f"separation difference below zero) at leads (h): **{fmt(wins)}**; the best baseline beats every "
                     f"learned model at leads (h): **{fmt(losses)}**; elsewhere neither is resolved.", "",
                     "| lead | best learned | best baseline | difference (km) |", "|---|---|---|---|"]
            for L, bl, bb, m_, lo, hi in per_lead:
                if round(L) in SHOW_H:
                    head.append(f"| {L:g} h | {names[bl][0]} ({table[bl]['sep'][list(lead_h).index(L)]:.2f} km) | "
                                f"{names[bb][0]} ({table[bb]['sep'][list(lead_h).index(L)]:.2f} km) | "
                                f"{m_:+.2f} [{lo:+.2f}, {hi:+.2f}] |")
            # the sanity pattern (with the forcing product): persistence first, physics later
            if mode != "hindcast":
                continue
            pers = np.minimum(table["persistence_naive"]["sep"], table["persistence_ls"]["sep"])
            phys = table["wind_fraction"]["sep"]
            cross = [L for L, a_, b_ in zip(lead_h, pers, phys) if b_ < a_]
            usual = pers[0] < phys[0] and bool(cross)
            head += ["", f"Sanity check (persistence vs current + {100 * d.wind_fraction:g} % wind): persistence is "
                     f"{'better' if pers[0] < phys[0] else 'worse'} at {lead_h[0]:g} h ({pers[0]:.2f} vs {phys[0]:.2f} km)"
                     + (f", the physics better from {cross[0]:g} h ({pers[-1]:.2f} vs {phys[-1]:.2f} km at {lead_h[-1]:g} h)"
                        if cross else ", and the physics never overtakes it") +
                     f": {'the usual pattern' if usual else 'not the usual pattern'}.", ""]
            if mode == "hindcast":
                for m in d.models:
                    if f"{m}_notext" not in names:
                        continue
                    abl += [f"## {MODELS[m].label}, t_h = {th / 3600:g} h", "", "| lead | with text (km) | without (km) | "
                            "difference |", "|---|---|---|---|"]
                    for i, L in enumerate(lead_h):
                        if round(L) not in SHOW_H:
                            continue
                        diff = sep[(mode, m)][:, i] - sep[(mode, f"{m}_notext")][:, i]
                        boot = np.array([diff[r].mean() for r in res])
                        a = (1 - d.confidence) / 2
                        abl.append(f"| {L:g} h | {table[m]['sep'][i]:.2f} | {table[m + '_notext']['sep'][i]:.2f} | "
                                   f"{diff.mean():+.2f} [{np.quantile(boot, a):+.2f}, {np.quantile(boot, 1 - a):+.2f}] |")
                    abl.append("")
        save_figure(_figure(figs, th), args.figure if len(d.t_h) == 1 else args.figure.with_stem(f"{args.figure.stem}_th{th}"))
    atomic_write_text(R / "lead_time.md", "\n".join(lines) + "\n")
    atomic_write_text(R / "lead_time.csv", rows.getvalue())
    atomic_write_text(R / "headline.md", "\n".join(head) + "\n")
    atomic_write_text(R / "text_ablation.md", "\n".join(abl) + "\n")
    atomic_write_text(R / "metrics.json", json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    log.info("\n%s", "\n".join(head))


def _figure(figs, th):
    from leeway.plots import subplots
    fig, axes = subplots(2, 2, figsize=(14, 9))
    for r, mode in enumerate(MODES):
        table, lead_h = figs[(th, mode)]
        for i, s in enumerate(table.values()):
            ls = "-" if s["kind"] == "learned" else "--"
            for ax, key in ((axes[r, 0], "sep"), (axes[r, 1], "skill")):
                ax.plot(lead_h, s[key], ls=ls, color=f"C{i % 10}", lw=1.2, label=s["label"])
                ax.fill_between(lead_h, s[key + "_lo"], s[key + "_hi"], color=f"C{i % 10}", alpha=0.1, lw=0)
        axes[r, 0].set(ylabel="mean separation (km)", title=f"forcing: {mode}")
        axes[r, 1].set(ylabel="Liu-Weisberg skill", ylim=(0, 1), title=f"forcing: {mode}")
    for ax in axes.ravel():
        ax.set_xlabel("lead (h)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6, ncol=2, title="solid: learned, dashed: baselines", title_fontsize=7)
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    run_stage("evaluate_drifters", main)
