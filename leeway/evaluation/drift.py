"""Scoring of every forecaster (learned models and baselines) per split, t_h, forcing mode and lead.

``score(preds, ...)`` takes the predictions artifacts of one split and t_h
(:mod:`leeway.io.predictions`) and returns, for each forecaster and forcing mode, the
RMSE per lead with block-bootstrap replicates (:mod:`leeway.evaluation.bootstrap`), the RMSE over
all leads, and Table IV's per-object metrics over the forecaster's native leads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from leeway.evaluation import metrics, native_leads
from leeway.evaluation.bootstrap import Bootstrap, significant_best


@dataclass
class Score:
    name: str
    label: str
    kind: str                     # "learned" or "baseline"
    lead_s: np.ndarray
    rmse: np.ndarray              # (L,)
    reps: np.ndarray              # (R, L)
    lo: np.ndarray
    hi: np.ndarray
    all_rmse: float               # over every lead
    all_reps: np.ndarray          # (R,)
    per_object: dict = field(default_factory=dict)   # object -> metrics over the native leads
    per_object_lead: dict = field(default_factory=dict)   # object -> (rmse (L,), lo, hi)
    mae: np.ndarray | None = None                        # (L,) mean |error| of the components per lead
    per_object_mae: dict = field(default_factory=dict)    # object -> mae (L,)


def windows_key(ds) -> tuple:
    return tuple(ds.window_index.values.tolist())


def scorer_for(ds, block_s: float, n_samples: int, level: float, seed) -> Bootstrap:
    return Bootstrap.over_blocks(ds.fold_index.values, ds.window_start.values, float(ds.attrs["t_h_s"]), block_s,
                                 n_samples, level, seed)


def score(preds: dict, kinds: dict[str, str], scorer: Bootstrap, objects: list[str], mape_min_abs_m: float,
          modes: list[str], observed: np.ndarray | None = None) -> dict[tuple[str, str], Score]:
    """{(mode, name): Score} for predictions ``preds[name]`` (one split and t_h, same windows);
    ``observed`` (W, L), in the predictions' window order: False where the target is no observed fix
    (the ingest held or filled it), left out of every figure."""
    out = {}
    first = next(iter(preds.values()))
    truth = first.truth.values.astype(float)
    fold = first.fold_index.values
    key = windows_key(first)
    obs = np.ones(truth.shape[:2], bool) if observed is None else np.asarray(observed, bool)
    if obs.shape != truth.shape[:2]:
        raise ValueError(f"observed {obs.shape}: expected (window, lead) {truth.shape[:2]}")
    for name, ds in preds.items():
        if windows_key(ds) != key:
            raise ValueError(f"predictions of {name} cover other windows than {first.attrs['model']}")
        seq = bool(ds.attrs["seq2seq"])
        nat = native_leads(seq, ds.sizes["lead"])
        for m, mode in enumerate(modes):
            pred = ds.prediction.values[m].astype(float)
            sq = np.where(obs, np.mean((pred - truth) ** 2, axis=2), np.nan)    # (W, L)
            ab = np.where(obs, np.mean(np.abs(pred - truth), axis=2), np.nan)   # (W, L)
            point, reps = scorer.replicates(sq)
            lo, hi = scorer.interval(reps)
            ap, areps = scorer.replicates(_finite_mean(sq, axis=1))
            s = Score(name, str(ds.attrs["label"]), kinds[name], ds.lead.values, point, reps, lo, hi,
                      float(ap), areps, mae=_finite_mean(ab, axis=0))
            for k, oid in enumerate(objects):
                sel = fold == k
                if not sel.any():
                    continue
                po, to, keep = pred[sel][:, nat], truth[sel][:, nat], obs[sel][:, nat]
                if not keep.all():
                    po, to = po[keep], to[keep]
                s.per_object[oid] = metrics(po, to, mape_min_abs_m)
                p_o, r_o = scorer.replicates(sq, sel)
                s.per_object_lead[oid] = (p_o,) + scorer.interval(r_o)
                s.per_object_mae[oid] = _finite_mean(ab[sel], axis=0)
            out[(mode, name)] = s
    return out


def _finite_mean(a: np.ndarray, axis: int) -> np.ndarray:
    """Mean over ``axis`` of the finite entries (NaN where there are none)."""
    ok = np.isfinite(a)
    if ok.all():
        return a.mean(axis=axis)
    n = ok.sum(axis=axis)
    return np.where(n > 0, np.where(ok, a, 0.0).sum(axis=axis) / np.maximum(n, 1), np.nan)


def best_of(scores: list[Score], j: int | None, level: float) -> tuple[Score, bool]:
    """The lowest-RMSE forecaster at lead index ``j`` (None: over all leads), and whether it is
    significantly better than every other (paired bootstrap)."""
    pts = [s.all_rmse if j is None else s.rmse[j] for s in scores]
    reps = [s.all_reps if j is None else s.reps[:, j] for s in scores]
    i = int(np.nanargmin(pts))
    return scores[i], significant_best(pts, reps, level) is not None


def paired_difference(a: Score, b: Score, j: int, level: float) -> tuple[float, float, float]:
    """RMSE(a) - RMSE(b) at lead index j with its paired bootstrap interval."""
    d = a.reps[:, j] - b.reps[:, j]
    q = (1 - level) / 2
    return float(a.rmse[j] - b.rmse[j]), float(np.quantile(d, q)), float(np.quantile(d, 1 - q))
