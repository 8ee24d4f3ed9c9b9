"""Stage drifter_baselines: every baseline of the honest-forecasts contract on the drifter windows
-> ``data/drifters/predictions/<baseline>/forecast_th<t_h>.nc``: persistence (naive, least squares),
the fitted leeway model (fitted on the training types of each fold), current + a fixed wind
fraction (``drifters.wind_fraction`` of U10 downwind, no fit: the classic rule of thumb) and
OpenDrift's Leeway with each type's own category (``opendrift_category`` of the catalogue)."""

import argparse
import logging
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.windows import TEST
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.io.predictions import predictions_dataset
from leeway.models.baselines import BASELINES, RULE_BASELINES, baseline_folds, wind_fraction
from leeway.params import ParamsError, load_params, params_hash
from leeway.stage import run_stage

log = logging.getLogger("leeway.data.drifters")
VARS = ["y_out", "origin", "role", "window_object", "window_start", "origin_time_s", "track_enc",
        "forcing_integral", "forcing_lead"]
EXTRA = RULE_BASELINES | {"opendrift_leeway": "OpenDrift Leeway"}
OD_SPACING_DEG, OD_ROW = 2.0, 60     # virtual sites 2 deg apart: farther than anything drifts in a day


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--windows", type=Path, default=Path("data/drifters/windows"))
    ap.add_argument("--out", type=Path, default=Path("data/drifters/predictions"))
    args = ap.parse_args()
    p = load_params()
    d = p.drifters
    types = load_catalogue(d.catalogue)
    from leeway.models.opendrift_leeway import category_names, leeway_forecasts
    known = category_names()
    for t in types:
        if t.opendrift_category not in known:
            raise ParamsError(f"{d.catalogue}: type {t.id}: opendrift_category {t.opendrift_category!r} is not an "
                              f"OpenDrift Leeway category (e.g. {', '.join(list(known)[:4])})")
    phash = params_hash({"seed": p.seed, "drifters": d.model_dump()})
    names = list(BASELINES) + list(EXTRA)
    with ExitStack() as stack:
        opened = {n: stack.enter_context(atomic_directory(args.out / n)) for n in names}
        for th in d.t_h:
            ds = read_dataset(args.windows / f"forecast_th{th}.nc", variables=VARS, dims=["window", "fold", "mode"])
            ids = [str(o) for o in ds.object.values]
            if ids != [t.id for t in types]:
                raise ParamsError(f"{args.windows}/forecast_th{th}.nc: types {ids}, the catalogue has {[t.id for t in types]}")
            idx = [np.flatnonzero(ds.role.values[k] == TEST) for k in range(ds.sizes["fold"])]
            for name, label in BASELINES.items():
                idx_b, preds, coef = baseline_folds(name, ds, None)
                extra = {} if coef is None else {"coefficient": (("fold", "leeway_term"), coef, "various",
                                                                 "a_d (-), b_d (m/s), a_c (-), b_c (m/s) per fold")}
                out = predictions_dataset(name, label, ds, idx_b, preds, extra, seq2seq=True,
                                          uses_forcing=name == "leeway_fit")
                write_dataset(out, opened[name] / f"forecast_th{th}.nc", provenance("drifter_baselines", phash))
                if coef is not None:
                    log.info("leeway fit per fold (a_d, b_d, a_c, b_c): %s", np.round(coef, 4).tolist())
            wf = wind_fraction(ds, d.wind_fraction).astype(np.float32)
            out = predictions_dataset("wind_fraction", EXTRA["wind_fraction"], ds, idx, [wf[:, i] for i in idx], {},
                                      seq2seq=True, uses_forcing=True)
            write_dataset(out, opened["wind_fraction"] / f"forecast_th{th}.nc", provenance("drifter_baselines", phash))
            every = np.concatenate(idx)
            cat = [types[j].opendrift_category for j in ds.window_object.values[every]]
            fc = leeway_forecasts(ds.origin.values[every].astype(float), ds.origin_time_s.values[every].astype(float),
                                  ds.forcing_lead.values[every].astype(float), cat, ds.lead.values.astype(float),
                                  float(th), members=d.opendrift_members, seed=p.seed + th, chunk_s=86400.0,
                                  progress=True, spacing_deg=OD_SPACING_DEG, row=OD_ROW)
            preds = np.split(fc.astype(np.float32), np.cumsum([len(i) for i in idx])[:-1], axis=1)
            out = predictions_dataset("opendrift_leeway", EXTRA["opendrift_leeway"], ds, idx, preds, {},
                                      seq2seq=True, uses_forcing=True)
            out.attrs["categories"] = "; ".join(f"{t.id}: {t.opendrift_category}" for t in types)
            write_dataset(out, opened["opendrift_leeway"] / f"forecast_th{th}.nc", provenance("drifter_baselines", phash))
            for n in names:
                o = read_dataset(opened[n] / f"forecast_th{th}.nc")
                err = np.hypot(*np.moveaxis(o.prediction.values - o.truth.values[None], -1, 0))   # (mode, W, L)
                log.info("%-18s t_h=%d: mean separation at 1/6/24 h, forcing product: %s km; persistence: %s km", n, th,
                         np.round(err[0].mean(0)[[0, 5, -1]] / 1e3, 2).tolist(),
                         np.round(err[-1].mean(0)[[0, 5, -1]] / 1e3, 2).tolist())


if __name__ == "__main__":
    run_stage("drifter_baselines", main)
