"""The ridge correction: the baseline that tells "learning" from "a network".

A network of the forecast protocol is the physics (the fold's ``recent_error`` forecast) plus a
learned correction of its residual (:mod:`leeway.models.drift.correction`).  Whatever a network
gains over the physics could be linear in its inputs; this baseline takes exactly that part.  It
is a ridge regression of the same target on the same numeric inputs, fitted in closed form.

* inputs: each window's standardised encoder inputs in its wind frame (l_e x F, the networks'
  ``x``), and its decoder inputs at every lead (l_d x N_DEC: the mode's wind and current, the
  physics displacement, the recent error, the lead fraction, the mode flag), flattened;
* target: the residual truth - physics at every lead, in the wind frame, in units of each
  lead's residual scale (the networks' target);
* fit: per fold and forcing mode, on the fold's training windows (the originals; the networks'
  noisy copies are their regulariser, the ridge penalty is this one's); the penalty lambda is
  chosen on the fold's validation windows (those the networks stop early on), among a grid and
  lambda = infinity (no correction: the physics itself), by the mean squared error in metres.

The text embedding is not an input (only the multi-modal networks read it, and a linear map of
one object's embedding to a correction cannot carry over to a held-out object).  It uses what
the networks use and nothing else: the fixes up to the origin and the mode's forcing after it.
"""

from __future__ import annotations

import numpy as np

RIDGE = "ridge_correction"
RIDGE_LABEL = "Physics + ridge correction (the networks' inputs)"
# penalties relative to the mean squared singular value of the centred training inputs (the
# trace of X'X / P): from almost none to a correction shrunk nearly to its mean
LAMBDA_GRID = np.geomspace(1e-9, 1e2, 34)


def features(d, k: int, idx: np.ndarray, mode: int) -> np.ndarray:
    """(n, P) the ridge's inputs of windows ``idx`` (into the fold data's windows) for fold ``k``
    under forcing mode ``mode``: the standardised encoder inputs and the decoder inputs, flattened."""
    xz = (d.x[idx].astype(float) - d.x_mean[k]) / d.x_std[k]
    dec = d.dec[k, mode, idx].astype(float)
    return np.concatenate([xz.reshape(len(idx), -1), dec.reshape(len(idx), -1)], axis=1)


def targets(d, k: int, idx: np.ndarray, mode: int) -> np.ndarray:
    """(n, l_d * 2) the residual truth - physics of windows ``idx`` in their wind frames, per lead
    in units of the fold's residual scale (the networks' target)."""
    from leeway.models.drift.correction import rotate

    ph = d.physics
    r = rotate(d.y_out[idx].astype(float) - ph["base"][k, mode, idx], ph["rot"][idx])
    return (r / ph["scale"][k][None, :, None]).reshape(len(idx), -1)


def to_forecast(d, k: int, idx: np.ndarray, mode: int, corr: np.ndarray) -> np.ndarray:
    """(n, l_d, 2) absolute east/north forecast: the physics plus correction ``corr`` (n, l_d * 2,
    in the target's units)."""
    from leeway.models.drift.correction import rotate

    ph = d.physics
    c = corr.reshape(len(idx), d.l_d, 2) * ph["scale"][k][None, :, None]
    return d.absolute(ph["base"][k, mode, idx] + rotate(c, ph["rot"][idx], inverse=True), idx)


def fit_ridge(x: np.ndarray, y: np.ndarray, x_val: np.ndarray, y_val: np.ndarray, weight: np.ndarray,
              grid: np.ndarray = LAMBDA_GRID) -> tuple[np.ndarray | None, np.ndarray, float, np.ndarray]:
    """Ridge regressions of ``y`` (n, Q) on ``x`` (n, P) with an intercept, one per penalty of
    ``grid`` (times the mean squared singular value), and the one of lowest weighted squared error
    on the validation set (``x_val``, ``y_val``; ``weight`` (Q,) the squared scale of each output).
    Returns (coefficients (P, Q) or None where no correction did best, intercept (Q,), the chosen
    relative penalty (inf: none), the validation mean squared error of every candidate: the grid,
    then no correction)."""
    mx, my = x.mean(axis=0), y.mean(axis=0)
    u, s, vt = np.linalg.svd(x - mx, full_matrices=False)
    uty = u.T @ (y - my)
    ref = max(float(np.sum(s ** 2)) / max(x.shape[1], 1), 1e-12)
    xv = (x_val - mx) @ vt.T                                    # validation inputs in the singular basis
    errs, coefs = [], []
    for lam in grid:
        b = (s / (s ** 2 + lam * ref))[:, None] * uty           # (r, Q) in the singular basis
        errs.append(float(np.mean(((xv @ b + my - y_val) ** 2) * weight)))
        coefs.append(b)
    errs.append(float(np.mean((y_val ** 2) * weight)))          # no correction: the physics
    j = int(np.argmin(errs))
    if j == len(grid):
        return None, np.zeros_like(my), float("inf"), np.array(errs)
    coef = vt.T @ coefs[j]
    return coef, my - mx @ coef, float(grid[j]), np.array(errs)


def ridge_folds(d) -> dict:
    """The ridge correction of every fold of forecast-protocol fold data ``d``
    (:func:`leeway.models.drift.data.load_fold_data`): test forecasts per fold (mode, n, l_d, 2)
    absolute metres, the chosen penalty (K, mode), and validation RMSE (mode, K) of the ridge
    and the physics (the penalty is chosen on those windows: the ridge's figure flatters it)."""
    if not d.correction:
        raise ValueError("the ridge correction corrects the forecast protocol's physics: "
                         "fold data of the paper protocol has none")
    W, M, L = d.n_windows, d.n_modes, d.l_d
    weight = np.repeat(d.physics["scale"].astype(float) ** 2, 2, axis=-1)       # (K, L * 2)
    preds, lams, v_ridge, v_phys = [], [], [], []
    for k in range(len(d.folds)):
        tr = np.unique(d.train_idx[k][d.train_idx[k] < W])      # the originals of the training pool
        va, te = d.val_idx[k], d.test_idx[k]
        per_mode, lk, vr, vp = [], [], [], []
        for m in range(M):
            y_val = targets(d, k, va, m)
            coef, icpt, lam, errs = fit_ridge(features(d, k, tr, m), targets(d, k, tr, m),
                                              features(d, k, va, m), y_val, weight[k])
            corr = np.broadcast_to(icpt, (len(te), L * 2)) if coef is None else features(d, k, te, m) @ coef + icpt
            per_mode.append(to_forecast(d, k, te, m, corr))
            lk.append(lam)
            vr.append(np.sqrt(errs.min()))
            vp.append(np.sqrt(errs[-1]))
        preds.append(np.stack(per_mode).astype(np.float32))
        lams.append(lk)
        v_ridge.append(vr)
        v_phys.append(vp)
    return {"preds": preds, "lambda": np.array(lams), "validation_rmse_m": np.array(v_ridge).T,
            "physics_validation_rmse_m": np.array(v_phys).T}
