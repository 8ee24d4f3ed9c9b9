"""Evaluation of the drift forecasts (paper §IV-B): metrics, Table IV, lead-time errors, persistence.

Metrics (the paper's definitions, over every east and north component of the compared forecasts):

    RMSE = sqrt(mean (y - yhat)^2)      MAE = mean |y - yhat|      MAPE = 100 mean |(y - yhat) / y|

in metres on the absolute east/north drift (from the object's start), whatever the protocol.
MAPE guard: components whose true |y| is below ``mape_min_abs_m`` are left out of the MAPE (a
percentage of a near-zero drift is meaningless); the fraction left out is reported.

Which leads a figure covers: Table IV compares every model over its *native* horizon as the
paper does -- one-step models (curve fit, RNN, TCN) at lead 1 (t_h ahead), sequence-to-sequence
models over all l_d leads.  The lead-time tables compare every model at the same lead, the
one-step models rolled forward, beside the persistence baseline.
"""

from __future__ import annotations

import csv
from importlib.resources import files

import numpy as np

from leeway.params import Scoring

MAPE_MIN_ABS_M = Scoring.model_fields["mape_min_abs_m"].default   # one home: a dataset's scoring section


def metrics(pred: np.ndarray, truth: np.ndarray, mape_min_abs_m: float = MAPE_MIN_ABS_M) -> dict[str, float]:
    """RMSE, MAE (m) and MAPE (%) over every element; MAPE over |truth| >= ``mape_min_abs_m`` only."""
    pred, truth = np.asarray(pred, float), np.asarray(truth, float)
    if pred.shape != truth.shape or pred.size == 0:
        raise ValueError(f"metrics: prediction {pred.shape} and truth {truth.shape} must be the same non-empty shape")
    err = pred - truth
    keep = np.abs(truth) >= mape_min_abs_m
    mape = float(100 * np.mean(np.abs(err[keep] / truth[keep]))) if keep.any() else float("nan")
    return {"rmse_m": float(np.sqrt(np.mean(err ** 2))), "mae_m": float(np.mean(np.abs(err))),
            "mape_pct": mape, "mape_excluded": float(1 - keep.mean())}


def native_leads(seq2seq: bool, n_leads: int) -> slice:
    return slice(0, n_leads) if seq2seq else slice(0, 1)


def rank_marks(values: list[float]) -> list[str]:
    """'best', 'second' or '' per value (lowest is best; NaN never ranks; ties share the rank)."""
    finite = sorted({v for v in values if np.isfinite(v)})
    marks = []
    for v in values:
        if not np.isfinite(v):
            marks.append("")
        elif v == finite[0]:
            marks.append("best")
        elif len(finite) > 1 and v == finite[1]:
            marks.append("second")
        else:
            marks.append("")
    return marks


def fmt(v: float, mark: str = "") -> str:
    s = f"{v:.4f}" if np.isfinite(v) else "n/a"
    return {"best": f"**{s}**", "second": f"_{s}_"}.get(mark, s)


def paper_table_iv() -> dict[tuple[str, str, int], tuple[float, float, float]]:
    """The paper's own Table IV (real lake data): (object, model, t_h) -> (RMSE, MAE, MAPE)."""
    text = files("leeway.evaluation").joinpath("paper_table_iv.csv").read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    return {(r["object"], r["model"], int(r["t_h_s"])): (float(r["rmse_m"]), float(r["mae_m"]), float(r["mape_pct"]))
            for r in rows}


def table_iv(rows: dict[tuple[str, str, int], dict[str, float]], objects: list[tuple[str, str]],
             models: list[tuple[str, str]], t_hs: list[int], title: str, note: str = "") -> str:
    """Markdown in Table IV's layout: object x model rows, t_h column groups of RMSE / MAE / MAPE;
    per object and column the best value in bold, the second best in italics."""
    head = "| Leeway object | Model | " + " | ".join(f"t_h={t}s {m}" for t in t_hs for m in ("RMSE", "MAE", "MAPE")) + " |"
    lines = [f"## {title}", ""] + ([note, ""] if note else []) + [head, "|" + "---|" * (2 + 3 * len(t_hs))]
    keys = [(t, m) for t in t_hs for m in ("rmse_m", "mae_m", "mape_pct")]
    for oid, oname in objects:
        cols = {k: [rows.get((oid, mid, k[0]), {}).get(k[1], float("nan")) for mid, _ in models] for k in keys}
        marks = {k: rank_marks(v) for k, v in cols.items()}
        for i, (_, mname) in enumerate(models):
            cells = [fmt(cols[k][i], marks[k][i]) for k in keys]
            lines.append(f"| {oname if i == 0 else ''} | {mname} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
