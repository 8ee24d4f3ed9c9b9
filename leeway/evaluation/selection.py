"""One learned model per dataset and forcing mode, chosen on validation data before any test
forecast is scored.

The candidates are the neural models of the forecast protocol (physics plus a learned
correction) and, with two networks or more, their ensemble: the mean of their (weighted)
forecasts, one model declared before any run, scored on the members' validation forecasts like
the others. Each training run stores, per fold and forcing mode, its RMSE over the fold's
validation windows (never the test fold) beside the physics' RMSE over the same windows
(``validation_rmse_m``, ``physics_validation_rmse_m``), and those forecasts themselves. A
candidate's figure is the mean over t_h, folds and the file's windows of that ratio; the lowest
wins (ties: the first in ``train.common.models``, the ensemble last). The headline then compares
that one model with the best baseline at every lead; the per-lead best of all learned models on
the test set stays in a table labelled optimistic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leeway.errors import ArtifactError
from leeway.io import read_dataset
from leeway.models.drift import MODELS
from leeway.models.network_ensemble import ENSEMBLE, members, same_windows

VALIDATION_VARS = ["validation_rmse_m", "physics_validation_rmse_m"]
ENSEMBLE_VARS = ["validation_prediction", "validation_truth", "validation_window_index", "validation_fold_index",
                 "physics_validation_rmse_m"]
def ensemble_ratio(predictions: Path, nets: list[str], t_hs: list[int], protocol: str = "forecast",
                   suffix: str = "") -> np.ndarray:
    """(mode,) the ensemble's validation RMSE relative to the physics', as :func:`validation_ratios`:
    the mean of the members' validation forecasts (each weighted as its own figure is), per fold."""
    r = []
    for th in t_hs:
        dss = {m: read_dataset(Path(predictions) / m / f"{protocol}{suffix}_th{th}.nc", variables=ENSEMBLE_VARS,
                               dims=["mode", "fold", "validation_window"]) for m in nets}
        same_windows(dss, "validation_window_index", f"{predictions} t_h={th}")
        first = dss[nets[0]]
        ens = np.mean([ds.validation_prediction.values.astype(np.float64) for ds in dss.values()], axis=0)
        err = (ens - first.validation_truth.values.astype(np.float64)[None]) ** 2     # (mode, n, lead, xy)
        fold = first.validation_fold_index.values
        rmse = np.stack([np.sqrt(err[:, fold == k].mean(axis=(1, 2, 3))) for k in range(first.sizes["fold"])], axis=1)
        r.append(rmse / first.physics_validation_rmse_m.values)
    ratio = np.mean(np.stack(r), axis=(0, 2))
    if not np.all(np.isfinite(ratio)):
        raise ArtifactError(f"{predictions}: non-finite validation RMSE of the ensemble; re-run `dvc repro train`")
    return ratio


def validation_ratios(predictions: Path, models: list[str], t_hs: list[int], protocol: str = "forecast",
                      suffix: str = "") -> dict[str, np.ndarray]:
    """Candidate -> (mode,) mean ratio of its validation RMSE to the physics' (< 1: it corrects the physics)."""
    out = {}
    for m in [m for m in models if MODELS[m].neural]:
        r = []
        for th in t_hs:
            path = Path(predictions) / m / f"{protocol}{suffix}_th{th}.nc"
            ds = read_dataset(path, variables=VALIDATION_VARS, dims=["mode", "fold"])
            r.append(ds.validation_rmse_m.values / ds.physics_validation_rmse_m.values)
        ratio = np.mean(np.stack(r), axis=(0, 2))
        if not np.all(np.isfinite(ratio)):
            raise ArtifactError(f"{predictions}/{m}: non-finite validation RMSE; re-run `dvc repro train`")
        out[m] = ratio
    nets = members(models)
    if nets:
        out[ENSEMBLE] = ensemble_ratio(predictions, nets, t_hs, protocol, suffix)
    return out


def choose(ratios: dict[str, np.ndarray], modes: list[str]) -> dict[str, str]:
    """Forcing mode -> the candidate of lowest validation ratio (empty without candidates)."""
    names = list(ratios)
    if not names:
        return {}
    return {mode: names[int(np.argmin([ratios[n][i] for n in names]))] for i, mode in enumerate(modes)}


def selection_lines(ratios: dict[str, np.ndarray], chosen: dict[str, str], modes: list[str], labels: dict) -> list[str]:
    """The choice as Markdown: every candidate's validation ratio per mode, the chosen one in bold."""
    if not ratios:
        return ["No neural model in `train.common.models`: no learned model to choose, no headline comparison."]
    lines = ["| Candidate | " + " | ".join(f"{m}: validation RMSE / physics'" for m in modes) + " |",
             "|---|" + "---|" * len(modes)]
    for n, r in ratios.items():
        cells = [f"**{r[i]:.4f}**" if chosen[m] == n else f"{r[i]:.4f}" for i, m in enumerate(modes)]
        lines.append(f"| {labels.get(n, n)} | " + " | ".join(cells) + " |")
    return lines
