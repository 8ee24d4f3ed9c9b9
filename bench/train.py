"""Benchmark: drift-model training throughput, all folds batched vs one fold at a time.

Trains each neural model on one windows file for a fixed number of epochs (no early stopping)
two ways in the same run -- the fold-batched trainer (every fold in one vmapped, jitted step)
and the same trainer on one fold at a time, the folds one after another -- and prints training
windows per second (all folds' windows; validation passes included in both) and the ratio.
Compilation is excluded: each configuration runs once untimed first (the compiled step is reused).

    python bench/train.py [--windows data/lake/windows/forecast_th10.nc] [--epochs 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import xarray as xr

from leeway.models.drift import MODELS
from leeway.models.drift.data import load_fold_data
from leeway.models.drift.train import TrainConfig, train_folds

BATCH = {"rnn": 64, "tcn": 64, "sts_lstm": 32, "mm_attention_sts_lstm": 32, "mm_sts_transformer": 32}


def timed(name, data, cfg):
    train_folds(name, data, TrainConfig(**{**cfg.__dict__, "max_epochs": 1}))        # compile
    t = time.perf_counter()
    res = train_folds(name, data, cfg)
    return res.windows_seen, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", default="data/lake/windows/forecast_th10.nc")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20, help="optimiser steps per epoch")
    ap.add_argument("--models", default=",".join(BATCH))
    ap.add_argument("--json", help="also write the figures as JSON to this file")
    args = ap.parse_args()
    ds = xr.load_dataset(args.windows)
    data = load_fold_data(ds, 0.1)
    K = len(data.folds)
    rows = []
    print(f"{args.windows}: {data.n_windows} windows, {K} folds, {args.epochs} epochs x {args.steps} steps")
    print(f"{'model':24s} {'batched win/s':>14s} {'one-fold win/s':>15s} {'speed-up':>9s}")
    for name in args.models.split(","):
        if name not in BATCH:
            raise SystemExit(f"unknown model {name!r}; expected some of {list(BATCH)}")
        cfg = TrainConfig(batch_size=BATCH[name], max_epochs=args.epochs, patience=10 ** 6,
                          steps_per_epoch=args.steps)
        n_b, t_b = timed(name, data, cfg)
        n_s, t_s = 0, 0.0
        for k in range(K):
            sub = data.subset([k])
            if k == 0:
                train_folds(name, sub, TrainConfig(**{**cfg.__dict__, "max_epochs": 1}))
            t = time.perf_counter()
            n_s += train_folds(name, sub, cfg).windows_seen
            t_s += time.perf_counter() - t
        row = {"model": name, "label": MODELS[name].label, "batched_windows_per_s": n_b / t_b,
               "one_fold_windows_per_s": n_s / t_s, "speedup": (n_b / t_b) / (n_s / t_s),
               "batched_s": t_b, "one_fold_s": t_s}
        rows.append(row)
        print(f"{name:24s} {row['batched_windows_per_s']:14.0f} {row['one_fold_windows_per_s']:15.0f} "
              f"{row['speedup']:8.2f}x", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"windows": args.windows, "folds": K, "epochs": args.epochs, "steps_per_epoch": args.steps,
                       "machine": platform.processor() or platform.machine(), "results": rows}, f, indent=1)


if __name__ == "__main__":
    main()
