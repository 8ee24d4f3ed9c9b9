"""The predictions artifact: every model's and baseline's test forecasts of one windows file.

``data/<dataset>/predictions/<model>/<protocol>_th<t_h>.nc`` (and ``.../baselines/<baseline>/...``)
holds ``prediction`` (mode, window, lead, xy)
in absolute east/north metres of the site origin -- one forecast per forcing-forecast mode
(identical across modes for a forecaster that uses no forcing after the origin, attribute
``uses_future_forcing`` = 0) -- beside the ``truth`` and the window's fold, start and origin.
"""

from __future__ import annotations

import numpy as np
import xarray as xr


def predictions_dataset(model: str, label: str, ds: xr.Dataset, idx: list[np.ndarray], preds: list[np.ndarray],
                        per_fold: dict[str, tuple], seq2seq: bool, uses_forcing: bool) -> xr.Dataset:
    """Test predictions of every fold (absolute east/north, m; per forcing mode) beside the truth."""
    w = np.concatenate(idx)
    fold = np.concatenate([np.full(len(i), k) for k, i in enumerate(idx)])
    origin = ds.origin.values[w]
    truth = ds.y_out.values[w] + (origin[:, None] if ds.attrs["inputs"] == "forecast" else 0.0)
    A = lambda u, n: {"units": u, "long_name": n}
    data = {
        "prediction": (("mode", "window", "lead", "xy"), np.concatenate(preds, axis=1).astype(np.float32),
                       A("m", f"{label} forecast of the drift (absolute east/north of the site origin)")),
        "truth": (("window", "lead", "xy"), truth.astype(np.float32), A("m", "observed drift (GPS, ingested)")),
        "origin": (("window", "xy"), origin.astype(np.float32), A("m", "observed drift at the forecast origin")),
        "window_index": ("window", w.astype(np.int32), A("1", "index into the windows file")),
        "window_start": ("window", ds.window_start.values[w], A("1", "first encoder sample of the window")),
        "fold_index": ("window", fold.astype(np.int32), A("1", "fold (= held-out object) of the window")),
        "origin_time_s": ("window", ds.origin_time_s.values[w], A("s", "time of the forecast origin")),
    }
    for name, (dims, values, units, long_name) in per_fold.items():
        data[name] = (dims, values, A(units, long_name))
    return xr.Dataset(data, coords={"lead": ds.lead, "xy": ds.xy, "fold": ds.fold, "mode": ds.mode},
                      attrs={"model": model, "label": label, "protocol": ds.attrs["protocol"],
                             "inputs": ds.attrs["inputs"], "t_h_s": ds.attrs["t_h_s"], "seq2seq": int(seq2seq),
                             "uses_future_forcing": int(uses_forcing),
                             "native_leads": ds.sizes["lead"] if seq2seq else 1})
