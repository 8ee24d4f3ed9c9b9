"""Stage baselines: persistence (naive and least-squares) and the fitted leeway model on every
windows file -> ``data/predictions/<baseline>/<protocol>_th<t_h>.nc`` (the format of the train
stages' predictions, so evaluate scores them beside the learned models)."""

import argparse
import logging
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.io.predictions import predictions_dataset
from leeway.models.baselines import BASELINES, baseline_folds
from leeway.params import load_params, params_hash
from leeway.stage import run_stage

log = logging.getLogger("leeway.models.baselines")
VARS = ["y_out", "origin", "role", "window_object", "window_start", "origin_time_s", "track_enc",
        "forcing_integral"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--windows", type=Path, default=Path("data/windows"))
    ap.add_argument("--out", type=Path, default=Path("data/predictions"))
    args = ap.parse_args()
    p = load_params()
    phash = params_hash({"seed": p.seed, "windows": p.windows.model_dump()})
    kinds = {o.id: o.kind for o in load_catalogue()}
    with ExitStack() as stack:
        opened = {name: stack.enter_context(atomic_directory(args.out / name)) for name in BASELINES}
        for th, pr in p.windows.combos():
            ds = read_dataset(args.windows / f"{pr}_th{th}.nc", variables=VARS, dims=["window", "fold", "mode"])
            ids = [str(o) for o in ds.object.values]
            groups = np.array([sorted(set(kinds.values())).index(kinds[i]) for i in ids])
            for name, label in BASELINES.items():
                idx, preds, coef = baseline_folds(name, ds, groups)
                extra = {}
                if coef is not None:
                    extra["coefficient"] = (("fold", "leeway_term"), coef, "various",
                                            "a_d (-), b_d (m/s), a_c (-), b_c (m/s) of the fitted leeway model")
                out = predictions_dataset(name, label, ds, idx, preds, extra, seq2seq=True,
                                          uses_forcing=name == "leeway_fit")
                write_dataset(out, opened[name] / f"{pr}_th{th}.nc", provenance("baselines", phash))
                rmse = float(np.sqrt(np.mean((out.prediction.values[-1] - out.truth.values) ** 2)))
                log.info("%s %s t_h=%d: RMSE over all leads (persistence forcing) %.3f m", name, pr, th, rmse)
                if coef is not None:
                    log.info("  leeway coefficients per fold (a_d, b_d, a_c, b_c): %s", np.round(coef, 4).tolist())


if __name__ == "__main__":
    run_stage("baselines", main)
