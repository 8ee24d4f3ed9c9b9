"""The synthetic ocean drifter set: a seeded simulation written in the documented drifter format.

Per track (``ocean.tracks_per_type`` of every catalogue type; the first ``ocean.released_together``
of each type are joint releases -- track k of every type started within 1 km of the others in one
water, the same true and modelled forcing, as a campaign releases several types together -- and
the rest each in its own patch of ocean):

* **true wind**: a weather-scale 10 m wind (mean speed and direction of the track, two synoptic
  oscillations of ~``synoptic_period_h``) plus gusts (Ornstein-Uhlenbeck, ``gust_sigma_mps``,
  ``gust_time_h``);
* **true current**: a mean current, an M2 tidal ellipse (12.42 h), inertial oscillations at the
  local Coriolis frequency (clockwise in the north), a wind-driven (Ekman) part whose steady state is
  ``ekman_factor`` x U10 45 deg to the right of the wind, spun up as a damped slab (Pollard and
  Millard 1970; decay ``ekman_damping_days``): a change of wind sets it ringing at the inertial
  frequency, and unresolved motion (OU);
* **the wind sea** (``stokes_drift``): grown with the wind's duration over ``fetch_km`` (SPM growth,
  :mod:`leeway.data.sea_state`: it lags the wind by hours), its Stokes drift along the wind, averaged
  over the type's hidden draft (``draft_range_m``);
* **the object**: moves with the current (plus the Stokes drift) plus its leeway, the velocity at which air drag and lift
  balance water drag and lift, ``k_a |r_a| (1 + c_a R) r_a = k_w |u| (1 + c_w R) u`` (u the leeway,
  r_a the wind relative to the object, k = 1/2 rho C_D A, c = C_L / C_D, R a 90 deg rotation) --
  with each type's *hidden* true coefficients (drawn from ``cd_range`` / ``cl_abs_max`` and spread
  per track by ``coefficient_spread``), not the catalogue's; the lift changes side when the object
  jibes (a telegraph process, mean time ``jibe_time_h``);
* **the fixes**: hourly, with time jitter, GPS noise, dropped fixes and outages (gaps);
* **the forcing handed to the forecaster** (what the files carry): a *model* of the truth -- wind
  with a speed bias, a direction bias, a timing error and noise; current with an error in the
  mean, the tide's phase and amplitude wrong, only part of the inertial oscillation, the Ekman
  part from the model's own wind, and noise.  The errors are params (``ocean.model_*``) and are
  stated in the README.

The truth (true forcing and positions every ``dt_s``) goes to a separate file for figures only.
The wind sea, the slab's ringing and the drafts are in the truth only: the forecaster's forcing is
wind and current.
"""

from __future__ import annotations

import logging
from datetime import datetime

import numpy as np
import xarray as xr

from leeway.data import sea_state
from leeway.drag import RHO_AIR, RHO_WATER
from leeway.geo import LocalFrame

log = logging.getLogger("leeway.ocean")

M2_H = 12.4206
OMEGA = 7.2921e-5
RELEASE_RADIUS_M = 1000.0      # the objects of a joint release start within this distance of each other


def ou(rng, n, dt, sigma, tau, dims=2):
    """An Ornstein-Uhlenbeck series (n, dims) with stationary std ``sigma`` and time scale ``tau`` (s)."""
    a = np.exp(-dt / tau)
    x = np.zeros((n, dims))
    x[0] = rng.normal(0, sigma, dims)
    e = rng.normal(0, sigma * np.sqrt(1 - a * a), (n, dims))
    for i in range(1, n):
        x[i] = a * x[i - 1] + e[i]
    return x


