"""Baselines every learned drift model is reported beside, at the same windows and leads.

All of them follow the forecast contract: they see the observed track up to the origin t0, and
the forcing after t0 only through a forcing-forecast mode (``hindcast`` / ``persistence``).

* ``persistence_naive`` -- constant velocity from the last two fixes (t_h apart).  GPS noise of
  ~0.3 m on fixes 1 s apart makes this a weak baseline; it is kept, labelled naive.
* ``persistence_ls`` -- constant velocity of a least-squares line through the l_e encoder fixes,
  extrapolated from the last fix.
* ``opendrift_leeway`` -- OpenDrift's own Leeway model (:mod:`leeway.models.opendrift_leeway`, its own
  stage).
* ``recent_error`` -- physics plus the persistence of its own recent error, what operational drift
  correction does: a leeway law's forecast plus r0 T (1 - exp(-tau / T)), r0 the observed
  velocity over the last hour of fixes (at most l_e of them) minus the law's velocity at t0 (the
  forcing at t0), T fitted per fold on the windows the law was fitted on (a grid, hindcast
  forcing); only fixes <= t0 and the mode's forcing enter.  The law is the better of two per
  fold, by the mean squared error of law plus recent error over those training windows: the
  ``leeway_fit`` law of the fold, or each object's own SAR category law (``category_law`` of the
  windows: OpenDrift's table for the object's category, known before any drift is seen; a fit
  over other kinds of object can be far from it).
* ``leeway_fit`` -- a leeway model in the USCG / OpenDrift form: the object moves with the
  current plus a downwind and a crosswind leeway, each linear in the 10 m wind speed U10,

      v = v_w + (a_d U10 + b_d) e_d + (a_c U10 + b_c) e_c,

  e_d the downwind unit vector, e_c = e_d rotated 90 deg clockwise (crosswind, to the right).
  (a_d, b_d, a_c, b_c) are fitted per fold by least squares on the fold's training windows of the
  held-out object's category (inflatable or rigid: a planner's leeway table is per category;
  displacements at every lead, hindcast forcing: the past, where the forcing was observed); the
  forecast integrates the same law over the mode's forcing from the last fix.
"""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from leeway.data.windows import FORCING_MODES, INTEGRANDS, TEST, TRAIN


def two_fix_persistence(track_prev: np.ndarray, origin: np.ndarray, n_leads: int) -> np.ndarray:
    """Constant-velocity forecast from the last two observed positions.

    ``track_prev`` (W, 2) the position one step before the origin, ``origin`` (W, 2) the position at
    the origin; returns (W, n_leads, 2): origin + k (origin - previous), k = 1 .. n_leads.
    """
    v = origin - track_prev
    return origin[:, None, :] + np.arange(1, n_leads + 1)[None, :, None] * v[:, None, :]


BASELINES = {
    "persistence_naive": "Persistence, last 2 fixes (naive)",
    "persistence_ls": "Persistence, least-squares velocity",
    "leeway_fit": "Leeway model (current + a U10 + b), fitted per category",
    "recent_error": "Leeway model + persistence of its recent error",
}
RECENT_S = 3600.0          # the recent-error baseline's "recent": the last hour of fixes (at most l_e)
# baselines computed by their own stage, on the main splits only (not the split studies)
EXTERNAL_BASELINES = {"opendrift_leeway": "OpenDrift Leeway"}
OPENDRIFT_OFF = ("OpenDrift's Leeway is off for this dataset (`datasets.{dataset}.baselines.opendrift: false`): "
                 "it is not among the baselines below.")


def external_baselines(opendrift: bool) -> dict[str, str]:
    """The baselines run by another program (OpenDrift's Leeway), unless switched off."""
    return dict(EXTERNAL_BASELINES) if opendrift else {}
# the classic rule of thumb, no fit (the drifter sets' sanity baseline)
RULE_BASELINES = {"wind_fraction": "Current + fixed wind fraction (no fit)"}


def displacement(ds: xr.Dataset) -> np.ndarray:
    """(W, l_d, 2) observed displacement from the position at the origin (m)."""
    return ds.y_out.values - (ds.origin.values[:, None] if ds.attrs["inputs"] == "paper" else 0.0)


