"""The evaluation of a dataset scored in km along tracks (a drifter set): geodesic separation and
the Liu-Weisberg skill per lead for every learned model (with and without the text embedding)
and every baseline, intervals from :class:`~leeway.evaluation.bootstrap.Bootstrap` over whole
tracks, the headline (the shared :func:`~leeway.evaluation.tables.headline_rows`: best learned
vs best baseline per lead, paired intervals), the text ablation and the persistence-vs-physics
sanity check -> ``lead_time.md/.csv``, ``headline.md``, ``text_ablation.md``, ``scores.json``,
the DVC metrics ``reports/metrics/<dataset>.json``
and a figure.
"""

from __future__ import annotations

import csv
import io
import json
import logging
from pathlib import Path

import numpy as np

from leeway.evaluation.bootstrap import Bootstrap
from leeway.evaluation.convergence import write_training_report
from leeway.evaluation.drift import Score
from leeway.evaluation.selection import choose, selection_lines, validation_ratios
from leeway.evaluation.separation import liu_weisberg, path_length_km, separation_km
from leeway.evaluation.tables import FORCING_MODE_TEXT, headline_metrics, headline_rows, headline_table, verdict_summary
from leeway.io import atomic_directory, atomic_write_text, read_dataset
from leeway.models.baselines import BASELINES, EXTERNAL_BASELINES, OPENDRIFT_OFF, RULE_BASELINES
from leeway.models.drift import MODELS
from leeway.models.harmonic import HARMONIC, HARMONIC_LABEL
from leeway.models.network_ensemble import ENSEMBLE, ENSEMBLE_LABEL, ensemble_predictions, members
from leeway.models.ridge import RIDGE, RIDGE_LABEL
from leeway.plots import save_figure

log = logging.getLogger("leeway.evaluate")
# every baseline of a drifter set, in the order of its tables
TRACK_BASELINES = dict(BASELINES) | dict(RULE_BASELINES) | {RIDGE: RIDGE_LABEL, HARMONIC: HARMONIC_LABEL} | \
    {"opendrift_leeway": "OpenDrift Leeway (type's category)"}
SHOW_H = [1, 2, 3, 6, 9, 12, 18, 24]
HOURS = ("h", 3600.0)
MODE_TEXT = FORCING_MODE_TEXT["product"]


def forecasters(models: list[str], text_ablation: bool, rule: bool = True,
                opendrift: bool = True) -> dict[str, tuple[str, str, str]]:
    """name -> (label, kind, windows protocol) of every forecaster a drifter set scores (``rule``:
    with the wind-fraction rule of thumb; ``opendrift``: with OpenDrift's Leeway)."""
    names = {n: (lab, "baseline", "forecast") for n, lab in TRACK_BASELINES.items()
             if (rule or n not in RULE_BASELINES) and (opendrift or n not in EXTERNAL_BASELINES)}
    for m in models:     # the curve fit is a fitted physics law: a baseline (its predictions are the train stage's)
        names[m] = (MODELS[m].label, "learned" if MODELS[m].neural else "baseline", "forecast")
        if MODELS[m].text and text_ablation:
            names[f"{m}_notext"] = (MODELS[m].label + ", no text", "learned", "forecast_notext")
    if members(models):
        names[ENSEMBLE] = (ENSEMBLE_LABEL, "learned", "forecast")
    return names