def rot(v, deg):
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def leeway_velocity(wind, ka, kw, ca, cw, iters=30):
    """(N, 2) leeway u (object velocity relative to the water) balancing air and water drag + lift."""
    R = np.array([[0.0, -1.0], [1.0, 0.0]])
    Ma, Mw = np.eye(2) + ca[:, None, None] * R, np.eye(2) + cw[:, None, None] * R
    u = np.sqrt(ka / kw)[:, None] * wind
    for _ in range(iters):
        ra = wind - u
        na = np.maximum(np.linalg.norm(ra, axis=1), 1e-9)[:, None]
        nu = np.maximum(np.linalg.norm(u, axis=1), 1e-9)[:, None]
        F = ka[:, None] * na * np.einsum("nij,nj->ni", Ma, ra) - kw[:, None] * nu * np.einsum("nij,nj->ni", Mw, u)
        Ja = na[:, :, None] * np.eye(2) + ra[:, :, None] * ra[:, None, :] / na[:, :, None]
        Ju = nu[:, :, None] * np.eye(2) + u[:, :, None] * u[:, None, :] / nu[:, :, None]
        J = -ka[:, None, None] * Ma @ Ja - kw[:, None, None] * Mw @ Ju
        u = u - np.linalg.solve(J, F[:, :, None])[:, :, 0]
    return u


def hidden_coefficients(types, oc, seed):
    """Per type the simulator's own true C_D (air, water), |C_L| and draft (m) (hidden from the forecaster)."""
    rng, drafts = np.random.default_rng([seed, 31]), np.random.default_rng([seed, 33])
    coef = {t.id: (rng.uniform(*oc.cd_range), rng.uniform(*oc.cd_range), rng.uniform(0, oc.cl_abs_max)) for t in types}
    return {t.id: (*coef[t.id], drafts.uniform(*oc.draft_range_m)) for t in types}


def wind_driven(forcing, dt, f, damping_days):
    """The wind-driven current of a damped slab (Pollard and Millard 1970) whose steady state is
    ``forcing`` (n, 2): ``dZ/dt = -(r + i f)(Z - Z_ss)``, integrated exactly over each step with the
    step's mean forcing, from the steady state of the first sample; ``damping_days`` None: ``forcing``."""
    if damping_days is None:
        return forcing
    z_ss = forcing[:, 0] + 1j * forcing[:, 1]
    decay = np.exp(-(1.0 / (damping_days * 86400.0) + 1j * f) * dt)
    z = np.empty_like(z_ss)
    z[0] = z_ss[0]
    for i in range(1, len(z)):
        target = 0.5 * (z_ss[i] + z_ss[i - 1])
        z[i] = target + (z[i - 1] - target) * decay
    return np.stack([z.real, z.imag], 1)


