"""A physical simulation of the Lewisville Lake drift experiment (stands in for the paper's data).

The paper's measurements are not public.  This module integrates the motion of the five
objects under the air and water drag and lift of §II-C, with hidden "true" coefficients,
in a wind that gusts and turns, a slowly varying current and wind chop, and then writes
what the instruments would have logged (see :mod:`leeway.data.readers.lake_logs`).

Physics, per object (x = east, y = north):

    m (1 + c_a) dv/dt = D_a + L_a + D_w + L_w

with the forces of :mod:`leeway.drag` evaluated on the relative velocities
``v_a - v`` (10 m wind) and ``v_w + u_wave - v`` (current plus the orbital and Stokes-drift
velocity of the wind chop, a deep-water wave travelling downwind, averaged over the object's draft).  Water drag
makes the system stiff (time constants well below a second for the light inflatables),
so drag is integrated semi-implicitly (linearised about the current step), which is
unconditionally stable; lift is explicit.

What the simulated objects have that the feature force law (:mod:`leeway.data.features`) does not
-- so the models are not fitted to their own equation ("inverse crime"):

* **heading dynamics**: each object's axis sits at an angle alpha to the relative wind that
  relaxes (time ``yaw_time_s``) towards one of two stable equilibria +-``heading_equilibrium_deg``
  under random yaw torques (``heading_noise_deg``), so it *jibes* from one side to the other now
  and then.  Its lift coefficients follow the heading, C_L = |C_L0| sin 2alpha / sin 2alpha_0,
  so the crosswind side of the drift flips at a jibe; its drag grows with the angle,
  C_D = C_D0 (1 + 0.25 sin^2 alpha) / (1 + 0.25 sin^2 alpha_0);
* **its own wind**: each object feels the anemometer's wind with its own gusts
  (``object_gust_intensity``, ``object_gust_time_s``) and direction offset (``object_veer_deg``,
  ``object_veer_time_s``): the wind 20-40 m away is not the wind at the mast;
* **wave forcing**: orbital velocity and Stokes drift of the wind chop in the relative water flow,
  the chop growing with the wind's duration over ``fetch_m`` and so lagging the wind (SPM growth,
  :mod:`leeway.data.sea_state`), each felt over the object's hidden draft (``draft_range_m``): a
  young, short chop pushes a deep object less;
* **added mass** ``added_mass_coefficient``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy.signal import lfilter

from leeway.data import sea_state
from leeway.data.catalogue import CatalogueObject
from leeway.drag import RHO_AIR, RHO_WATER, lift
from leeway.geo import bearing_to_vector
from leeway.params import Experiment, Instruments
from leeway.wind import power_law

G = sea_state.G


@dataclass(frozen=True)
class Environment:
    """Forcing on the integration time grid ``t`` (seconds since the start)."""

    t: np.ndarray
    wind_speed_ref: np.ndarray  # at the anemometer height, m/s
    wind_from_deg: np.ndarray  # true bearing the wind blows from
    current_speed: np.ndarray  # m/s
    current_to_deg: np.ndarray  # true bearing the current flows towards


@dataclass(frozen=True)
class LakeRun:
    """Everything the simulation knows: forcing, hidden coefficients and the true motion."""

    env: Environment
    wind10_east: np.ndarray
    wind10_north: np.ndarray
    current_east: np.ndarray
    current_north: np.ndarray
    east: np.ndarray  # (time, object) true positions, m
    north: np.ndarray
    vel_east: np.ndarray
    vel_north: np.ndarray
    coefficients: dict[str, np.ndarray]  # cd_air, cl_air, cd_water, cl_water per object
    heading_rel_deg: np.ndarray | None = None  # (time, object) angle of the axis to the relative wind
    object_wind_east: np.ndarray | None = None  # (time, object) the 10 m wind each object feels
    object_wind_north: np.ndarray | None = None
    wave_height_m: np.ndarray | None = None  # (time,) the chop's significant height and peak period
    wave_period_s: np.ndarray | None = None


def _ou(rng: np.random.Generator, n: int, dt: float, tau: float, sigma: float) -> np.ndarray:
    """Stationary Ornstein-Uhlenbeck samples (std ``sigma``, correlation time ``tau``)."""
    a = np.exp(-dt / tau)
    xi = rng.standard_normal(n) * sigma * np.sqrt(1 - a * a)
    xi[0] = rng.standard_normal() * sigma
    return lfilter([1.0], [1.0, -a], xi)


def simulate_environment(exp: Experiment, rng: np.random.Generator) -> Environment:
    """Gusting, turning wind and slowly varying current within the paper's ranges."""
    t = np.arange(0.0, exp.duration_s + exp.dt_s / 2, exp.dt_s)
    n = t.size
    lo, hi = exp.wind_speed_min_mps, exp.wind_speed_max_mps
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    ph = rng.uniform(0, 2 * np.pi, 4)
    mean = mid + 0.55 * half * np.sin(2 * np.pi * t / 700.0 + ph[0]) \
        + 0.25 * half * np.sin(2 * np.pi * t / 230.0 + ph[1])
    gust = _ou(rng, n, exp.dt_s, exp.gust_time_s, exp.gust_intensity)
    speed = np.clip(mean * (1.0 + gust), lo, hi)
    wind_from = np.mod(exp.wind_from_deg + exp.wind_turn_deg * np.sin(2 * np.pi * t / 1100.0 + ph[2])
                       + _ou(rng, n, exp.dt_s, 30.0, 6.0), 360.0)
    clo, chi = exp.current_speed_min_mps, exp.current_speed_max_mps
    pc = rng.uniform(0, 2 * np.pi, 2)
    cur_speed = 0.5 * (clo + chi) + 0.45 * (chi - clo) * np.sin(2 * np.pi * t / exp.current_period_s + pc[0])
    cur_to = np.mod(exp.current_to_deg
                    + exp.current_turn_deg * np.sin(2 * np.pi * t / (0.7 * exp.current_period_s) + pc[1]),
                    360.0)
    return Environment(t, speed, wind_from, cur_speed, cur_to)


