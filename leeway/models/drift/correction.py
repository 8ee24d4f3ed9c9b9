"""The physics-plus-correction form of the forecast protocol: every neural model is a learned
correction of the best causal physics forecast.

The physics is the fold's ``recent_error`` baseline (:mod:`leeway.models.baselines`): the leeway
law fitted on the fold's training windows, or the objects' category laws where those did better
there, plus the persistence of its recent error
r0 T (1 - exp(-tau / T)), T fitted on the same windows.  It uses the fixes up to the origin and
the forcing-forecast mode's forcing after it, nothing else.  The network predicts the residual
truth - physics at every lead, in units of that lead's residual RMS over the fold's training
windows (``scale``: every lead weighs the same in the loss, the 1-h lead as much as the 24-h).
Its output layer starts at zero, so an untrained model *is* the physics, and early stopping on
the validation windows keeps the physics wherever training does not beat it.

Every vector the network reads or writes is in each window's **wind frame** (downwind and
crosswind of the wind at the origin, :func:`wind_frame`): the leeway law is, and a correction
learned in one weather's directions then holds when the wind turns (in east/north components the
lake's networks learned the first half's directions and were up to twice as wrong as the physics
on the second half).

The decoder is fed, at lead u, what is known at the origin about that lead: the mode's wind and
current there (standardised like the encoder's), the physics displacement (in units of the
lead's scale), the recent error r0 (in units of its RMS) and the lead's fraction of the horizon
(:data:`DECODER_INPUTS`).  No prediction is fed back: training computes exactly the forecast
the test makes, so the validation loss is the forecast's own error.

After training, the correction's **weight** per fold, forcing mode and lead, w in [0, 1], is
fitted on the fold's validation windows (:func:`correction_weights`): the forecast is
physics + w (network - physics).  Where the correction does not help on validation (often the
first leads, where the recent error already holds most of what is knowable) w shrinks it towards
the physics; w = 1 keeps the network's own forecast.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.data.windows import FORCING_MODES, TRAIN

DECODER_INPUTS = ("wind_east", "wind_north", "current_east", "current_north", "physics_east", "physics_north",
                  "recent_error_east", "recent_error_north", "lead_fraction", "persistence_mode")
N_DEC = len(DECODER_INPUTS)


def physics_arrays(ds: xr.Dataset, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The physics of every window under each fold's coefficients ``coef`` (K, 6: a_d, b_d, a_c,
    b_c, T, law): displacement from the origin (K, mode, W, l_d, 2) and recent error r0 (K, W, 2)."""
    from leeway.models.baselines import law_coefficients, law_velocity_at_origin, recent_error_forecast, recent_velocity

    every = np.arange(ds.sizes["window"])
    origin = ds.origin.values.astype(float)[None, :, None]
    v_obs = recent_velocity(ds)
    base = np.stack([recent_error_forecast(ds, law_coefficients(ds, c), float(c[4]), every) - origin for c in coef])
    r0 = np.stack([v_obs - law_velocity_at_origin(ds, law_coefficients(ds, c)) for c in coef])
    return base.astype(np.float32), r0.astype(np.float32)


def correction_weights(preds: list[np.ndarray], base: list[np.ndarray], truth: list[np.ndarray]) -> np.ndarray:
    """(K, mode, l_d) per fold: the weight w in [0, 1] of the learned correction c = forecast -
    physics that minimises sum |truth - physics - w c|^2 over the windows given (the validation
    windows) and both components: w = <c, r> / <c, c>, r = truth - physics, clipped to [0, 1].
    ``preds``, ``base`` (mode, n, l_d, 2) and ``truth`` (n, l_d, 2) per fold, absolute metres."""
    out = []
    for pr, b, t in zip(preds, base, truth):
        c, r = pr - b, t[None] - b
        num, den = (c * r).sum(axis=(1, 3)), (c * c).sum(axis=(1, 3))
        out.append(np.where(den > 0, np.clip(num / np.where(den > 0, den, 1.0), 0.0, 1.0), 1.0))
    return np.stack(out).astype(np.float32)


def weighted(preds: list[np.ndarray], base: list[np.ndarray], weight: np.ndarray) -> list[np.ndarray]:
    """physics + w (forecast - physics) per fold (shapes as :func:`correction_weights`)."""
    return [b + weight[k][:, None, :, None] * (pr - b) for k, (pr, b) in enumerate(zip(preds, base))]


def cross_fitted(preds: list[np.ndarray], base: list[np.ndarray], truth: list[np.ndarray],
                 first: list[np.ndarray]) -> list[np.ndarray]:
    """The weighted forecasts of the windows given, each half (``first[k]`` True / False) weighted
    with the weights fitted on the other half: what the validation windows say of the weighted
    model without scoring the weights on the windows they were fitted on."""
    out = []
    for pr, b, t, a in zip(preds, base, truth, first):
        o = pr.copy()
        for fit, use in ((a, ~a), (~a, a)):
            w = correction_weights([pr[:, fit]], [b[:, fit]], [t[fit]])
            o[:, use] = weighted([pr[:, use]], [b[:, use]], w)[0]
        out.append(o)
    return out