def simulate_track(rng, otype, coef, oc, epoch_s, env=None):
    """One track: truth every dt_s and the file's fixes with modelled forcing (dicts of arrays).

    ``env`` draws the water (release point, true wind and current, the forcing model's errors) and
    ``rng`` the object (its drag spread, jibes, release offset, fixes); the tracks of a joint
    release share one ``env`` stream: they start within ``RELEASE_RADIUS_M`` of each other in the same
    water, as a campaign releases several types together.  ``env=None``: the track's own water."""
    env = rng if env is None else env
    dt, n = oc.dt_s, int(round(oc.duration_h * 3600 / oc.dt_s)) + 1
    t = np.arange(n) * dt
    lat0 = env.uniform(*oc.lat_range)
    lon0 = env.uniform(*oc.lon_range)
    f = 2 * OMEGA * np.sin(np.deg2rad(lat0))
    # true wind: mean + two synoptic oscillations + gusts
    U = env.uniform(*oc.wind_speed_range)
    wdir = env.uniform(0, 360)
    mean_w = U * np.array([np.sin(np.deg2rad(wdir)), np.cos(np.deg2rad(wdir))])

    def synoptic(tt):
        out = np.zeros((len(tt), 2))
        for k in range(2):
            P = oc.synoptic_period_h * 3600 * rng_syn[k, 0]
            out += oc.synoptic_amp_mps * np.stack([np.cos(2 * np.pi * tt / P + rng_syn[k, 1]),
                                                    np.sin(2 * np.pi * tt / P + rng_syn[k, 2])], 1) / np.sqrt(2)
        return out
    rng_syn = np.column_stack([env.uniform(0.7, 1.3, 2), env.uniform(0, 2 * np.pi, 2), env.uniform(0, 2 * np.pi, 2)])
    gust = ou(env, n, dt, oc.gust_sigma_mps, oc.gust_time_h * 3600)
    wind = mean_w + synoptic(t) + gust
    # before the start: the weather-scale wind alone, growing the wind sea from calm and running the slab
    # from its steady state (ocean.sea_spinup_h)
    n_spin = int(round(oc.sea_spinup_h * 3600 / dt))
    wind_spun = np.concatenate([mean_w + synoptic((np.arange(n_spin) - n_spin) * dt), wind]) if n_spin else wind
    # true current: mean + M2 ellipse + inertial + Ekman + unresolved
    cs, cdir = env.uniform(*oc.current_speed_range), env.uniform(0, 360)
    mean_c = cs * np.array([np.sin(np.deg2rad(cdir)), np.cos(np.deg2rad(cdir))])
    A_t = env.uniform(*oc.tide_amp_range)
    minor, orient, ph_t = env.uniform(-0.5, 0.5), env.uniform(0, 180), env.uniform(0, 2 * np.pi)
    w_t = 2 * np.pi / (M2_H * 3600)

    def tide(tt, phase_err=0.0, amp=1.0):
        ph = w_t * (tt - phase_err) + ph_t
        return amp * rot(np.stack([A_t * np.cos(ph), A_t * minor * np.sin(ph)], 1), orient)
    A_i, ph_i = env.uniform(*oc.inertial_amp_range), env.uniform(0, 2 * np.pi)

    def inertial(tt, frac=1.0, phase=0.0):
        ph = -f * tt + ph_i + phase                       # clockwise in the northern hemisphere
        return frac * A_i * np.stack([np.cos(ph), np.sin(ph)], 1)
    ekman = lambda w: oc.ekman_factor * rot(w, -45.0)
    unresolved = ou(env, n, dt, oc.unresolved_sigma_mps, oc.unresolved_time_h * 3600)
    current = mean_c + tide(t) + inertial(t) + wind_driven(ekman(wind_spun), dt, f, oc.ekman_damping_days)[n_spin:] \
        + unresolved
    # the forcing model's errors: drawn once for the water, on the hour (read at each track's fix times)
    hours = np.arange(0, oc.duration_h * 3600 + 1e-6, 3600.0)
    wind_noise = ou(env, len(hours), 3600.0, oc.model_wind_noise_mps, oc.model_wind_noise_time_h * 3600)
    err_dir = env.uniform(0, 2 * np.pi)
    inertial_err = env.uniform(-1, 1) * oc.model_inertial_phase_error_deg * np.pi / 180
    current_noise = ou(env, len(hours), 3600.0, oc.model_current_noise_mps, oc.model_current_noise_time_h * 3600)
    # the object: current + leeway from the hidden coefficients, lift side switched by jibes
    cda, cdw, cl, draft = coef
    spread = lambda: 1 + oc.coefficient_spread * rng.uniform(-1, 1)
    ka = 0.5 * RHO_AIR * cda * spread() * otype.air_area_m2
    kw = 0.5 * RHO_WATER * cdw * spread() * otype.water_area_m2
    side = np.where(rng.random() < 0.5, 1.0, -1.0) * np.ones(n)
    flips = rng.random(n) < dt / (oc.jibe_time_h * 3600)
    side = side * np.cumprod(np.where(flips, -1.0, 1.0))
    c_l = cl * side
    stokes = np.zeros_like(wind)
    if oc.stokes_drift:                                 # the wind sea's Stokes drift along the wind, over the draft
        speed = np.linalg.norm(wind_spun, axis=1)
        hs, tp = sea_state.grow(speed, dt, oc.fetch_km * 1000.0, 0.0)
        hs, tp, speed = hs[n_spin:], tp[n_spin:], speed[n_spin:]
        k = (2 * np.pi / tp) ** 2 / sea_state.G
        us = sea_state.stokes_drift(hs, tp) * sea_state.depth_mean(k, draft, 2.0)
        stokes = us[:, None] * wind / np.maximum(speed, 1e-9)[:, None]
    water = current + stokes
    u = leeway_velocity(wind - water, np.full(n, ka), np.full(n, kw), c_l / cda, c_l / cdw)
    vel = water + u
    pos = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt, axis=0)])
    if env is not rng:                                  # a joint release: this object's own spot near the others
        r, a = RELEASE_RADIUS_M * np.sqrt(rng.random()), rng.uniform(0, 2 * np.pi)
        lat0, lon0, _ = LocalFrame(lat0, lon0).to_geodetic(r * np.cos(a), r * np.sin(a))
        lat0, lon0 = float(lat0), float(lon0)
    # fixes: hourly with jitter, dropouts and outages, GPS noise
    nominal = hours
    tf = nominal + np.clip(rng.normal(0, oc.fix_jitter_s, len(nominal)), -3 * oc.fix_jitter_s, 3 * oc.fix_jitter_s)
    tf = np.clip(tf, 0, t[-1])
    keep = rng.random(len(tf)) >= oc.fix_dropout
    if rng.random() < oc.outage_probability:
        a = rng.uniform(0.2, 0.8) * oc.duration_h
        keep &= ~((nominal >= a * 3600) & (nominal < (a + rng.uniform(*oc.outage_h)) * 3600))
    keep[0] = True
    tf = tf[keep]
    at = lambda x, tt=t: np.stack([np.interp(tf, tt, x[:, j]) for j in range(x.shape[1])], 1)
    fix = at(pos) + rng.normal(0, oc.gps_sigma_m, (len(tf), 2))
    frame = LocalFrame(lat0, lon0)
    flat, flon, _ = frame.to_geodetic(fix[:, 0], fix[:, 1])
    # the forecaster's forcing: a model of the truth with the stated errors
    wind_model = rot(mean_w + synoptic(tf - oc.model_wind_timing_error_h * 3600), oc.model_wind_dir_bias_deg)
    wind_model = (1 + oc.model_wind_speed_bias) * wind_model + at(wind_noise, hours)
    cur_model = (mean_c + oc.model_mean_current_error_mps * np.array([np.cos(err_dir), np.sin(err_dir)])
                 + tide(tf, oc.model_tide_phase_error_h * 3600, 1 + oc.model_tide_amp_error)
                 + inertial(tf, oc.model_inertial_fraction, inertial_err) + ekman(wind_model) + at(current_noise, hours))
    truth = {"t": epoch_s + t, "wind": wind, "current": current, "stokes": stokes, "velocity": vel, "pos": pos,
             "leeway": u, "lat0": lat0, "lon0": lon0}
    fixes = {"t": epoch_s + tf, "lat": flat, "lon": flon, "wind": wind_model, "current": cur_model}
    return truth, fixes