def draw_coefficients(exp: Experiment, n_objects: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The hidden true coefficients the objects drift with (never read downstream)."""
    lo, hi = exp.cd_range
    return {"cd_air": rng.uniform(lo, hi, n_objects), "cl_air": rng.uniform(-1, 1, n_objects) * exp.cl_abs_max,
            "cd_water": rng.uniform(lo, hi, n_objects), "cl_water": rng.uniform(-1, 1, n_objects) * exp.cl_abs_max,
            "draft_m": rng.uniform(*exp.draft_range_m, n_objects)}


def integrate_drift(env: Environment, objects: list[CatalogueObject], coef: dict[str, np.ndarray],
                    exp: Experiment, instruments: Instruments,
                    rng: np.random.Generator) -> LakeRun:
    """Integrate every object's motion over ``env.t`` (semi-implicit drag, explicit lift)."""
    dt = exp.dt_s
    n_obj = len(objects)
    mass = np.array([o.mass_kg for o in objects]) * (1.0 + exp.added_mass_coefficient)
    a_air = np.array([o.air_area_m2 for o in objects])
    a_wat = np.array([o.water_area_m2 for o in objects])
    w10 = power_law(env.wind_speed_ref, instruments.anemometer_height_m, 10.0, 0.10)
    # wind blows *from* wind_from: its velocity points the opposite way
    we, wn = bearing_to_vector(w10, env.wind_from_deg + 180.0)
    ce, cn = bearing_to_vector(env.current_speed, env.current_to_deg)
    # the wind chop, grown over the fetch under the 10 m wind (it lags the wind), a deep-water wave
    # travelling downwind: orbital velocity and Stokes drift, each averaged over the object's draft
    hs, tp = sea_state.grow(w10, dt, exp.fetch_m, sea_state.spun_up(w10[0], exp.sea_spinup_s, exp.fetch_m))
    omega = 2 * np.pi / tp
    k = omega ** 2 / G
    amp = hs / (2 * np.sqrt(2))                                   # the wave of the sea's energy
    draft = coef["draft_m"][None, :]
    orbital = (amp * omega)[:, None] * sea_state.depth_mean(k[:, None], draft, 1.0)
    stokes = sea_state.stokes_drift(hs, tp)[:, None] * sea_state.depth_mean(k[:, None], draft, 2.0)
    theta = np.concatenate([[0.0], np.cumsum(omega[:-1]) * dt])   # the wave's phase, its frequency changing
    ke, kn = bearing_to_vector(1.0, env.wind_from_deg + 180.0)  # unit propagation direction
    phase0 = rng.uniform(0, 2 * np.pi, n_obj)
    # each object's own wind: gusts and a direction offset about the anemometer's wind
    n_t = env.t.size
    gust = np.stack([_ou(rng, n_t, dt, exp.object_gust_time_s, exp.object_gust_intensity)
                     for _ in range(n_obj)], axis=1)
    veer = np.deg2rad(np.stack([_ou(rng, n_t, dt, exp.object_veer_time_s, exp.object_veer_deg)
                                for _ in range(n_obj)], axis=1))
    fac = np.clip(1.0 + gust, 0.0, None)
    owe = fac * (np.cos(veer) * we[:, None] - np.sin(veer) * wn[:, None])
    own = fac * (np.sin(veer) * we[:, None] + np.cos(veer) * wn[:, None])
    # heading: a double well in alpha (stable at +-alpha0), linearised relaxation rate 2 / yaw_time
    a0 = np.deg2rad(exp.heading_equilibrium_deg)
    tau = exp.yaw_time_s
    kick = 2.0 * np.deg2rad(exp.heading_noise_deg) / np.sqrt(tau) * np.sqrt(dt)
    alpha = a0 * np.where(rng.random(n_obj) < 0.5, -1.0, 1.0)
    xi = rng.standard_normal((n_t, n_obj))
    alphas = np.empty((n_t, n_obj))
    cl_a0, cl_w0 = np.abs(coef["cl_air"]), np.abs(coef["cl_water"])
    cd_norm = 1.0 + 0.25 * np.sin(a0) ** 2

    x = np.stack([np.arange(n_obj) * exp.release_spacing_m, np.zeros(n_obj)])  # (2, obj)
    v = np.stack([np.full(n_obj, ce[0]), np.full(n_obj, cn[0])])
    xs = np.empty((env.t.size, 2, n_obj))
    vs = np.empty_like(xs)
    for i in range(n_t):
        xs[i], vs[i] = x, v
        alphas[i] = alpha
        phase = theta[i] - k[i] * (ke[i] * x[0] + kn[i] * x[1]) + phase0
        u_orb = orbital[i] * np.cos(phase) + stokes[i]
        water = np.stack([ce[i] + u_orb * ke[i], cn[i] + u_orb * kn[i]])
        air = np.stack([owe[i], own[i]])
        rel_a, rel_w = air - v, water - v
        turn = np.sin(2 * alpha) / np.sin(2 * a0)
        cd_fac = (1.0 + 0.25 * np.sin(alpha) ** 2) / cd_norm
        ka = 0.5 * RHO_AIR * coef["cd_air"] * cd_fac * a_air
        kw = 0.5 * RHO_WATER * coef["cd_water"] * cd_fac * a_wat
        la = np.stack(lift(RHO_AIR, cl_a0 * turn, a_air, rel_a[0], rel_a[1]))
        lw = np.stack(lift(RHO_WATER, cl_w0 * turn, a_wat, rel_w[0], rel_w[1]))
        alpha = alpha - dt / tau * (alpha ** 3 / a0 ** 2 - alpha) + kick * xi[i]
        ca = ka * np.hypot(rel_a[0], rel_a[1])  # linearised drag: D ~ c (u_fluid - v_new)
        cw = kw * np.hypot(rel_w[0], rel_w[1])
        v = (mass / dt * v + ca * air + cw * water + la + lw) / (mass / dt + ca + cw)
        x = x + dt * v
    return LakeRun(env, we, wn, ce, cn, xs[:, 0], xs[:, 1], vs[:, 0], vs[:, 1], coef,
                   np.rad2deg(alphas), owe, own, hs, tp)


def simulate(exp: Experiment, instruments: Instruments, objects: list[CatalogueObject],
             seed: int) -> LakeRun:
    """The whole seeded experiment: forcing, hidden coefficients, true drift."""
    rng = np.random.default_rng([seed, 1])  # stream 1 of the master seed: the lake
    env = simulate_environment(exp, rng)
    coef = draw_coefficients(exp, len(objects), rng)
    return integrate_drift(env, objects, coef, exp, instruments, rng)


def session_experiment(exp: Experiment, k: int, rng: np.random.Generator) -> Experiment:
    """Session ``k``'s experiment: session 0 is ``exp`` itself (the paper's day); any other session
    draws its own weather about the paper's from the stated ranges (``experiment.session_*``): the
    mean wind direction, the wind speed range (the chop grows from that wind), the gustiness, the
    mean current direction and speed; it starts ``session_spacing_h`` after the one before it.
    The objects, instruments and every other knob are the same."""
    if k == 0:
        return exp
    from datetime import datetime, timedelta

    ws, cs = rng.uniform(*exp.session_wind_speed_scale), rng.uniform(*exp.session_current_speed_scale)
    start = datetime.fromisoformat(exp.start_utc[:-1]) + timedelta(hours=k * exp.session_spacing_h)
    return exp.model_copy(update={
        "start_utc": start.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "wind_from_deg": float(np.mod(exp.wind_from_deg + rng.uniform(-1, 1) * exp.session_wind_from_spread_deg, 360)),
        "wind_speed_min_mps": exp.wind_speed_min_mps * ws, "wind_speed_max_mps": exp.wind_speed_max_mps * ws,
        "gust_intensity": float(rng.uniform(*exp.session_gust_intensity)),
        "current_to_deg": float(np.mod(exp.current_to_deg + rng.uniform(-1, 1) * exp.session_current_to_spread_deg,
                                       360)),
        "current_speed_min_mps": exp.current_speed_min_mps * cs, "current_speed_max_mps": exp.current_speed_max_mps * cs})


def campaign_sessions(exp: Experiment, instruments: Instruments, objects: list[CatalogueObject],
                      seed: int) -> Iterator[tuple[Experiment, LakeRun]]:
    """Every session of the campaign (``experiment.sessions``), one at a time: session 0 exactly
    :func:`simulate` (the paper's single session), then each other session in its own weather
    (:func:`session_experiment`, random stream ``[seed, 1, k]``), the objects drifting with the same
    hidden coefficients: what a campaign can learn is each object's own leeway."""
    first = simulate(exp, instruments, objects, seed)
    yield exp, first
    for k in range(1, exp.sessions):
        rng = np.random.default_rng([seed, 1, k])
        e = session_experiment(exp, k, rng)
        yield e, integrate_drift(simulate_environment(e, rng), objects, first.coefficients, e, instruments, rng)


def simulate_campaign(exp: Experiment, instruments: Instruments, objects: list[CatalogueObject],
                      seed: int) -> list[tuple[Experiment, LakeRun]]:
    """:func:`campaign_sessions` as a list."""
    return list(campaign_sessions(exp, instruments, objects, seed))


def count_jibes(heading_rel_deg: np.ndarray) -> np.ndarray:
    """Jibes per object: sign changes of the heading angle, with hysteresis (the angle must pass
    half the typical equilibrium on the other side, so noise about zero does not count)."""
    a = np.asarray(heading_rel_deg)
    band = 0.5 * np.median(np.abs(a))
    counts = np.zeros(a.shape[1], int)
    for j in range(a.shape[1]):
        side = np.where(a[:, j] > band, 1, np.where(a[:, j] < -band, -1, 0))
        side = side[side != 0]
        counts[j] = int(np.count_nonzero(np.diff(side)))
    return counts


def truth_dataset(run: LakeRun, objects: list[CatalogueObject], every_s: float = 1.0) -> xr.Dataset:
    """The simulation's truth at ``every_s`` (tests only; never read by downstream stages)."""
    dt = run.env.t[1] - run.env.t[0]
    step = max(1, int(round(every_s / dt)))
    sl = slice(None, None, step)
    ids = [o.id for o in objects]

    def v(data, dims, units, long_name):
        return (dims, np.asarray(data), {"units": units, "long_name": long_name})

    ds = xr.Dataset(
        {
            "wind10_east_mps": v(run.wind10_east[sl], ("time",), "m s-1", "true 10 m wind, east component"),
            "wind10_north_mps": v(run.wind10_north[sl], ("time",), "m s-1", "true 10 m wind, north component"),
            "wind_ref_speed_mps": v(run.env.wind_speed_ref[sl], ("time",), "m s-1",
                                    "true wind speed at the anemometer height"),
            "current_east_mps": v(run.current_east[sl], ("time",), "m s-1", "true current, east component"),
            "current_north_mps": v(run.current_north[sl], ("time",), "m s-1", "true current, north component"),
            "east_m": v(run.east[sl], ("time", "object"), "m", "true position east of the dock"),
            "north_m": v(run.north[sl], ("time", "object"), "m", "true position north of the dock"),
            "vel_east_mps": v(run.vel_east[sl], ("time", "object"), "m s-1", "true object velocity, east"),
            "vel_north_mps": v(run.vel_north[sl], ("time", "object"), "m s-1", "true object velocity, north"),
            "heading_rel_deg": v(run.heading_rel_deg[sl], ("time", "object"), "deg",
                                 "angle of the object's axis to the relative wind (its sign flips at a jibe)"),
            "object_wind_east_mps": v(run.object_wind_east[sl], ("time", "object"), "m s-1",
                                      "10 m wind the object feels, east"),
            "object_wind_north_mps": v(run.object_wind_north[sl], ("time", "object"), "m s-1",
                                       "10 m wind the object feels, north"),
            "jibes": v(count_jibes(run.heading_rel_deg), ("object",), "1",
                       "number of jibes (the heading angle crossing from one side past half the other's equilibrium)"),
            "wave_height_m": v(run.wave_height_m[sl], ("time",), "m", "significant height of the wind chop"),
            "wave_period_s": v(run.wave_period_s[sl], ("time",), "s", "peak period of the wind chop"),
            **{name: v(val, ("object",), "1", f"hidden true {name.replace('_', ' ')} coefficient")
               for name, val in run.coefficients.items() if name != "draft_m"},
            "draft_m": v(run.coefficients["draft_m"], ("object",), "m", "hidden true draft"),
        },
        coords={
            "time": ("time", run.env.t[sl], {"units": "s", "long_name": "time since the start of the experiment"}),
            "object": ("object", ids, {"units": "1", "long_name": "object identifier"}),
        },
    )
    return ds


def campaign_truth(runs: list[LakeRun], objects: list[CatalogueObject], every_s: float = 1.0) -> xr.Dataset:
    """Every session's truth (:func:`truth_dataset`) along a ``session`` dimension (tests only)."""
    ds = xr.concat([truth_dataset(r, objects, every_s) for r in runs], dim="session", data_vars="all")
    return ds.assign_coords(session=("session", np.arange(len(runs)), {"units": "1", "long_name": "campaign session"}))