def ls_velocity(track: np.ndarray, dt: float) -> np.ndarray:
    """(W, 2) slope of the least-squares line through each window's fixes (W, L, 2) spaced ``dt``."""
    t = np.arange(track.shape[1]) * dt
    tc = t - t.mean()
    return np.einsum("l,wlx->wx", tc, track - track.mean(axis=1, keepdims=True)) / np.sum(tc ** 2)


def persistence(ds: xr.Dataset, least_squares: bool) -> np.ndarray:
    """(W, l_d, 2) constant-velocity forecasts in absolute metres (mode-independent)."""
    track = ds.track_enc.values.astype(float)
    if not least_squares:
        return two_fix_persistence(track[:, -2], track[:, -1], ds.sizes["lead"])
    v = ls_velocity(track, float(ds.attrs["t_h_s"]))
    return track[:, -1][:, None] + ds.lead.values[None, :, None] * v[:, None]


def leeway_regressors(ds: xr.Dataset, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """(current integral (W, l_d, 2), regressors (W, l_d, 4 terms, 2)) since the origin."""
    m = list(ds.mode.values).index(mode)
    q = ds.forcing_integral.values[:, m]                       # (W, L, 5, 2)
    terms = [INTEGRANDS.index(n) for n in ("wind", "wind_unit", "wind_cross", "wind_unit_cross")]
    return q[:, :, INTEGRANDS.index("current")], q[:, :, terms]


def fit_leeway(reg: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(a_d, b_d, a_c, b_c) minimising |reg . c - target|^2 over every window, lead and component."""
    A = np.moveaxis(reg, -2, -1).reshape(-1, reg.shape[-2])
    c, *_ = np.linalg.lstsq(A, target.reshape(-1), rcond=None)
    return c


def per_window(ds: xr.Dataset, c: np.ndarray) -> np.ndarray:
    """(W, 4) leeway coefficients of every window: ``c`` (4,) for all of them, or (W, 4) as given."""
    c = np.asarray(c, float)
    return np.broadcast_to(c, (ds.sizes["window"], 4)) if c.ndim == 1 else c


def category_law(cat) -> np.ndarray:
    """(a_d, b_d, a_c, b_c) of a leeway category (:class:`leeway.leeway_table.LeewayCategory`) in this
    module's law: its downwind line, and the mean of its two crosswind sides (the crosswind leeway
    expected of an object as likely on either tack), to the right of downwind (OpenDrift's
    positive crosswind points left)."""
    return np.array([cat.dw_slope, cat.dw_offset, -(cat.cwr_slope + cat.cwl_slope) / 2,
                     -(cat.cwr_offset + cat.cwl_offset) / 2]) / 100.0


LAW_FITTED, LAW_CATEGORY = 0.0, 1.0


def category_laws(objects: list, p) -> np.ndarray | None:
    """(O, 4) the category law (:func:`category_law`) of each catalogue object: its own OpenDrift
    category, or the one params ``opendrift`` names for its kind; None (logged) when an object has
    neither, so that no category law competes with the fitted one."""

    from leeway.errors import ParamsError
    from leeway.leeway_table import category

    by_kind = {"inflatable": p.opendrift.inflatable, "rigid": p.opendrift.rigid}
    try:
        return np.stack([category_law(category(o.category(by_kind))) for o in objects])
    except ParamsError as exc:
        logging.getLogger("leeway.baselines").info("no category law for the recent-error baseline: %s", exc)
        return None


def law_coefficients(ds: xr.Dataset, c: np.ndarray) -> np.ndarray:
    """(W, 4) every window's leeway coefficients under a fold's ``recent_error`` row (a_d, b_d, a_c,
    b_c, T, law): the row's own (law 0), or the window's object's category law (law 1)."""
    if len(c) > 5 and c[5] == LAW_CATEGORY:
        return ds.category_law.values.astype(float)[ds.window_object.values]
    return per_window(ds, c[:4])


def leeway_forecast(ds: xr.Dataset, c: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(mode, n, l_d, 2) absolute forecasts of windows ``idx`` with leeway coefficients ``c`` (4,)
    or per window (W, 4)."""
    cw = per_window(ds, c)[idx]
    out = []
    for mode in FORCING_MODES:
        cur, reg = leeway_regressors(ds, mode)
        out.append(ds.origin.values[idx][:, None] + cur[idx] + np.einsum("wltx,wt->wlx", reg[idx], cw))
    return np.stack(out)


def leeway_folds(ds: xr.Dataset, groups: np.ndarray | None = None) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Per fold: (a_d, b_d, a_c, b_c), test indices, predictions (mode, n, l_d, 2) absolute m.

    ``groups`` (object,): the object category each object belongs to (the catalogue's kind); the
    coefficients of a fold are then fitted on the training windows of the held-out object's
    category only (its other objects and its own training windows), as a SAR planner picks the
    leeway table of the object's category.  None: one fit over every training window.
    """
    coefs, idx = leeway_coefficients(ds, groups)
    return coefs, idx, [leeway_forecast(ds, c, te).astype(np.float32) for c, te in zip(coefs, idx)]


def leeway_coefficients(ds: xr.Dataset, groups: np.ndarray | None = None) -> tuple[np.ndarray, list[np.ndarray]]:
    """Per fold: (a_d, b_d, a_c, b_c) fitted on its training windows (see :func:`leeway_folds`), and
    its test indices."""
    disp = displacement(ds)
    cur_h, reg_h = leeway_regressors(ds, "hindcast")
    coefs, idx = [], []
    for k in range(ds.sizes["fold"]):
        tr = fit_windows(ds, k, groups)
        if groups is not None and not np.any(np.asarray(groups)[ds.window_object.values[tr]] == np.asarray(groups)[k]):
            logging.getLogger("leeway.baselines").info(
                "fold %d (%s): no training window of its object's kind; the law is fitted on all %d training windows",
                k, str(ds.fold.values[k]), len(tr))
        coefs.append(fit_leeway(reg_h[tr], disp[tr] - cur_h[tr]))
        idx.append(np.flatnonzero(ds.role.values[k] == TEST))
    return np.stack(coefs), idx


def fit_windows(ds: xr.Dataset, k: int, groups: np.ndarray | None = None) -> np.ndarray:
    """Indices of fold ``k``'s training windows the physics is fitted on: all of them, or with
    ``groups`` those of objects in the held-out object's category -- or all of them where the fold
    trains on no object of that category (a new object whose kind no training object shares: the
    one law of every training object, as a planner without a table row for it would)."""
    tr = ds.role.values[k] == TRAIN
    if groups is not None:
        same = tr & (np.asarray(groups)[ds.window_object.values] == np.asarray(groups)[k])
        if same.any():
            return np.flatnonzero(same)
    return np.flatnonzero(tr)


def law_velocity_at_origin(ds: xr.Dataset, c: np.ndarray) -> np.ndarray:
    """(W, 2) velocity of the leeway law ``c`` ((4,) or per window (W, 4)) at each window's origin:
    current + the leeway of the wind at t0 (the persistence mode's forcing is the forcing at t0)."""
    from leeway.data.windows import integrands

    f = ds.forcing_lead.values[:, list(ds.mode.values).index("persistence"), 0].astype(float)   # (W, 4)
    q = integrands(f[:, :2], f[:, 2:])                                                         # (W, 5, 2)
    terms = [INTEGRANDS.index(n) for n in ("wind", "wind_unit", "wind_cross", "wind_unit_cross")]
    return q[:, INTEGRANDS.index("current")] + np.einsum("wtx,wt->wx", q[:, terms], per_window(ds, c))


def recent_velocity(ds: xr.Dataset, recent_s: float = RECENT_S) -> np.ndarray:
    """(W, 2) observed velocity over the last ``recent_s`` of encoder fixes (least squares, at least
    the last two fixes, at most all l_e)."""
    t_h = float(ds.attrs["t_h_s"])
    track = ds.track_enc.values.astype(float)
    n = int(min(track.shape[1], max(2, round(recent_s / t_h) + 1)))
    return ls_velocity(track[:, -n:], t_h)


def error_decay(tau: np.ndarray, T: float) -> np.ndarray:
    """T (1 - exp(-tau / T)): the displacement of an error velocity that decays with time scale T."""
    return T * -np.expm1(-tau / T)


def recent_error_fit(ds: xr.Dataset, groups: np.ndarray | None = None) -> tuple[np.ndarray, list[np.ndarray]]:
    """Per fold: (a_d, b_d, a_c, b_c, T, law) fitted on its training windows (of the held-out object's
    category, with ``groups``: T on the same windows as the law, whose residual it models), and its
    test indices.  a_d..b_c are the fitted law's; law 1: the objects' category laws (the windows'
    ``category_law``) did better on those windows than the fitted one, and are used instead."""
    coefs, idx = leeway_coefficients(ds, groups)
    tau = ds.lead.values.astype(float)
    t_h = float(ds.attrs["t_h_s"])
    grid = t_h * np.geomspace(0.25, 400.0, 33)
    disp = displacement(ds)
    v_obs = recent_velocity(ds)
    cur_h, reg_h = leeway_regressors(ds, "hindcast")
    laws = [LAW_FITTED] + [LAW_CATEGORY] * ("category_law" in ds)
    out_c = []
    for k in range(ds.sizes["fold"]):
        tr = fit_windows(ds, k, groups)
        best = None
        for law in laws:
            row = np.concatenate([coefs[k], [np.nan, law]])
            cw = law_coefficients(ds, row)
            r0 = v_obs - law_velocity_at_origin(ds, cw)                          # (W, 2)
            phys_h = cur_h[tr] + np.einsum("wltx,wt->wlx", reg_h[tr], cw[tr])    # (n, L, 2) displacement
            resid = disp[tr] - phys_h
            err = [np.mean((resid - r0[tr][:, None] * error_decay(tau, T)[None, :, None]) ** 2) for T in grid]
            j = int(np.argmin(err))
            if best is None or err[j] < best[0]:
                best = (err[j], float(grid[j]), law)
        out_c.append(np.concatenate([coefs[k], [best[1], best[2]]]))
    return np.stack(out_c), idx


def recent_error_folds(ds: xr.Dataset, groups: np.ndarray | None = None
                       ) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Per fold: (a_d, b_d, a_c, b_c, T, law), test indices, predictions (mode, n, l_d, 2) absolute m."""
    coefs, idx = recent_error_fit(ds, groups)
    preds = [recent_error_forecast(ds, law_coefficients(ds, c), float(c[4]), i).astype(np.float32)
             for c, i in zip(coefs, idx)]
    return coefs, idx, preds


def recent_error_forecast(ds: xr.Dataset, c: np.ndarray, T: float, idx: np.ndarray) -> np.ndarray:
    """(mode, n, l_d, 2) absolute forecasts of windows ``idx``: the leeway law ``c`` ((4,) or per
    window (W, 4)) plus its recent error (observed minus modelled velocity at t0) persisting with
    time scale ``T``."""
    tau = ds.lead.values.astype(float)
    r0 = (recent_velocity(ds) - law_velocity_at_origin(ds, c))[idx]
    return leeway_forecast(ds, c, idx) + (r0[:, None] * error_decay(tau, T)[None, :, None])[None]


def baseline_folds(name: str, ds: xr.Dataset, groups: np.ndarray | None = None
                   ) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray | None]:
    """(test indices, predictions (mode, n, l_d, 2), fitted coefficients or None) per fold."""
    if name == "leeway_fit":
        c, idx, preds = leeway_folds(ds, groups)
        return idx, preds, c
    if name == "recent_error":
        c, idx, preds = recent_error_folds(ds, groups)
        return idx, preds, c
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; expected one of {list(BASELINES)}")
    p = persistence(ds, least_squares=name == "persistence_ls")
    idx = [np.flatnonzero(ds.role.values[k] == TEST) for k in range(ds.sizes["fold"])]
    n_modes = ds.sizes["mode"]
    return idx, [np.broadcast_to(p[i][None], (n_modes,) + p[i].shape).astype(np.float32) for i in idx], None


def wind_fraction(ds: xr.Dataset, alpha: float) -> np.ndarray:
    """(mode, W, l_d, 2) absolute forecasts of the rule of thumb: the origin + int current +
    ``alpha`` int U10 (downwind), over each forcing mode's forcing after the origin."""
    q = ds.forcing_integral.values                                   # (W, mode, L, 5, 2)
    cur, wind = q[:, :, :, INTEGRANDS.index("current")], q[:, :, :, INTEGRANDS.index("wind")]
    return np.moveaxis(ds.origin.values[:, None, None] + cur + alpha * wind, 1, 0)