def track_streams(seed: int, j: int, k: int, released_together: int):
    """(object, water) random streams of track k of type j: the first ``released_together`` tracks
    of every type are joint releases (track k of each type in one water), the rest each in its own."""
    obj = np.random.default_rng([seed, 41, j, k])
    return obj, (np.random.default_rng([seed, 42, k]) if k < released_together else None)


def track_file(fixes: dict, otype: str, tid: str) -> xr.Dataset:
    """One track in the documented drifter format (CF trajectory, one file per track)."""
    A = lambda sn, u, n, **kw: {"standard_name": sn, "units": u, "long_name": n, **kw}
    return xr.Dataset(
        {"lat": ("time", fixes["lat"], A("latitude", "degrees_north", "latitude of the fix")),
         "lon": ("time", fixes["lon"], A("longitude", "degrees_east", "longitude of the fix")),
         "u10": ("time", fixes["wind"][:, 0], A("eastward_wind", "m s-1", "model 10 m wind, east", height="10 m")),
         "v10": ("time", fixes["wind"][:, 1], A("northward_wind", "m s-1", "model 10 m wind, north", height="10 m")),
         "uo": ("time", fixes["current"][:, 0], A("eastward_sea_water_velocity", "m s-1", "model surface current, east")),
         "vo": ("time", fixes["current"][:, 1], A("northward_sea_water_velocity", "m s-1", "model surface current, north")),
         "trajectory": ((), tid, {"cf_role": "trajectory_id", "long_name": "track identifier", "units": "1"})},
        coords={"time": ("time", fixes["t"], {"standard_name": "time", "units": "seconds since 1970-01-01T00:00:00Z",
                                             "calendar": "standard", "long_name": "time of the fix"})},
        attrs={"Conventions": "CF-1.11", "featureType": "trajectory", "object_type": otype, "trajectory_id": tid,
               "source": "leeway synthetic ocean set (stage simulate_ocean); forcing is a model with stated errors"})