def load_separations(windows: Path, predictions: Path, baselines: Path, th: int, names: dict
                     ) -> tuple[dict, dict, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """({(mode, name): separation (W, L) km}, the same for the skill, lead (h), track and object of every
    window, the object ids);
    the ensemble's forecast is the mean of its members' (the networks among ``names``)."""
    w = read_dataset(windows / f"forecast_th{th}.nc", variables=["window_segment", "segment_origin_lat",
                                                                 "segment_origin_lon", "segment_track", "origin",
                                                                 "target_observed", "window_object"])
    filled = w.target_observed.values == 0          # a target the ingest filled across a gap: not scored
    if filled.any():
        log.info("forecast_th%d: %d of %d targets are filled positions, not observed fixes: not scored",
                 th, int(filled.sum()), filled.size)
    seg = w.window_segment.values
    lat0, lon0 = w.segment_origin_lat.values, w.segment_origin_lon.values
    tracks = np.array([str(x) for x in w.segment_track.values])[seg]
    sep, skill, lead_h = {}, {}, None
    for n, (_, _, pr) in names.items():
        src = n.removesuffix("_notext")
        where = baselines if src in TRACK_BASELINES else predictions
        files = {m: where / m / f"{pr}_th{th}.nc" for m in (members([m for m in names if m in MODELS])
                                                              if src == ENSEMBLE else [src])}
        loaded = {m: read_dataset(f, variables=["prediction", "truth", "window_index"]) for m, f in files.items()}
        ds = ensemble_predictions(loaded, list(files)) if src == ENSEMBLE else loaded[src]
        wi = ds.window_index.values
        order = np.argsort(wi)
        if not np.array_equal(wi[order], np.arange(w.sizes["window"])):
            raise ValueError(f"{src}/{pr}_th{th}.nc: does not forecast every window once")
        truth = ds.truth.values[order]
        lead_h = ds.lead.values / 3600
        path = path_length_km(w.origin.values, truth, seg, lat0, lon0)
        for k, mode in enumerate(ds.mode.values):
            s = separation_km(ds.prediction.values[k][order], truth, seg, lat0, lon0)
            sep[(str(mode), n)] = np.where(filled, np.nan, s)
            skill[(str(mode), n)] = np.where(filled, np.nan, liu_weisberg(s, path))
    return sep, skill, lead_h, tracks, w.window_object.values, [str(o) for o in w.object.values]


def per_type_lines(sep: dict, mode: str, chosen: str, rows: list[dict], obj: np.ndarray, types: list[str],
                   lead_h: np.ndarray, labels: dict) -> list[str]:
    """The headline's comparison per held-out type (each fold's test windows): at a few leads the mean
    separation of the chosen model and of the headline's best baseline at that lead, so that a mean
    over the types that one type dominates is seen as such."""
    leads = [j for j, L in enumerate(lead_h) if round(L) in (6, 12, 24)] or [len(lead_h) - 1]
    base = {j: rows[j]["baseline"] for j in leads}
    head = " | ".join(f"{lead_h[j]:g} h: chosen / {base[j].label}" for j in leads)
    out = [f"Per held-out type (mean separation in km over its test windows, no intervals; the baseline is the "
           f"headline's best at that lead), {labels[chosen]}:", "", f"| Held-out type (windows) | {head} |",
           "|---|" + "---|" * len(leads)]
    wins = {j: 0 for j in leads}
    for o, oid in enumerate(types):
        m = obj == o
        cells = []
        for j in leads:
            a, b = np.nanmean(sep[(mode, chosen)][m, j]), np.nanmean(sep[(mode, base[j].name)][m, j])
            wins[j] += int(a < b)
            cells.append(f"{a:.2f} / {b:.2f}" + (" (lower)" if a < b else ""))
        out.append(f"| {oid} ({int(m.sum())}) | " + " | ".join(cells) + " |")
    out += ["", "The chosen model's mean is lower on " + ", ".join(f"{wins[j]} of {len(types)} types at {lead_h[j]:g} h"
                                                              for j in leads) + ".", ""]
    return out


def _score(name: str, label: str, kind: str, lead_s: np.ndarray, values: np.ndarray, boot: Bootstrap) -> Score:
    point, reps = boot.mean(values)
    lo, hi = boot.interval(reps)
    all_p, all_r = boot.mean(values.mean(axis=1))
    return Score(name, label, kind, lead_s, point, reps, lo, hi, float(all_p), all_r)


def evaluate_tracks(windows: Path, predictions: Path, baselines: Path, reports: Path, figures: Path, *,
                    t_h: list[int], models: list[str], text_ablation: bool, wind_fraction: float | None, samples: int,
                    confidence: float, seed: int, dataset: str, source: str, opendrift: bool = True,
                    validation: str = "slice") -> None:
    """Score every forecaster of a drifter set (learned models' predictions under ``predictions``,
    baselines' under ``baselines``) and write its reports under ``reports``, its figures under
    ``figures``."""
    reports.mkdir(parents=True, exist_ok=True)
    figures.mkdir(parents=True, exist_ok=True)
    rows = io.StringIO()
    cw = csv.writer(rows, lineterminator="\n")
    cw.writerow(["t_h_s", "mode", "forecaster", "kind", "lead_h", "sep_km", "sep_lo_km", "sep_hi_km",
                 "skill", "skill_lo", "skill_hi", "n_forecasts"])
    pct = f"{100 * confidence:g} %"
    title = dataset[:1].upper() + dataset[1:]
    lines = [f"# {title}: separation and skill vs lead (leave one type out)", "",
             f"{source}. Every forecast from a real fix, at every window of the held-out type; mean geodesic "
             f"separation (km) with {pct} intervals from a bootstrap over tracks ({samples} resamples), "
             "Liu-Weisberg skill (n = 1). The `hindcast` forcing of a drifter set is its forcing product after the "
             "origin (the synthetic set: a model with stated errors), not the truth.", ""]
    ratios = validation_ratios(predictions, models, t_h)
    chosen = choose(ratios, list(MODE_TEXT))
    labels = {m: MODELS[m].label for m in models} | {ENSEMBLE: ENSEMBLE_LABEL}
    head = [f"# {title} headline: the learned model chosen on validation data vs the best baseline", "",
            "One learned model per forcing mode, chosen before the test fold is scored: the network (physics plus a "
            "learned correction) of lowest validation RMSE relative to the physics', over every fold ("
            + ("validation windows of another held-out type, never trained on, never the test type"
               if validation == "type" else "validation windows of the training types, never the held-out type")
            + "). At each lead: that model and the baseline of lowest mean separation (the curve fit, a fitted "
            "physics law; the ridge correction, the same physics "
            "corrected by a linear map of the networks' inputs; and the physics plus its recent error extrapolated with "
            f"fitted M2 and inertial harmonics, among them), with {pct} track-bootstrap intervals, "
            "and the paired interval of their difference (negative: the learned model is better).", "",
            "## The choice", "", *selection_lines(ratios, chosen, list(MODE_TEXT), labels),
            ""]
    oracle = [f"# {title}: the per-lead best learned model on the test set (optimistic)", "",
              "At each lead the learned model of lowest mean separation, picked on the test set itself: a choice "
              "made after seeing the answers, so it flatters the learned models. The honest comparison is "
              "headline.md.", ""]
    abl = [f"# Text ablation on {dataset}", "",
           "The multi-modal models trained again with the text embedding replaced by zeros (`forecast_notext`); "
           "difference = with text - without (km; negative: the text helps), paired track-bootstrap intervals.", ""]
    metrics, figs, dvc_metrics = {}, {}, {}
    names = forecasters(models, text_ablation, wind_fraction is not None, opendrift)
    if not opendrift:
        head[2] += " " + OPENDRIFT_OFF.format(dataset=dataset.removeprefix("dataset "))
    for th in t_h:
        sep, skill, lead_h, tracks, obj, types = load_separations(windows, predictions, baselines, th, names)
        boot = Bootstrap.over_tracks(tracks, samples, confidence, [seed, 97])
        lead_s = lead_h * 3600
        show = [i for i, L in enumerate(lead_h) if round(L) in SHOW_H] or list(range(len(lead_h)))
        for mode in MODE_TEXT:
            table = {}
            for n, (lab, kind, _) in names.items():
                s = _score(n, lab, kind, lead_s, sep[(mode, n)], boot)
                k = _score(n, lab, kind, lead_s, skill[(mode, n)], boot)
                table[n] = (s, k)
                for i, L in enumerate(lead_h):
                    cw.writerow([th, mode, n, kind, f"{L:g}", f"{s.rmse[i]:.4f}", f"{s.lo[i]:.4f}", f"{s.hi[i]:.4f}",
                                 f"{k.rmse[i]:.4f}", f"{k.lo[i]:.4f}", f"{k.hi[i]:.4f}", sep[(mode, n)].shape[0]])
                metrics[f"th{th}/{mode}/{n}"] = {"sep_km_6h": float(s.rmse[min(5, len(lead_h) - 1)]),
                                                 "sep_km_last": float(s.rmse[-1]), "skill_last": float(k.rmse[-1])}
            figs[(th, mode)] = (table, lead_h)
            lines += [f"## t_h = {th / 3600:g} h, {MODE_TEXT[mode]}", "",
                      "| forecaster | " + " | ".join(f"{lead_h[i]:g} h" for i in show) + f" | skill at {lead_h[-1]:g} h |",
                      "|---|" + "---|" * (len(show) + 1)]
            for s, k in sorted(table.values(), key=lambda v: v[0].rmse[-1]):
                cells = [f"{s.rmse[i]:.2f} [{s.lo[i]:.2f}, {s.hi[i]:.2f}]" for i in show]
                lines.append(f"| {s.label}{' (learned)' if s.kind == 'learned' else ''} | " + " | ".join(cells)
                             + f" | {k.rmse[-1]:.2f} [{k.lo[-1]:.2f}, {k.hi[-1]:.2f}] |")
            lines.append("")
            learned = {n: table[n][0] for n in names if names[n][1] == "learned"}
            base = {n: table[n][0] for n in names if names[n][1] == "baseline"}
            if chosen:
                c = chosen[mode]
                hrows = headline_rows({c: table[c][0]}, base, confidence)
                summary = verdict_summary(hrows, HOURS)
                head += [f"## t_h = {th / 3600:g} h, {MODE_TEXT[mode]}", "", summary[0].upper() + summary[1:] + ".", "",
                         *headline_table(hrows, {c: f"{labels[c]} (chosen)"}, "separation (km)", HOURS, 2), "",
                         *per_type_lines(sep, mode, c, hrows, obj, types, lead_h, labels)]
                orows = headline_rows(learned, base, confidence)
                osum = verdict_summary(orows, HOURS)
                oracle += [f"## t_h = {th / 3600:g} h, {MODE_TEXT[mode]}", "", osum[0].upper() + osum[1:] + ".", "",
                           *headline_table([r for r in orows if r["j"] in show], {}, "separation (km)", HOURS, 2), ""]
                dvc_metrics.setdefault(mode, {})[f"th{th / 3600:g}h"] = headline_metrics(hrows, "sep_km", HOURS)
                metrics[f"th{th}/{mode}/headline"] = {
                    "chosen": c, "learned_better_leads": sum(r["verdict"] == "learned better" for r in hrows),
                    "baseline_better_leads": sum(r["verdict"] == "baseline better" for r in hrows), "leads": len(hrows)}
            elif base:      # no network to choose: the metrics are the best baseline's (lowest at the last lead)
                b = min(base.values(), key=lambda v: v.rmse[-1])
                dvc_metrics.setdefault(mode, {})[f"th{th / 3600:g}h"] = {
                    f"baseline_sep_km_{lead_h[j]:g}h": round(float(b.rmse[j]), 4) for j in (0, len(lead_h) - 1)}
            if mode != "hindcast":
                continue
            if "wind_fraction" in table:
                # the sanity pattern (with the forcing product): persistence first, physics later
                pers = np.minimum(table["persistence_naive"][0].rmse, table["persistence_ls"][0].rmse)
                phys = table["wind_fraction"][0].rmse
                cross = [L for L, a_, b_ in zip(lead_h, pers, phys) if b_ < a_]
                usual = pers[0] < phys[0] and bool(cross)
                head += [f"Sanity check (persistence vs current + {100 * wind_fraction:g} % wind): persistence is "
                         f"{'better' if pers[0] < phys[0] else 'worse'} at {lead_h[0]:g} h ({pers[0]:.2f} vs {phys[0]:.2f} km)"
                         + (f", the physics better from {cross[0]:g} h ({pers[-1]:.2f} vs {phys[-1]:.2f} km at {lead_h[-1]:g} h)"
                            if cross else ", and the physics never overtakes it") +
                         f": {'the usual pattern' if usual else 'not the usual pattern'}.", ""]
            for m in models:
                if f"{m}_notext" not in names:
                    continue
                abl += [f"## {MODELS[m].label}, t_h = {th / 3600:g} h", "",
                        "| lead | with text (km) | without (km) | difference |", "|---|---|---|---|"]
                d, dlo, dhi = boot.paired(sep[(mode, m)] - sep[(mode, f"{m}_notext")])
                for i in show:
                    abl.append(f"| {lead_h[i]:g} h | {table[m][0].rmse[i]:.2f} | {table[m + '_notext'][0].rmse[i]:.2f} | "
                               f"{d[i]:+.2f} [{dlo[i]:+.2f}, {dhi[i]:+.2f}] |")
                abl.append("")
        save_figure(_figure(figs, th), figures / f"lead_time_th{th}.png")
    # DVC plot data (dvc.yaml `plots:`): separation vs lead, one file per forcing mode and t_h, a column per forecaster
    with atomic_directory(reports / "lead_time") as pdir:
        for (th, mode), (table, lead_h) in figs.items():
            buf = io.StringIO()
            cw = csv.writer(buf, lineterminator="\n")
            cw.writerow(["lead_h", *table])
            for j, L in enumerate(lead_h):
                cw.writerow([f"{L:g}", *(f"{s.rmse[j]:.4f}" for s, _ in table.values())])
            (pdir / f"{mode}_th{th}.csv").write_text(buf.getvalue())
    atomic_write_text(reports / "lead_time.md", "\n".join(lines) + "\n")
    atomic_write_text(reports / "lead_time.csv", rows.getvalue())
    trained = write_training_report(predictions, models, reports / "training.md", reports.name)
    head += ["", f"Training (`reports/{reports.name}/training.md`): {trained}"]
    atomic_write_text(reports / "headline.md", "\n".join(head) + "\n")
    atomic_write_text(reports / "headline_oracle.md", "\n".join(oracle) + "\n")
    atomic_write_text(reports / "text_ablation.md", "\n".join(abl) + "\n")
    atomic_write_text(reports / "scores.json", json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    # the DVC metrics (dvc.yaml `metrics:`): the headline per forcing mode and t_h
    atomic_write_text(reports.parent / "metrics" / f"{reports.name}.json", json.dumps(dvc_metrics, indent=1) + "\n")
    log.info("\n%s", "\n".join(head))


def _figure(figs, th):
    from leeway.plots import subplots
    fig, axes = subplots(2, 2, figsize=(14, 9))
    for r, mode in enumerate(MODE_TEXT):
        table, lead_h = figs[(th, mode)]
        for i, (s, k) in enumerate(table.values()):
            ls = "-" if s.kind == "learned" else "--"
            for ax, sc in ((axes[r, 0], s), (axes[r, 1], k)):
                ax.plot(lead_h, sc.rmse, ls=ls, color=f"C{i % 10}", lw=1.2, label=s.label)
                ax.fill_between(lead_h, sc.lo, sc.hi, color=f"C{i % 10}", alpha=0.1, lw=0)
        axes[r, 0].set(ylabel="mean separation (km)", title=f"forcing: {mode}")
        axes[r, 1].set(ylabel="Liu-Weisberg skill", ylim=(0, 1), title=f"forcing: {mode}")
    for ax in axes.ravel():
        ax.set_xlabel("lead (h)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6, ncol=2, title="solid: learned, dashed: baselines", title_fontsize=7)
    fig.tight_layout()
    return fig
