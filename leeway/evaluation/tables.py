"""Markdown tables of the drift evaluation: lead-time tables with intervals, the headline
(best learned model vs best baseline), and the split studies."""

from __future__ import annotations

import numpy as np

from leeway.evaluation.bootstrap import significant_best
from leeway.evaluation.drift import Score, best_of, paired_difference

# the forcing-forecast modes, by what a dataset's forcing after the origin is: observed (the lake's
# instruments) or a forcing product (a drifter set's)
_PERSISTENCE = "persistence forcing (the wind and current observed at the origin, held)"
FORCING_MODE_TEXT = {
    "observed": {"hindcast": "hindcast forcing (the observed wind and current after the origin: a perfect forecast)",
                 "persistence": _PERSISTENCE},
    "product": {"hindcast": "hindcast forcing (the dataset's forcing product after the origin; the synthetic set: "
                            "a model with stated errors)", "persistence": _PERSISTENCE},
}
MODE_TEXT = FORCING_MODE_TEXT["observed"]


def ci(v: float, lo: float, hi: float, bold: bool = False) -> str:
    s = f"{v:.3f} [{lo:.3f}, {hi:.3f}]"
    return f"**{s}**" if bold else s


def lead_table(scores: list[Score], level: float) -> list[str]:
    """Rows = forecasters, columns = leads: RMSE [interval]; bold where the best is significant."""
    leads = scores[0].lead_s
    lines = ["| Forecaster | kind | " + " | ".join(f"{float(s):g} s" for s in leads) + " |",
             "|---|---|" + "---|" * len(leads)]
    best = [significant_best([s.rmse[j] for s in scores], [s.reps[:, j] for s in scores], level)
            for j in range(len(leads))]
    for i, s in enumerate(scores):
        cells = [ci(s.rmse[j], s.lo[j], s.hi[j], best[j] == i) for j in range(len(leads))]
        lines.append(f"| {s.label} | {s.kind} | " + " | ".join(cells) + " |")
    return lines


def headline_rows(learned: dict[str, Score], baselines: dict[str, Score], level: float) -> list[dict]:
    """Per lead: the best learned forecaster vs the best baseline, with intervals and the verdict."""
    L = next(iter(baselines.values())).lead_s
    rows = []
    for j, lead in enumerate(L):
        bl, _ = best_of(list(learned.values()), j, level)
        bb, _ = best_of(list(baselines.values()), j, level)
        d, dlo, dhi = paired_difference(bl, bb, j, level)
        verdict = ("learned better" if dhi < 0 else "baseline better" if dlo > 0 else "no significant difference")
        rows.append({"lead_s": float(lead), "learned": bl, "baseline": bb, "diff": (d, dlo, dhi), "verdict": verdict, "j": j})
    return rows


def headline_table(rows: list[dict], learned_names: dict[str, str], metric: str = "RMSE (m)",
                   lead_unit: tuple[str, float] = ("s", 1.0), digits: int = 3) -> list[str]:
    """The headline's rows as Markdown: the best learned model and the best baseline per lead."""
    unit = metric.split("(")[-1].rstrip(")") if "(" in metric else ""
    lines = [f"| Lead | Best learned model | {metric} | Best baseline | {metric} | learned - baseline ({unit}) | Verdict |",
             "|---|---|---|---|---|---|---|"]
    f = lambda v, lo, hi: f"{v:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"
    for r in rows:
        j, bl, bb = r["j"], r["learned"], r["baseline"]
        d, dlo, dhi = r["diff"]
        lines.append(f"| {r['lead_s'] / lead_unit[1]:g} {lead_unit[0]} | {learned_names.get(bl.name, bl.label)} | "
                     f"{f(bl.rmse[j], bl.lo[j], bl.hi[j])} | {bb.label} | {f(bb.rmse[j], bb.lo[j], bb.hi[j])} | "
                     f"{d:+.{digits}f} [{dlo:+.{digits}f}, {dhi:+.{digits}f}] | {r['verdict']} |")
    return lines


def headline_metrics(rows: list[dict], metric: str, lead_unit: tuple[str, float] = ("s", 1.0)) -> dict:
    """The headline's figures as DVC metrics (numbers only): at how many leads the learned model or
    the baseline is significantly better, and both forecasters' ``metric`` (its key, e.g. ``rmse_m``)
    at the first and the last lead."""
    if not rows:
        return {}
    out = {"learned_better_leads": sum(r["verdict"] == "learned better" for r in rows),
           "baseline_better_leads": sum(r["verdict"] == "baseline better" for r in rows), "leads": len(rows)}
    for r in (rows[0], rows[-1]):
        at = f"{r['lead_s'] / lead_unit[1]:g}{lead_unit[0]}"
        out[f"learned_{metric}_{at}"] = round(float(r["learned"].rmse[r["j"]]), 4)
        out[f"baseline_{metric}_{at}"] = round(float(r["baseline"].rmse[r["j"]]), 4)
    return out


def verdict_summary(rows: list[dict], lead_unit: tuple[str, float] = ("s", 1.0)) -> str:
    """One sentence: at how many leads the learned model is better, the baseline better, neither."""
    n = len(rows)
    won = [r for r in rows if r["verdict"] == "learned better"]
    lost = [r for r in rows if r["verdict"] == "baseline better"]
    lead = lambda rs: ", ".join(f"{r['lead_s'] / lead_unit[1]:g}" for r in rs) + f" {lead_unit[0]}"
    parts = [f"a learned model beats the best baseline at {len(won)} of {n} leads" + (f" ({lead(won)})" if won else "")]
    parts.append(f"the best baseline is better at {len(lost)}" + (f" ({lead(lost)})" if lost else ""))
    parts.append(f"no significant difference at {n - len(won) - len(lost)}")
    return "; ".join(parts)


def ablation_table(rows: dict, splits: list[str], models: list[tuple[str, str]], t_hs: list[int]) -> list[str]:
    """RMSE over all leads (m) and the ratio to the curve fit, per split: ``rows[(split, th, model)]``."""
    head = "| Model | " + " | ".join(f"{sp} t_h={t}s" for t in t_hs for sp in splits) + " |"
    lines = [head, "|---|" + "---|" * (len(splits) * len(t_hs))]
    for mid, label in models:
        cells = []
        for t in t_hs:
            for sp in splits:
                s = rows.get((sp, t, mid))
                cf = rows.get((sp, t, "curve_fit"))
                if s is None:
                    cells.append("n/a")
                    continue
                ratio = f" ({s.all_rmse / cf.all_rmse:.2f}x cf)" if cf is not None and mid != "curve_fit" else ""
                cells.append(f"{s.all_rmse:.3f}{ratio}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def finite_or_raise(scores: dict) -> None:
    for key, s in scores.items():
        if not (np.all(np.isfinite(s.rmse)) and np.isfinite(s.all_rmse)):
            raise ValueError(f"evaluate: non-finite RMSE for {key}; the predictions hold NaN or Inf")
