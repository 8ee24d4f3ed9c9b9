"""CI check (after `dvc repro`): `leeway forecast --model <learned>` reproduces the pipeline's own
test forecast of a held-out window from the raw track and forcing alone (same features, window,
standardisation and fold weights), to 1 cm. One model per process:

    python .ci/check_learned.py MODEL      (a network, or ensemble: the mean of them all)
"""

from __future__ import annotations

import sys

import numpy as np
import xarray as xr

from leeway.data.catalogue import load_catalogue
from leeway.data.readers.forcing import Field, Forcing
from leeway.forecast.learned import learned_forecast
from leeway.models.network_ensemble import ENSEMBLE, members
from leeway.params import load_params


def main(model: str) -> int:
    p, objs = load_params(), load_catalogue()
    lake = p.dataset("lake")
    th = max(lake.windows.t_h)
    # loaded and closed: the forecaster opens the predictions file itself (netCDF4 handles of one file
    # opened twice, one closed under the other, crash HDF5)
    with xr.open_dataset("data/lake/observations.nc", decode_times=False) as f:
        obs = f.load()
    nets = members(p.train.common.models) if model == ENSEMBLE else [model]
    test = []
    for m in nets:
        with xr.open_dataset(f"data/lake/predictions/{m}/forecast_th{th}.nc") as f:
            pr = f.load()
        test.append(pr.prediction.values[0].astype(np.float64))
    k = 2
    oid = str(pr.fold.values[k])
    w = np.flatnonzero(pr.fold_index.values == k)[10]
    origin_t = float(pr.origin_time_s.values[w])
    # the object's trajectory holding the origin (a campaign: one per session, each on its own clock)
    edges = np.concatenate([[0], np.cumsum(obs.rowSize.values)])
    t_all = obs.time.values.astype(float)                    # seconds since 1970 (the contract's CF time)
    rows = next(np.arange(a, b) for j, (a, b) in enumerate(zip(edges[:-1], edges[1:]))
                if str(obs.object_type.values[j]) == oid and t_all[a] <= origin_t <= t_all[b - 1])
    tt = t_all[rows]
    field = lambda u, v, what: Field(what, "observations", tt, np.zeros(1), np.zeros(1), u[:, None, None], v[:, None, None])
    forcing = Forcing(field(obs.wind_east_mps.values[rows], obs.wind_north_mps.values[rows], "wind"),
                      field(obs.current_east_mps.values[rows], obs.current_north_mps.values[rows], "current"))
    past = tt <= origin_t
    fixes = (tt[past], obs.lat.values[rows][past], obs.lon.values[rows][past])
    *_, point, info = learned_forecast(model, oid, fixes, forcing, lake.windows.decoder_length * th, 20, 0, p, objs)
    pipeline = np.mean(test, axis=0)[w] - pr.origin.values[w]      # the ensemble: its members' mean
    gap = float(np.abs(point - pipeline).max())
    print(f"learned forecaster {model} ({oid}, origin {origin_t:g} s, t_h {th} s): max |tool - pipeline| = {gap:.4f} m "
          f"of {float(np.abs(pipeline).max()):.1f} m")
    return 0 if gap < 0.01 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
