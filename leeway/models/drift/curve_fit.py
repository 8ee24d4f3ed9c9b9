"""Curve fit: the integral physics leeway model of §IV-B.

    d_j(t) = c_{1,j} int v_{w,j} dtau + c_{2,j} int v_{a,j} dtau + c_{3,j} t,   j in {east, north}

v_w the water current, v_a the 10-m wind, c_3 t the wave-driven drift.  The coefficients are
the least-squares fit to the fold's training windows (one-step-ahead targets, each direction
separately, hindcast forcing: the training data are the past, where the forcing was observed).
The model is linear in c, so the least-squares problem has a closed-form minimiser, which
``numpy.linalg.lstsq`` computes -- the point an iterative nonlinear least-squares solver (the
paper's curve_fit) converges to.  There is no intercept.

``paper`` inputs: d is the drift **since the object's first sample** (the observed position at
that sample is subtracted from the target and added back to the forecast; it is a fix before
every origin), the integrals and t run from that sample.  ``forecast`` inputs: the same law for
the displacement after the origin, d(t0 + tau) - d(t0) = c1 int_{t0}^{t0+tau} v_w + c2 int v_a +
c3 tau.  The forcing after the origin comes from a forcing-forecast mode (windows stage):
``hindcast`` (observed) or ``persistence`` (the forcing at t0 held).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.data.windows import FORCING_MODES, INTEGRANDS, TEST, TRAIN

TERMS = ("current", "wind", "time")


def regressors(ds: xr.Dataset, terms=TERMS, mode: str = "hindcast") -> np.ndarray:
    """(window, lead, term, xy) regressors of the windows under one forcing mode."""
    m = list(ds.mode.values).index(mode)
    after = ds.forcing_integral.values[:, m][:, :, [INTEGRANDS.index("current"), INTEGRANDS.index("wind")]]
    tau = np.broadcast_to(ds.lead.values[None, :, None], after.shape[:2] + (2,))
    if ds.attrs["inputs"] == "paper":
        after = after + ds.integral_origin.values[:, None]
        tau = tau + ds.elapsed_origin_s.values[:, None, None]
    cols = {"current": after[:, :, 0], "wind": after[:, :, 1], "time": tau}
    return np.stack([cols[name] for name in terms], axis=2)


def fit(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """c (term, xy) minimising sum (x c - y)^2 for each direction; x (N, term, xy), y (N, xy)."""
    if len(x) < x.shape[1]:
        raise ValueError(f"curve fit: {len(x)} training samples for {x.shape[1]} coefficients")
    return np.stack([np.linalg.lstsq(x[:, :, j], y[:, j], rcond=None)[0] for j in range(y.shape[1])], axis=1)


def predict(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """x (..., term, xy), c (term, xy) -> (..., xy)."""
    return np.einsum("...tj,tj->...j", x, c)


def _start(ds: xr.Dataset, idx) -> np.ndarray | float:
    """What the law's d is measured from: the object's first fix (paper inputs) or the origin fix."""
    if ds.attrs["inputs"] == "paper":
        return ds.object_start.values[ds.window_object.values[idx]][:, None]
    return ds.origin.values[idx][:, None]


def forecast(ds: xr.Dataset, c: np.ndarray, idx: np.ndarray, terms=TERMS) -> np.ndarray:
    """(mode, n, l_d, 2) absolute forecasts of windows ``idx`` with coefficients ``c`` (term, xy)."""
    return np.stack([predict(regressors(ds, terms, m)[idx], c) + _start(ds, idx) for m in FORCING_MODES])


def fit_folds(ds: xr.Dataset, terms=TERMS) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Per fold: coefficients (fold, term, xy), test window indices, test predictions (mode, n, l_d, 2)
    in absolute metres."""
    every = np.arange(ds.sizes["window"])
    paper = ds.attrs["inputs"] == "paper"
    y = ds.y_out.values - (_start(ds, every) if paper else 0.0)   # since the first fix, or since the origin
    x_fit = regressors(ds, terms, "hindcast")
    coefs, idx, preds = [], [], []
    for k in range(ds.sizes["fold"]):
        tr = np.flatnonzero(ds.role.values[k] == TRAIN)
        te = np.flatnonzero(ds.role.values[k] == TEST)
        c = fit(x_fit[tr, 0], y[tr, 0])              # one-step-ahead targets
        coefs.append(c)
        idx.append(te)
        preds.append(forecast(ds, c, te, terms).astype(np.float32))
    return np.stack(coefs), idx, preds
