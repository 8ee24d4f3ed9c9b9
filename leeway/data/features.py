"""Multi-modal numeric features of Table I from observations and object coefficients (paper §II-C).

The object's velocity comes from its observed drift by a *causal* least-squares derivative: at
each time a polynomial (degree ``polyorder``, default 1: a straight line) fitted to the fixes of
the last ``velocity_window_s`` seconds, differentiated at its newest point.  It uses no fix after
the time it is reported for (the forecast contract, README), unlike a centred Savitzky-Golay
derivative, which reaches half a window into the future (:func:`centred_velocity` is kept only
so the no-future test can show that it fails).  Relative velocities are ``v_fluid - v_object``
(the paper's ṽ_i = v_i - v); the forces on the object follow :mod:`leeway.drag` (drag along
the relative flow, lift 90 degrees counter-clockwise of it).

:func:`table_i_rows` computes the 15 inputs from wind, current and the object's velocity with
any array namespace, so the rollouts of the one-step models (:mod:`leeway.models.drift.inference`)
rebuild the inputs of their lead times from their *own predicted* motion with the same code.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.lib.stride_tricks import sliding_window_view
from scipy.signal import savgol_coeffs, savgol_filter

from leeway.data.catalogue import CatalogueObject
from leeway.drag import RHO_AIR, RHO_WATER
from leeway.errors import ArtifactError

# the 15 numeric inputs of Table I, in the order the windows use them
NUMERIC_FEATURES = (
    "wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps",
    "drag_air_east_n", "drag_air_north_n", "drag_water_east_n", "drag_water_north_n",
    "lift_air_east_n", "lift_air_north_n", "lift_water_east_n", "lift_water_north_n",
    "time_s", "mass_kg", "submersion_rate",
)
# per-object force factors 1/2 rho C A of air drag, water drag, air lift, water lift (N s^2 m^-2)
FORCE_FACTORS = ("k_drag_air", "k_drag_water", "k_lift_air", "k_lift_water")


def force_factors(cd_air, cd_water, cl_air, cl_water, air_area, water_area) -> np.ndarray:
    """(..., 4) factors 1/2 rho C A in the order of ``FORCE_FACTORS``."""
    return np.stack([0.5 * RHO_AIR * np.asarray(cd_air) * air_area, 0.5 * RHO_WATER * np.asarray(cd_water) * water_area,
                     0.5 * RHO_AIR * np.asarray(cl_air) * air_area, 0.5 * RHO_WATER * np.asarray(cl_water) * water_area],
                    axis=-1)


def table_i_rows(wind, current, velocity, k, time_s, mass, gamma, xp=np):
    """The 15 Table I inputs (..., 15) from wind, current and object velocity (..., 2), force
    factors ``k`` (..., 4), time, mass and submersion rate (...,).  ``xp``: numpy or jax.numpy."""
    ra, rw = wind - velocity, current - velocity
    sa = xp.sqrt(ra[..., 0] ** 2 + ra[..., 1] ** 2)
    sw = xp.sqrt(rw[..., 0] ** 2 + rw[..., 1] ** 2)
    da, dw = (k[..., 0] * sa)[..., None] * ra, (k[..., 1] * sw)[..., None] * rw
    la = (k[..., 2] * sa)[..., None] * xp.stack([-ra[..., 1], ra[..., 0]], axis=-1)
    lw = (k[..., 3] * sw)[..., None] * xp.stack([-rw[..., 1], rw[..., 0]], axis=-1)
    shape = da.shape[:-1]
    b = lambda a: xp.broadcast_to(a, shape)[..., None]
    return xp.concatenate([wind, current, da, dw, la, lw, b(time_s), b(mass), b(gamma)], axis=-1)


def causal_velocity(drift: np.ndarray, dt: float, window_s: float, polyorder: int = 1) -> np.ndarray:
    """Derivative (m/s) along axis 0 of a drift series (m) from the fixes at or before each time:
    a least-squares polynomial over the last ``window_s`` seconds, differentiated at its newest
    point (fewer points, and a lower degree where needed, at the start; 0 at the first sample)."""
    drift = np.asarray(drift, float)
    n = drift.shape[0]
    win = max(2, int(round(window_s / dt)) + 1)
    if polyorder < 1 or polyorder >= win:
        raise ValueError(f"velocity window of {window_s} s holds {win} samples: needs more than polyorder = {polyorder}")
    out = np.zeros_like(drift)
    if n >= win:
        c = savgol_coeffs(win, polyorder, deriv=1, delta=dt, pos=win - 1, use="dot")
        out[win - 1:] = np.tensordot(sliding_window_view(drift, win, axis=0), c, axes=([-1], [0]))
    for i in range(1, min(win - 1, n)):
        m = i + 1
        c = savgol_coeffs(m, min(polyorder, m - 1), deriv=1, delta=dt, pos=m - 1, use="dot")
        out[i] = np.tensordot(c, drift[: i + 1], axes=(0, 0))
    return out


def centred_velocity(drift: np.ndarray, dt: float, window_s: float, polyorder: int = 2) -> np.ndarray:
    """The centred Savitzky-Golay derivative the pipeline used to use: it reads half a window of
    fixes *after* each time, so it breaks the forecast contract.  Kept for the no-future test."""
    n = drift.shape[0]
    win = int(round(window_s / dt)) | 1
    win = min(win, n if n % 2 else n - 1)
    return savgol_filter(drift, win, polyorder, deriv=1, delta=dt, axis=0, mode="interp")


def build_features(obs: xr.Dataset, coef: xr.Dataset, objects: list[CatalogueObject],
                   velocity_window_s: float, velocity_polyorder: int = 1, velocity=causal_velocity) -> xr.Dataset:
    """Table I features (time x object) with units; every value at time t uses observations <= t
    (with the default ``velocity`` estimator)."""
    ids = [str(o) for o in obs.object.values]
    by_id = {o.id: o for o in objects}
    no_entry = [i for i in ids if i not in by_id]
    if no_entry:
        raise ArtifactError(f"data/objects.yaml: no catalogue entry for the observed objects {no_entry}")
    no_coef = [i for i in ids if i not in list(map(str, coef.object.values))]
    if no_coef:
        src = coef.encoding.get("source", "the coefficients")
        raise ArtifactError(f"{src}: no coefficients for the observed objects {no_coef} "
                            f"(it has {[str(o) for o in coef.object.values]}; re-run the coefficients stage)")
    coef = coef.sel(object=ids)
    t = obs.time.values
    dt = float(np.median(np.diff(t)))
    de, dn = obs.drift_east_m.values, obs.drift_north_m.values
    ve = velocity(de, dt, velocity_window_s, velocity_polyorder)
    vn = velocity(dn, dt, velocity_window_s, velocity_polyorder)
    wa_e, wa_n = obs.wind_east_mps.values[:, None], obs.wind_north_mps.values[:, None]
    cw_e, cw_n = obs.current_east_mps.values[:, None], obs.current_north_mps.values[:, None]
    ra_e, ra_n = wa_e - ve, wa_n - vn
    rw_e, rw_n = cw_e - ve, cw_n - vn
    a_air = np.array([by_id[i].air_area_m2 for i in ids])
    a_wat = np.array([by_id[i].water_area_m2 for i in ids])
    k = force_factors(coef.cd_air.values, coef.cd_water.values, coef.cl_air.values, coef.cl_water.values,
                      a_air, a_wat)
    mass = np.array([by_id[i].mass_kg for i in ids])
    gamma = np.array([by_id[i].submersion_rate for i in ids])
    wind = np.broadcast_to(np.stack([wa_e, wa_n], -1), ve.shape + (2,))
    cur = np.broadcast_to(np.stack([cw_e, cw_n], -1), ve.shape + (2,))
    rows = table_i_rows(wind, cur, np.stack([ve, vn], -1), k[None], t[:, None], mass[None], gamma[None])
    da, dw, la, lw = (np.moveaxis(rows[..., j:j + 2], -1, 0) for j in (4, 6, 8, 10))
    shape = (t.size, len(ids))
    TO = ("time", "object")

    def v(data, units, long_name, dims=TO):
        return (dims, np.broadcast_to(np.asarray(data, float), shape if dims == TO else (len(ids),)).copy(),
                {"units": units, "long_name": long_name})

    ds = xr.Dataset(
        {
            "wind_east_mps": v(wa_e, "m s-1", "10 m wind v_a, east"),
            "wind_north_mps": v(wa_n, "m s-1", "10 m wind v_a, north"),
            "current_east_mps": v(cw_e, "m s-1", "water current v_w, east"),
            "current_north_mps": v(cw_n, "m s-1", "water current v_w, north"),
            "object_vel_east_mps": v(ve, "m s-1", "object velocity from the drift (causal least squares), east"),
            "object_vel_north_mps": v(vn, "m s-1", "object velocity from the drift (causal least squares), north"),
            "rel_air_east_mps": v(ra_e, "m s-1", "relative air velocity v_a - v, east"),
            "rel_air_north_mps": v(ra_n, "m s-1", "relative air velocity v_a - v, north"),
            "rel_water_east_mps": v(rw_e, "m s-1", "relative water velocity v_w - v, east"),
            "rel_water_north_mps": v(rw_n, "m s-1", "relative water velocity v_w - v, north"),
            "drag_air_east_n": v(da[0], "N", "air drag D_a on the object, east"),
            "drag_air_north_n": v(da[1], "N", "air drag D_a on the object, north"),
            "drag_water_east_n": v(dw[0], "N", "water drag D_w on the object, east"),
            "drag_water_north_n": v(dw[1], "N", "water drag D_w on the object, north"),
            "lift_air_east_n": v(la[0], "N", "air lift L_a on the object, east"),
            "lift_air_north_n": v(la[1], "N", "air lift L_a on the object, north"),
            "lift_water_east_n": v(lw[0], "N", "water lift L_w on the object, east"),
            "lift_water_north_n": v(lw[1], "N", "water lift L_w on the object, north"),
            "time_s": v(t[:, None], "s", "time T since the start of the record"),
            "mass_kg": v(mass, "kg", "object mass m_o"),
            "submersion_rate": v(gamma, "1", "submersion rate gamma = A_w/(A_w + A_a)"),
            "force_factor": (("object", "force_term"), k, {"units": "N s2 m-2",
                             "long_name": "1/2 rho C A of air drag, water drag, air lift, water lift"}),
            "drift_east_m": v(de, "m", "drift d^x, east of the site origin (target)"),
            "drift_north_m": v(dn, "m", "drift d^y, north of the site origin (target)"),
        },
        coords={"time": obs.time, "object": obs.object, "force_term": ("force_term", list(FORCE_FACTORS),
                                                                           {"units": "1", "long_name": "force factor"})},
        attrs={"velocity": f"{velocity.__name__}: degree {velocity_polyorder}, {velocity_window_s:g} s window",
               "sign_convention": "relative velocity = v_fluid - v_object; forces act on the object: "
                                  "drag along the relative flow, lift 90 deg counter-clockwise of it",
               "numeric_features": ",".join(NUMERIC_FEATURES)},
    )
    return ds
