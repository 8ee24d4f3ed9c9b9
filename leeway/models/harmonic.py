"""``recent_harmonic``: physics plus its recent error extrapolated with fitted tidal (M2) and inertial
harmonics -- a baseline for drifter sets at SAR horizons (hours), where the residual of a forcing
product holds the tide's phase and amplitude error and the inertial oscillation it misses, and the
persistence mode's held forcing misses the product's own tide as well.

For every window and forcing mode the residual displacement over each encoder interval
[t_j, t_j + t_h] (t = 0 at the origin, so t_j < 0) is the observed displacement minus the leeway law's:

    d_j = (x_{j+1} - x_j) - t_h (v_law(t_j) + v_law(t_j + t_h)) / 2,

v_law on the encoder's forcing (the product) in the ``hindcast`` mode and on the forcing at t0 in the
``persistence`` mode (the mode's own physics, whose missing variation is then part of the residual).
Per component it is fitted, exactly integrated over each interval, by

    r(t) = m + sum_w  a_w cos(w t) + b_w sin(w t),     w in {w_M2, f},

f = 2 Omega |sin(lat)| at the track's latitude (the residual's rotation sense is in the two
components' phases), by ridge regression with the harmonic amplitudes penalised by ``lambda`` (relative
to the mean squared basis entry). The forecast adds the extrapolated residual to the mode's physics:

    m T (1 - exp(-tau / T)) + sum_w (a_w sin(w tau) + b_w (1 - cos(w tau))) / w,

the mean decaying as the recent-error baseline's does (or not: T = inf is on the grid). The law is the fold's ``recent_error`` law (its
fitted law or the objects' category laws); ``lambda`` and T are chosen per fold and mode on the fold's
training windows, as T is for the recent-error baseline. Only fixes <= t0, the forcing <= t0 and the
mode's forcing after it enter a forecast.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.data.windows import FORCING_MODES, INTEGRANDS
from leeway.models.baselines import (
    displacement,
    error_decay,
    fit_windows,
    law_coefficients,
    law_velocity_at_origin,
    leeway_forecast,
    leeway_regressors,
    per_window,
    recent_error_fit,
)

HARMONIC = "recent_harmonic"
HARMONIC_LABEL = "Leeway model + recent error with M2 and inertial harmonics"
M2_PERIOD_S = 12.4206012 * 3600.0
OMEGA_EARTH = 7.2921159e-5
# relative ridge penalties of the harmonic amplitudes (inf: no harmonics, the encoder's mean residual alone)
LAMBDAS = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, np.inf)
ENCODER_FEATURES = ("wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")


def frequencies(lat_deg: np.ndarray) -> np.ndarray:
    """(W, 2) angular frequencies (rad/s): M2 and the inertial frequency at each latitude."""
    f = 2 * OMEGA_EARTH * np.abs(np.sin(np.radians(np.asarray(lat_deg, float))))
    return np.stack([np.full_like(f, 2 * np.pi / M2_PERIOD_S), f], axis=-1)


def _int_cos(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """int_a^b cos(w t) dt, its limit b - a where w is (near) zero."""
    small = np.abs(w) < 1e-12
    ws = np.where(small, 1.0, w)
    return np.where(small, b - a, (np.sin(ws * b) - np.sin(ws * a)) / ws)


def _int_sin(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """int_a^b sin(w t) dt (zero where w is (near) zero)."""
    small = np.abs(w) < 1e-12
    ws = np.where(small, 1.0, w)
    return np.where(small, 0.0, (np.cos(ws * a) - np.cos(ws * b)) / ws)


def interval_basis(w: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """(W, J, 5) the basis [1, cos, sin (M2), cos, sin (inertial)] integrated over [t0, t1] (W, J)."""
    cols = [t1 - t0]
    for k in range(w.shape[-1]):
        wk = w[:, k, None]
        cols += [_int_cos(wk, t0, t1), _int_sin(wk, t0, t1)]
    return np.stack(cols, axis=-1)


def fit_residual(G: np.ndarray, d: np.ndarray, lam: float) -> np.ndarray:
    """(W, 5, 2) ridge coefficients of the interval residuals ``d`` (W, J, 2) on the integrated basis
    ``G`` (W, J, 5): the mean unpenalised, the harmonics by ``lam`` x the mean squared basis entry
    (inf: the mean alone)."""
    if np.isinf(lam):
        beta = np.zeros(G.shape[:1] + (G.shape[-1], 2))
        beta[:, 0] = d.sum(axis=1) / G[:, :, 0].sum(axis=1)[:, None]
        return beta
    gtg = np.einsum("wjp,wjq->wpq", G, G)
    scale = np.einsum("wjp,wjp->w", G, G) / G.shape[-1]
    pen = lam * scale[:, None, None] * np.diag([0.0, 1.0, 1.0, 1.0, 1.0])[None]
    return np.einsum("wpq,wjq,wjx->wpx", np.linalg.pinv(gtg + pen), G, d)


def harmonic_displacement(beta: np.ndarray, w: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(W, L, 2) the fitted harmonics integrated from the origin to each lead ``tau`` (L,)."""
    zero = np.zeros((w.shape[0], tau.size))
    taus = np.broadcast_to(tau, zero.shape)
    out = np.zeros(zero.shape + (2,))
    for k in range(w.shape[-1]):
        wk = w[:, k, None]
        out = out + beta[:, None, 1 + 2 * k] * _int_cos(wk, zero, taus)[..., None] \
            + beta[:, None, 2 + 2 * k] * _int_sin(wk, zero, taus)[..., None]
    return out


