"""Did early stopping end every training run, or the epoch budget? (``reports/<dataset>/training.md``)

A run is one fold and forcing mode of one windows set: it keeps the weights of its best validation
epoch and stops ``patience`` epochs after it.  A run whose best epoch lies within the last
``patience`` epochs of ``max_epochs`` was ended by the budget while its validation loss was still
falling: its minimum is not inside the budget, and the network is reported under-trained."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leeway.errors import ArtifactError
from leeway.io import read_dataset
from leeway.registry import MODELS


def run_ends(best_epoch: np.ndarray, epochs_run: np.ndarray, max_epochs: int, patience: int) -> np.ndarray:
    """Per run (mode, fold): True where early stopping ended it (its best epoch plus ``patience``
    within the epochs its fold ran), False where the budget did."""
    best = np.atleast_2d(best_epoch)
    return (best + patience <= epochs_run[None, :]) | (epochs_run[None, :] < max_epochs)


def training_table(predictions: Path, models: list[str]) -> tuple[list[str], int, int]:
    """Markdown lines of the table, the number of runs the budget ended and the number of runs."""
    lines = ["| model | windows set | budget (max epochs, patience) | epochs run (longest fold) | best epoch "
             "(median, latest) | runs ended by early stopping |", "|---|---|---|---|---|---|"]
    capped = total = 0
    for m in models:
        for f in sorted((Path(predictions) / m).glob("*.nc")):
            ds = read_dataset(f, variables=["best_epoch", "epochs_run"], dims=["fold"], only=True)
            if "max_epochs" not in ds.attrs:
                raise ArtifactError(f"{f}: no max_epochs attribute (written by an older train stage: `dvc repro`)")
            best, run = ds.best_epoch.values, ds.epochs_run.values
            cap, pat = int(ds.attrs["max_epochs"]), int(ds.attrs["patience"])
            ended = run_ends(best, run, cap, pat)
            capped += int((~ended).sum())
            total += ended.size
            lines.append(f"| {MODELS[m].label} | {f.stem} | {cap}, {pat} | {int(run.max())} | "
                         f"{np.median(best):g}, {int(best.max())} | {int(ended.sum())} of {ended.size} |")
    return lines, capped, total


def write_training_report(predictions: Path, models: list[str], out: Path, dataset: str) -> str:
    """Write ``out`` (training.md) and return its verdict line."""
    from leeway.io import atomic_write_text
    lines, capped, total = training_table(predictions, [m for m in models if MODELS[m].neural])
    if not total:
        verdict = "No network was trained on this dataset."
    elif capped:
        verdict = (f"**{capped} of {total} training runs were ended by the epoch budget** with their best validation "
                   f"epoch within the last `patience` epochs: those networks are under-trained (raise "
                   f"`datasets.{dataset}.training.max_epochs`).")
    else:
        verdict = f"Early stopping ended all {total} training runs: every validation minimum lies inside the budget."
    head = ["# Training: did early stopping end every run?", "",
            "A run is one fold and forcing mode of a windows set; it keeps its best validation epoch's weights and "
            "stops `patience` epochs later. Epoch 0 is the untrained correction (the physics). The learning curves: "
            f"`reports/figures/{dataset}/train_<model>.png`.", "", verdict, ""]
    atomic_write_text(out, "\n".join(head + lines) + "\n")
    return verdict
