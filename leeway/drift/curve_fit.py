"""Curve fit: the integral physics leeway model of §IV-B.

    d_j(t) = c_{1,j} int_0^t v_{w,j} dtau + c_{2,j} int_0^t v_{a,j} dtau + c_{3,j} t,   j in {east, north}

v_w the water current, v_a the 10-m wind, c_3 t the wave-driven drift.  The coefficients are
the least-squares fit to the fold's training windows (one-step-ahead targets, each direction
separately).  The model is linear in c, so the least-squares problem has a closed-form
minimiser, which ``numpy.linalg.lstsq`` computes -- the point an iterative nonlinear
least-squares solver (the paper's curve_fit) converges to.

``paper`` protocol: d is the drift since the object's first sample.  ``forecast`` protocol: the
same law for the displacement after the forecast origin, d(t0 + tau) - d(t0) = c1 int_{t0}^{t0+tau}
v_w + c2 int v_a + c3 tau; a prediction k steps ahead equals the one-step model rolled forward k
times (the increments add), so the lead times need no separate rollout.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.windows import TRAIN

TERMS = ("current", "wind", "time")


def regressors(ds: xr.Dataset, terms=TERMS) -> np.ndarray:
    """(window, lead, term, xy) regressors of the windows (relative to the origin in ``forecast``)."""
    integ = ds.integral_lead.values                       # (W, l_d, 2 terms, 2 xy)
    t = np.broadcast_to(ds.elapsed_lead_s.values[:, :, None], integ.shape[:2] + (2,))
    if ds.attrs["protocol"] == "forecast":
        integ = integ - ds.integral_origin.values[:, None]
        t = t - ds.elapsed_origin_s.values[:, None, None]
    cols = {"current": integ[:, :, 0], "wind": integ[:, :, 1], "time": t}
    return np.stack([cols[name] for name in terms], axis=2)


def fit(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """c (term, xy) minimising sum (x c - y)^2 for each direction; x (N, term, xy), y (N, xy)."""
    if len(x) < x.shape[1]:
        raise ValueError(f"curve fit: {len(x)} training samples for {x.shape[1]} coefficients")
    return np.stack([np.linalg.lstsq(x[:, :, j], y[:, j], rcond=None)[0] for j in range(y.shape[1])], axis=1)


def predict(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """x (..., term, xy), c (term, xy) -> (..., xy)."""
    return np.einsum("...tj,tj->...j", x, c)


def fit_folds(ds: xr.Dataset, terms=TERMS) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Per fold: coefficients (fold, term, xy), test window indices, test predictions (m, absolute)."""
    x = regressors(ds, terms)
    y = ds.y_out.values
    origin = ds.origin.values
    coefs, idx, preds = [], [], []
    for k in range(ds.sizes["fold"]):
        tr = np.flatnonzero(ds.role.values[k] == TRAIN)
        te = np.flatnonzero(ds.role.values[k] == 2)
        c = fit(x[tr, 0], y[tr, 0])                      # one-step-ahead targets
        p = predict(x[te], c)
        if ds.attrs["protocol"] == "forecast":
            p = p + origin[te][:, None, :]
        coefs.append(c)
        idx.append(te)
        preds.append(p.astype(np.float32))
    return np.stack(coefs), idx, preds