def mean_decay(tau: np.ndarray, T: float) -> np.ndarray:
    """The displacement of a unit mean residual velocity decaying with ``T`` (inf: persisting)."""
    return np.asarray(tau, float) if np.isinf(T) else error_decay(tau, T)


def residual_displacement(beta: np.ndarray, w: np.ndarray, tau: np.ndarray, T: float) -> np.ndarray:
    """(W, L, 2) the fitted residual integrated from the origin to each lead ``tau`` (L,): the mean
    decaying with ``T`` (inf: persisting), the harmonics carried on."""
    return beta[:, None, 0] * mean_decay(tau, T)[None, :, None] + harmonic_displacement(beta, w, tau)


def encoder_residuals(ds: xr.Dataset, cw: np.ndarray, mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d (W, J, 2), interval starts t0 (W, J), ends t1 (W, J)): each encoder interval's observed
    displacement less the law ``cw`` (W, 4)'s under ``mode``'s physics (see the module docstring)."""
    from leeway.data.windows import integrands

    t_h = float(ds.attrs["t_h_s"])
    track = ds.track_enc.values.astype(float)                        # (W, l_e, 2)
    l_e = track.shape[1]
    if mode == "persistence":
        v = np.repeat(law_velocity_at_origin(ds, cw)[:, None], l_e, axis=1)
    else:
        feats = list(ds.feature.values)
        f = ds.x_enc.values[..., [feats.index(n) for n in ENCODER_FEATURES]].astype(float)   # (W, l_e, 4)
        q = integrands(f[..., :2], f[..., 2:])                                               # (W, l_e, 5, 2)
        terms = [INTEGRANDS.index(n) for n in ("wind", "wind_unit", "wind_cross", "wind_unit_cross")]
        v = q[:, :, INTEGRANDS.index("current")] + np.einsum("wltx,wt->wlx", q[:, :, terms], cw)
    d = np.diff(track, axis=1) - t_h * 0.5 * (v[:, 1:] + v[:, :-1])
    t1 = -t_h * np.arange(l_e - 2, -1, -1, dtype=float)
    t1 = np.broadcast_to(t1, d.shape[:2])
    return d, t1 - t_h, t1


def window_latitudes(ds: xr.Dataset) -> np.ndarray:
    """(W,) each window's latitude (its track segment's frame origin: a day's drift moves f by < 1 %)."""
    return ds.segment_origin_lat.values[ds.window_segment.values].astype(float)


def harmonic_forecast(ds: xr.Dataset, c: np.ndarray, lam: float, T: float, idx: np.ndarray, mode: str,
                      lat: np.ndarray | None = None, residuals: tuple | None = None) -> np.ndarray:
    """(n, l_d, 2) absolute forecasts of windows ``idx`` under ``mode``: the law ``c`` ((4,) or per
    window (W, 4)) plus its encoder residual's fit (penalty ``lam``, mean decay ``T``) extrapolated;
    ``residuals``: :func:`encoder_residuals` of that law and mode, when the caller has them."""
    cw = per_window(ds, c)
    w = frequencies(window_latitudes(ds) if lat is None else np.broadcast_to(lat, (ds.sizes["window"],)))[idx]
    d, t0, t1 = encoder_residuals(ds, cw, mode) if residuals is None else residuals
    beta = fit_residual(interval_basis(w, t0[idx], t1[idx]), d[idx], lam)
    phys = leeway_forecast(ds, cw, idx)[FORCING_MODES.index(mode)]
    return phys + residual_displacement(beta, w, ds.lead.values.astype(float), T)


def harmonic_folds(ds: xr.Dataset, groups: np.ndarray | None = None, lat: np.ndarray | None = None
                   ) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Per fold: (mode, [lambda, T]) chosen on its training windows, test indices, predictions
    (mode, n, l_d, 2) absolute m. The law is the fold's recent-error law (:func:`recent_error_fit`)."""
    rows, idx = recent_error_fit(ds, groups)
    lat = window_latitudes(ds) if lat is None else np.broadcast_to(lat, (ds.sizes["window"],))
    w = frequencies(lat)
    tau = ds.lead.values.astype(float)
    t_h = float(ds.attrs["t_h_s"])
    grid_T = np.append(t_h * np.geomspace(0.25, 400.0, 33), np.inf)     # the recent-error grid, and no decay
    disp = displacement(ds)
    chosen, preds = [], []
    for k in range(ds.sizes["fold"]):
        cw = law_coefficients(ds, rows[k])
        tr = fit_windows(ds, k, groups)
        per_mode, out = [], []
        for mode in FORCING_MODES:
            d, t0, t1 = encoder_residuals(ds, cw, mode)
            cur, reg = leeway_regressors(ds, mode)
            target = disp[tr] - (cur[tr] + np.einsum("wltx,wt->wlx", reg[tr], cw[tr]))
            G = interval_basis(w[tr], t0[tr], t1[tr])
            best = None
            for lam in LAMBDAS:
                beta = fit_residual(G, d[tr], lam)
                harm = harmonic_displacement(beta, w[tr], tau)
                for T in grid_T:
                    err = np.mean((target - harm - beta[:, None, 0] * mean_decay(tau, T)[None, :, None]) ** 2)
                    if best is None or err < best[0]:
                        best = (err, lam, float(T))
            per_mode.append(best[1:])
            out.append(harmonic_forecast(ds, cw, best[1], best[2], idx[k], mode, lat, (d, t0, t1)))
        chosen.append(per_mode)
        preds.append(np.stack(out).astype(np.float32))
    return np.array(chosen, dtype=float), idx, preds
