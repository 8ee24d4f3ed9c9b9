"""The ensemble of the networks: one more learned model, declared before any run, whose forecast
is the mean of the (weighted) forecasts of every network of ``train.common.models``.

It is a candidate of the validation choice like each network (:mod:`leeway.evaluation.selection`
scores it on the mean of the members' validation forecasts), a forecaster of the evaluate
stage's tables, and ``leeway forecast --model ensemble``.
"""

from __future__ import annotations

import numpy as np

from leeway.errors import ArtifactError
from leeway.models.drift import MODELS

ENSEMBLE, ENSEMBLE_LABEL = "ensemble", "Ensemble of the networks"


def members(models: list[str]) -> list[str]:
    """The ensemble's members: the networks of ``models`` (none below two: no ensemble)."""
    nets = [m for m in models if MODELS[m].neural]
    return nets if len(nets) >= 2 else []


def same_windows(dss: dict, var: str, what: str) -> None:
    first, ref = next(iter(dss.items()))
    for m, ds in dss.items():
        if not np.array_equal(ds[var].values, ref[var].values):
            raise ArtifactError(f"{what}: {m} forecasts other windows than {first} ({var}); re-run `dvc repro train`")


def ensemble_predictions(loaded: dict, nets: list[str]):
    """The ensemble's test predictions: the members' (``loaded[m]``, one windows file) averaged."""
    dss = {m: loaded[m] for m in nets}
    same_windows(dss, "window_index", "ensemble")
    first = dss[nets[0]]
    pred = np.mean([ds.prediction.values.astype(np.float64) for ds in dss.values()], axis=0)
    out = first.copy()
    out["prediction"] = (first.prediction.dims, pred.astype(np.float32),
                         {"units": "m", "long_name": f"{ENSEMBLE_LABEL}: the mean of {', '.join(nets)}"})
    out.attrs.update(model=ENSEMBLE, label=ENSEMBLE_LABEL, seq2seq=1)
    return out


