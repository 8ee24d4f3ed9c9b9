"""Multi-modal numeric features of Table I from observations and object coefficients (paper §II-C).

The object's velocity comes from its observed drift by a Savitzky-Golay derivative
(local quadratic fit over ``velocity_window_s``), which differentiates and smooths the GPS
noise in one step.  Relative velocities are ``v_fluid - v_object`` (the paper's
ṽ_i = v_i - v); the forces on the object follow :mod:`leeway.forces` (drag along the relative
flow, lift 90 degrees counter-clockwise of it).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from scipy.signal import savgol_filter

from leeway.forces import RHO_AIR, RHO_WATER, drag, lift
from leeway.objects import LeewayObject

# the 15 numeric inputs of Table I, in the order the windows use them
NUMERIC_FEATURES = (
    "wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps",
    "drag_air_east_n", "drag_air_north_n", "drag_water_east_n", "drag_water_north_n",
    "lift_air_east_n", "lift_air_north_n", "lift_water_east_n", "lift_water_north_n",
    "time_s", "mass_kg", "submersion_rate",
)


def drift_velocity(drift: np.ndarray, dt: float, window_s: float, polyorder: int = 2) -> np.ndarray:
    """Savitzky-Golay first derivative along axis 0 (m/s) of a drift series (m)."""
    n = drift.shape[0]
    win = int(round(window_s / dt)) | 1  # odd number of samples
    win = min(win, n if n % 2 else n - 1)
    if win <= polyorder:
        raise ValueError(f"velocity window of {window_s} s holds only {win} samples (need > {polyorder})")
    return savgol_filter(drift, win, polyorder, deriv=1, delta=dt, axis=0, mode="interp")


def build_features(obs: xr.Dataset, coef: xr.Dataset, objects: list[LeewayObject],
                   velocity_window_s: float) -> xr.Dataset:
    """Table I features (time x object) with units."""
    ids = [str(o) for o in obs.object.values]
    by_id = {o.id: o for o in objects}
    missing = [i for i in ids if i not in by_id or i not in list(map(str, coef.object.values))]
    if missing:
        raise ValueError(f"no catalogue entry or coefficients for objects {missing}")
    coef = coef.sel(object=ids)
    t = obs.time.values
    dt = float(np.median(np.diff(t)))
    de, dn = obs.drift_east_m.values, obs.drift_north_m.values
    ve = drift_velocity(de, dt, velocity_window_s)
    vn = drift_velocity(dn, dt, velocity_window_s)
    wa_e, wa_n = obs.wind_east_mps.values[:, None], obs.wind_north_mps.values[:, None]
    cw_e, cw_n = obs.current_east_mps.values[:, None], obs.current_north_mps.values[:, None]
    ra_e, ra_n = wa_e - ve, wa_n - vn
    rw_e, rw_n = cw_e - ve, cw_n - vn
    a_air = np.array([by_id[i].air_area_m2 for i in ids])
    a_wat = np.array([by_id[i].water_area_m2 for i in ids])
    da = drag(RHO_AIR, coef.cd_air.values, a_air, ra_e, ra_n)
    dw = drag(RHO_WATER, coef.cd_water.values, a_wat, rw_e, rw_n)
    la = lift(RHO_AIR, coef.cl_air.values, a_air, ra_e, ra_n)
    lw = lift(RHO_WATER, coef.cl_water.values, a_wat, rw_e, rw_n)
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
            "object_vel_east_mps": v(ve, "m s-1", "object velocity from the drift (Savitzky-Golay), east"),
            "object_vel_north_mps": v(vn, "m s-1", "object velocity from the drift (Savitzky-Golay), north"),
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
            "mass_kg": v([by_id[i].mass_kg for i in ids], "kg", "object mass m_o"),
            "submersion_rate": v([by_id[i].submersion_rate for i in ids], "1", "submersion rate gamma = A_w/(A_w + A_a)"),
            "drift_east_m": v(de, "m", "drift d^x, east of the site origin (target)"),
            "drift_north_m": v(dn, "m", "drift d^y, north of the site origin (target)"),
        },
        coords={"time": obs.time, "object": obs.object},
        attrs={"velocity": f"Savitzky-Golay derivative, quadratic, {velocity_window_s:g} s window",
               "sign_convention": "relative velocity = v_fluid - v_object; forces act on the object: "
                                  "drag along the relative flow, lift 90 deg counter-clockwise of it",
               "numeric_features": ",".join(NUMERIC_FEATURES)},
    )
    return ds