def fit_physics(ds: xr.Dataset, groups: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per fold, from its training windows only: the physics' coefficients ``coef`` (K, 5), its
    forecasts ``base`` and recent errors ``r0`` of every window, the residual RMS per lead
    ``scale`` (K, l_d, m) and the RMS of r0 ``r0_scale`` (K,, m/s)."""
    from leeway.models.baselines import displacement, recent_error_fit

    coef, _ = recent_error_fit(ds, groups)
    base, r0 = physics_arrays(ds, coef)
    disp = displacement(ds)
    h = FORCING_MODES.index("hindcast")
    scale, r0_scale = [], []
    for k in range(ds.sizes["fold"]):
        tr = ds.role.values[k] == TRAIN
        scale.append(np.sqrt(np.mean((disp[tr] - base[k, h, tr]) ** 2, axis=(0, 2))))
        r0_scale.append(np.sqrt(np.mean(r0[k, tr] ** 2)))
    scale = np.maximum(np.stack(scale), 1e-3).astype(np.float32)
    return {"coef": coef, "base": base, "r0": r0, "scale": scale,
            "r0_scale": np.maximum(np.array(r0_scale), 1e-6).astype(np.float32)}


def decoder_inputs(forcing: np.ndarray, base: np.ndarray, r0: np.ndarray, x_mean: np.ndarray, x_std: np.ndarray,
                   scale: np.ndarray, r0_scale: float, rot: np.ndarray) -> np.ndarray:
    """(mode, W, l_d, N_DEC) decoder inputs of one fold, in each window's wind frame (``rot``, see
    :func:`wind_frame`): ``forcing`` (W, mode, l_d, 4), ``base`` (mode, W, l_d, 2), ``r0`` (W, 2),
    the fold's encoder statistics of wind and current in the wind frame ``x_mean``/``x_std`` (4,),
    its per-lead ``scale`` (l_d,) and ``r0_scale``."""
    M, W, L = base.shape[:3]
    fw = np.concatenate([rotate(forcing[..., :2], rot), rotate(forcing[..., 2:], rot)], axis=-1)
    f = (np.moveaxis(fw, 1, 0) - x_mean) / x_std                               # (M, W, L, 4)
    phys = np.moveaxis(rotate(np.moveaxis(base, 0, 1), rot), 1, 0) / scale[None, None, :, None]
    rec = np.broadcast_to((rotate(r0, rot) / r0_scale)[None, :, None, :], (M, W, L, 2))
    frac = np.broadcast_to((np.arange(1, L + 1) / L)[None, None, :, None], (M, W, L, 1))
    pers = np.broadcast_to((np.array(FORCING_MODES) == "persistence").astype(float)[:M, None, None, None], (M, W, L, 1))
    return np.concatenate([f, phys, rec, frac, pers], axis=-1).astype(np.float32)


# the encoder inputs that are east/north vector pairs (in the networks' inputs: Table I without the
# clock, then the track): wind, current, air and water drag and lift, the track
VECTOR_PAIRS = ((0, 1), (2, 3), (4, 5), (6, 7), (8, 9), (10, 11), (14, 15))


def wind_frame(x: np.ndarray) -> np.ndarray:
    """(W, 2) cos, sin of each window's downwind direction at its origin (the wind of the last
    encoder step of ``x`` (W, l_e, F), east/north, m/s); (1, 0) where the wind is calm."""
    w = x[:, -1, :2].astype(float)
    s = np.hypot(w[:, 0], w[:, 1])
    return np.where(s[:, None] > 1e-6, w / np.maximum(s, 1e-6)[:, None], [1.0, 0.0]).astype(np.float32)


def rotate(v: np.ndarray, rot: np.ndarray, inverse: bool = False) -> np.ndarray:
    """East/north vectors ``v`` (W, ..., 2) into each window's wind frame (downwind, crosswind to the
    left) given ``rot`` (W, 2) = (cos, sin); ``inverse``: back to east/north."""
    c = rot[:, 0].reshape((-1,) + (1,) * (v.ndim - 2))
    s = rot[:, 1].reshape((-1,) + (1,) * (v.ndim - 2)) * (-1.0 if inverse else 1.0)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)


def to_wind_frame(x: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Encoder inputs (W, l_e, F) with every vector pair of :data:`VECTOR_PAIRS` in the wind frame."""
    out = x.copy()
    for a, b in VECTOR_PAIRS:
        if b < x.shape[-1]:
            out[..., [a, b]] = rotate(x[..., [a, b]], rot)
    return out


def window_dataset(origin: np.ndarray, track_enc: np.ndarray, forcing_lead: np.ndarray, forcing_integral: np.ndarray,
                   t_h: float, law: np.ndarray | None = None) -> xr.Dataset:
    """The variables the physics reads, for windows built outside the windows stage (the forecast
    tool): origin (W, 2), track_enc (W, l_e, 2), forcing_lead (W, mode, l_d, 4), forcing_integral
    (W, mode, l_d, 5, 2) and the object's category law (4,) (the windows' ``category_law``)."""
    l_d = forcing_lead.shape[2]
    laws = {} if law is None else {"category_law": (("object", "leeway_term"), np.asarray(law, float)[None]),
                                   "window_object": ("window", np.zeros(len(origin), np.int64))}
    return xr.Dataset(
        {"origin": (("window", "xy"), origin), "track_enc": (("window", "step", "xy"), track_enc),
         "forcing_lead": (("window", "mode", "lead", "forcing"), forcing_lead),
         "forcing_integral": (("window", "mode", "lead", "integrand", "xy"), forcing_integral),
         "y_out": (("window", "lead", "xy"), np.zeros((len(origin), l_d, 2))), **laws},
        coords={"mode": list(FORCING_MODES), "lead": np.arange(1, l_d + 1) * float(t_h)},
        attrs={"t_h_s": t_h, "inputs": "forecast"})
