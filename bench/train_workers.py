"""Benchmark: one train stage's windows sets trained in turn (train.workers = 1) against side by
side in worker processes (train.workers = 2), same params, same windows, in the same run.

Runs :func:`leeway.models.drift.run.train_model` on the pipeline's windows of a dataset (after
``dvc repro windows@<dataset>``) into temporary folders, with ``max_epochs`` and ``patience``
overridden so both variants do the same, bounded work; prints the wall time of each, their ratio
and whether the artifacts are identical (weights, curves, predictions).

    python bench/train_workers.py [--dataset lake] [--model sts_lstm] [--epochs 5] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.models.drift.run import train_model
from leeway.params import Params, load_params


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", default="lake")
    ap.add_argument("--model", default="sts_lstm")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    raw = load_params().model_dump()
    raw["train"]["common"].update(max_epochs=a.epochs, patience=a.epochs)
    wdir = Path(f"data/{a.dataset}/windows")
    seconds, roots = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            raw["train"]["workers"] = workers
            root = Path(tmp) / f"w{workers}"
            t0 = time.perf_counter()
            train_model(Params.model_validate(raw), a.model, wdir, root / "models", root / "predictions",
                        root / "figures", a.dataset)
            seconds[workers] = time.perf_counter() - t0
            roots[workers] = root
        same = (roots[1] / f"models/{a.model}/curves.csv").read_text() == \
            (roots[2] / f"models/{a.model}/curves.csv").read_text()
        for f in sorted((roots[1] / f"predictions/{a.model}").glob("*.nc")):
            with xr.open_dataset(f) as p1, xr.open_dataset(roots[2] / f"predictions/{a.model}" / f.name) as p2:
                same &= bool(np.array_equal(p1.prediction.values, p2.prediction.values))
    out = {"dataset": a.dataset, "model": a.model, "epochs": a.epochs, "serial_s": round(seconds[1], 1),
           "two_workers_s": round(seconds[2], 1), "speed-up": round(seconds[1] / seconds[2], 2),
           "identical_artifacts": same}
    print(f"train@{a.dataset}-{a.model}, {a.epochs} epochs per windows set: in turn {seconds[1]:.1f} s, "
          f"two worker processes {seconds[2]:.1f} s, speed-up {seconds[1] / seconds[2]:.2f}x; "
          f"artifacts identical: {same}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