def epoch_seconds(iso: str) -> float:
    return datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()


def truth_dataset(truths: list, types: list, hidden: dict) -> xr.Dataset:
    """The truth of the synthetic set (true forcing, positions, leeway on the simulator's steps, the
    hidden coefficients) from ``truths`` = [(track id, type id, truth, fixes)], for the figures; the
    forecaster never reads it."""
    A = lambda u, nm: {"units": u, "long_name": nm}
    st = lambda key, j: np.stack([tr[2][key][:, j] for tr in truths])
    return xr.Dataset(
        {"wind_east_mps": (("track", "time"), st("wind", 0), A("m s-1", "true 10 m wind, east")),
         "wind_north_mps": (("track", "time"), st("wind", 1), A("m s-1", "true 10 m wind, north")),
         "current_east_mps": (("track", "time"), st("current", 0), A("m s-1", "true surface current, east")),
         "current_north_mps": (("track", "time"), st("current", 1), A("m s-1", "true surface current, north")),
         "stokes_east_mps": (("track", "time"), st("stokes", 0), A("m s-1", "Stokes drift felt over the draft, east")),
         "stokes_north_mps": (("track", "time"), st("stokes", 1), A("m s-1", "Stokes drift felt over the draft, north")),
         "leeway_east_mps": (("track", "time"), st("leeway", 0),
                             A("m s-1", "true leeway (object - current - Stokes drift), east")),
         "leeway_north_mps": (("track", "time"), st("leeway", 1), A("m s-1", "true leeway, north")),
         "east_m": (("track", "time"), st("pos", 0), A("m", "true position east of the release")),
         "north_m": (("track", "time"), st("pos", 1), A("m", "true position north of the release")),
         "release_lat": ("track", np.array([tr[2]["lat0"] for tr in truths]), A("degrees_north", "release latitude")),
         "release_lon": ("track", np.array([tr[2]["lon0"] for tr in truths]), A("degrees_east", "release longitude")),
         "object_type": ("track", np.array([tr[1] for tr in truths], dtype=object), A("1", "catalogue type")),
         "hidden_cd_air": ("type", np.array([hidden[t.id][0] for t in types]), A("1", "hidden true air C_D")),
         "hidden_cd_water": ("type", np.array([hidden[t.id][1] for t in types]), A("1", "hidden true water C_D")),
         "hidden_cl_abs": ("type", np.array([hidden[t.id][2] for t in types]), A("1", "hidden true |C_L|")),
         "hidden_draft_m": ("type", np.array([hidden[t.id][3] for t in types]), A("m", "hidden true draft"))},
        coords={"track": ("track", [tr[0] for tr in truths], A("1", "track identifier")),
                "type": ("type", [t.id for t in types], A("1", "catalogue type")),
                "time": ("time", truths[0][2]["t"], A("seconds since 1970-01-01T00:00:00Z", "time (UTC)"))},
        attrs={"note": "the truth of the synthetic ocean set; the forecaster never reads this file"})


def log_forcing_errors(truths: list) -> None:
    """Log the forcing model's errors at the fixes (what the README states): wind and current RMS and mean."""
    werr, cerr = [], []
    for _, _, truth, fixes in truths:
        at = [np.stack([np.interp(fixes["t"], truth["t"], truth[k][:, j]) for j in range(2)], 1) for k in ("wind", "current")]
        werr.append(fixes["wind"] - at[0])
        cerr.append(fixes["current"] - at[1])
    werr, cerr = np.concatenate(werr), np.concatenate(cerr)
    log.info("forcing model errors at the fixes: wind RMS %.2f m/s (mean %s), current RMS %.3f m/s (mean %s); "
             "%d tracks, %d fixes", np.sqrt((werr ** 2).sum(1).mean()), np.round(werr.mean(0), 2).tolist(),
             np.sqrt((cerr ** 2).sum(1).mean()), np.round(cerr.mean(0), 3).tolist(), len(truths), len(werr))
