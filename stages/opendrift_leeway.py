"""Stage opendrift_leeway: OpenDrift's Leeway model, seeded at every test window's last fix with
the window's forcing (both forcing modes) -> ``data/predictions/opendrift_leeway/<protocol>_th<t_h>.nc``.

The main splits (``windows.protocols``) share their test windows, so each t_h is run once and
written for every protocol; the split studies are not run (they compare learned models with the
curve fit).  Object categories come from ``opendrift.categories`` by catalogue kind.
"""

import argparse
import logging
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.windows import TEST
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.io.predictions import predictions_dataset
from leeway.params import load_params, params_hash
from leeway.stage import run_stage

log = logging.getLogger("leeway.opendrift")
NAME, LABEL = "opendrift_leeway", "OpenDrift Leeway"
VARS = ["y_out", "origin", "role", "window_object", "window_start", "origin_time_s", "forcing_lead"]


def main() -> None:
    from leeway.models.opendrift_leeway import category_names, leeway_forecasts

    ap = argparse.ArgumentParser()
    ap.add_argument("--windows", type=Path, default=Path("data/windows"))
    ap.add_argument("--out", type=Path, default=Path("data/predictions"))
    args = ap.parse_args()
    p = load_params()
    od = p.opendrift
    objects = load_catalogue()
    known = category_names()
    cats = {"inflatable": od.inflatable, "rigid": od.rigid}
    for kind, cat in cats.items():
        if cat not in known:
            from leeway.params import ParamsError
            raise ParamsError(f"params.yaml: opendrift.{kind} = {cat!r}: not an OpenDrift Leeway object category "
                              f"(e.g. {', '.join(list(known)[:4])}; see opendrift/models/OBJECTPROP.DAT)")
    log.info("OpenDrift categories: inflatable -> %s (%s); rigid -> %s (%s)", od.inflatable, known[od.inflatable],
             od.rigid, known[od.rigid])
    phash = params_hash({"seed": p.seed, "windows": p.windows.model_dump(), "opendrift": od.model_dump()})
    with atomic_directory(args.out / NAME) as out_dir:
        for th in p.windows.t_h:
            dsets = {pr: read_dataset(args.windows / f"{pr}_th{th}.nc", variables=VARS, dims=["window", "fold", "mode"])
                     for pr in p.windows.protocols}
            ds = next(iter(dsets.values()))
            idx = [np.flatnonzero(ds.role.values[k] == TEST) for k in range(ds.sizes["fold"])]
            every = np.concatenate(idx)
            ids = [str(o) for o in ds.object.values]
            by_id = {o.id: o.category(cats) for o in objects}
            cat = [by_id[ids[j]] for j in ds.window_object.values[every]]
            fc = leeway_forecasts(ds.origin.values[every].astype(float), ds.origin_time_s.values[every].astype(float),
                                  ds.forcing_lead.values[every].astype(float), cat, ds.lead.values.astype(float),
                                  float(th), members=od.members, seed=p.seed + th, progress=True)
            split = np.cumsum([len(i) for i in idx])[:-1]
            preds = np.split(fc, split, axis=1)
            for pr, d in dsets.items():
                if not all(np.array_equal(a, np.flatnonzero(d.role.values[k] == TEST)) for k, a in enumerate(idx)):
                    raise ValueError(f"windows {pr}_th{th}: other test windows than {ds.attrs['protocol']}_th{th}")
                out = predictions_dataset(NAME, LABEL, d, idx, preds, {}, seq2seq=True, uses_forcing=True)
                out.attrs["categories"] = f"inflatable: {od.inflatable}; rigid: {od.rigid}"
                write_dataset(out, out_dir / f"{pr}_th{th}.nc", provenance(NAME, phash))
            rmse = float(np.sqrt(np.mean((fc[-1] - out.truth.values) ** 2)))
            log.info("t_h=%d: %d windows x %d members, RMSE over all leads (persistence forcing) %.3f m",
                     th, len(every), od.members, rmse)


if __name__ == "__main__":
    run_stage(NAME, main)
