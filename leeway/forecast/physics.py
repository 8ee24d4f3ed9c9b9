"""The physics ensemble: the operational leeway model (downwind and crosswind leeway linear in the
10 m wind, plus the current) run as a seeded JAX ensemble with land and domain status
(:mod:`leeway.forecast.trajectory_ensemble`, :mod:`leeway.forecast.land`), or OpenDrift's Leeway on the same
forcing (:mod:`leeway.forecast.opendrift_run`); and the track-corrected forecast: the same physics
plus the decaying persistence of its recent error (:func:`recent_error`), the strongest
non-learned forecaster of the pipeline's tables (``recent_error`` in :mod:`leeway.models.baselines`).

The forcing files *are* the forecast (forcing mode ``forcing-forecast``): nothing after the last fix
enters but them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from leeway.data.readers.forcing import Field, Forcing
from leeway.forecast.areas import with_areas
from leeway.forecast.request import RequestError, fld
from leeway.forecast.result import ForecastResult
from leeway.forecast.trajectory_ensemble import EnsembleSettings, field_at, leeway_ensemble
from leeway.leeway_table import LeewayCategory

ENGINES = ("table", "leeway-fit", "opendrift")   # the law runs in our ensemble (table, leeway-fit) or OpenDrift's
RECENT_S = 3600.0                   # the recent track: the fixes of the last hour before the last fix (at least two)
# T of the recent error's persistence: the pipeline's fit on the hourly ocean set (median over its folds) ...
RECENT_ERROR_FIT = Path("data/ocean/baselines/recent_error/forecast_th3600.nc")
DEFAULT_T_S = 6 * 3600.0            # ... or, without it, this stated default


def forecast(category_: LeewayCategory, fixes, forcing: Forcing, duration_s: float, output_s: float,
             settings: EnsembleSettings, object_id: str = "", model: str = "table", info: dict | None = None,
             land: bool = True) -> ForecastResult:
    """Drift ``duration_s`` from the last fix; positions every ``output_s`` (a multiple of dt).
    ``model``: ``table`` / ``leeway-fit`` (``category_`` is then the fitted law) run our JAX ensemble,
    ``opendrift`` OpenDrift's Leeway. Members strand on the GSHHG coastline (``land=False``: open sea
    everywhere) and stop at the edges of gridded forcing (:mod:`leeway.forecast.land`); longitudes
    are continuous about the fix (outputs wrap them)."""
    from leeway.forecast.opendrift_run import opendrift_ensemble

    if model not in ENGINES:   # recent-error: :func:`recent_error`; the learned models: :mod:`leeway.forecast.learned`
        raise RequestError("model", f"{fld('model')} {model!r}: expected one of {list(ENGINES)}")
    t, lat, lon = fixes
    t0, lat0, lon0 = float(t[-1]), float(lat[-1]), float(lon[-1])
    if duration_s <= 0 or output_s <= 0 or settings.dt_s <= 0:
        raise RequestError("hours", f"{fld('hours')}, {fld('output_minutes')} and {fld('step_minutes')} must be positive")
    every = int(round(output_s / settings.dt_s))
    if every < 1 or abs(every * settings.dt_s - output_s) > 1e-6:
        raise RequestError("output_minutes", f"{fld('output_minutes')} ({output_s / 60:g}) must be a multiple of "
                           f"{fld('step_minutes')} ({settings.dt_s / 60:g})")
    if settings.members < 2:
        raise RequestError("members", f"{fld('members')} must be at least 2 (an ensemble)")
    n_steps = int(np.ceil(duration_s / settings.dt_s / every)) * every
    forcing = forcing.centred(lon0)
    for f in (forcing.wind, forcing.current):
        f.check_covers(t0, t0 + n_steps * settings.dt_s, lat0, lon0)
    if land:
        check_at_sea(lat0, lon0)
    if model == "opendrift":
        run = opendrift_ensemble(forcing, category_, lat0, lon0, t0, n_steps, settings, land=land)
    else:
        from leeway.forecast.land import reach_m, status_grid

        grid = status_grid(forcing, lat0, lon0, reach_m(forcing, category_, settings, n_steps * settings.dt_s),
                           land=land)
        run = leeway_ensemble(forcing, category_, lat0, lon0, t0, n_steps, settings, grid=grid)
    la, lo, st = run.lat[::every], run.lon[::every], run.status[::every]
    times = t0 + np.arange(la.shape[0]) * output_s
    return with_areas(ForecastResult(category_, object_id, times, la, lo, settings, forcing, model=model,
                                     info=dict(info or {}), status=st), sea=land)


def check_at_sea(lat0: float, lon0: float, where: str = "") -> None:
    """Refuse a last fix on land (GSHHG), naming it."""
    from leeway.forecast.land import on_land

    if on_land(lat0, lon0)[0]:
        raise RequestError("fixes", f"{where or fld('fixes')}: the last fix {lat0:.5f} N, {lon0:.5f} E is on land "
                           "(GSHHG coastline); is it latitude, longitude, and is it right? GSHHG counts lakes and "
                           f"other inland water as land: to forecast there, give {fld('land=False')} (open water, no "
                           "coastline)")


# -- physics + the persistence of its recent error ------------------------------------------------

@dataclass(frozen=True)
class RecentError:
    """The residual the track shows: observed minus modelled velocity at the last fix (m/s east,
    north), from ``n_fixes`` fixes over ``span_s``, persisting with time scale ``T_s``."""

    east_mps: float
    north_mps: float
    T_s: float
    T_from: str
    n_fixes: int
    span_s: float
    observed_mps: tuple[float, float]
    modelled_mps: tuple[float, float]

    def info(self) -> dict:
        return {"recent_error_east_mps": round(self.east_mps, 5), "recent_error_north_mps": round(self.north_mps, 5),
                "recent_error_T_h": round(self.T_s / 3600, 4), "recent_error_T_from": self.T_from,
                "recent_track": f"{self.n_fixes} fixes over the last {self.span_s / 60:g} min",
                "observed_velocity_mps": f"{self.observed_mps[0]:+.4f} E, {self.observed_mps[1]:+.4f} N",
                "law_velocity_mps": f"{self.modelled_mps[0]:+.4f} E, {self.modelled_mps[1]:+.4f} N"}


def persistence_time(T_hours: float | None, fit_path: str | Path = RECENT_ERROR_FIT) -> tuple[float, str]:
    """T (s) and where it came from: given, the pipeline's fit (the median over the folds of the
    ocean set's recent-error baseline), or :data:`DEFAULT_T_S`."""
    if T_hours is not None:
        return float(T_hours) * 3600.0, "given"
    path = Path(fit_path)
    if path.is_file():
        import xarray as xr

        with xr.open_dataset(path) as ds:
            T = np.asarray(ds.coefficient.values, float)[:, 4]
        if np.isfinite(T).any():
            return float(np.nanmedian(T)), f"the pipeline's fit ({path}, median of {int(np.isfinite(T).sum())} folds)"
    return DEFAULT_T_S, f"the stated default ({DEFAULT_T_S / 3600:g} h; no pipeline fit at {path})"


def recent_residual(law: LeewayCategory, fixes, forcing: Forcing, T_s: float, T_from: str) -> RecentError:
    """The recent error of ``law`` on the track in ``fixes``, as the pipeline's ``recent_error``
    baseline measures it: the least-squares velocity of the fixes of the last hour (at least the
    last two) minus the law's velocity at the last fix (the current plus the leeway of the wind there
    and then); the track must span an hour or more."""
    from leeway.data.windows import INTEGRANDS, integrands
    from leeway.geo import LocalFrame
    from leeway.models.baselines import category_law

    t, lat, lon = (np.asarray(a, float) for a in fixes)
    if len(t) < 2 or t[-1] - t[0] < RECENT_S - 1e-6:
        raise RequestError("fixes", f"{fld('model')} recent-error: needs a recent track, fixes spanning "
                           f"{RECENT_S / 3600:g} h or more before the last fix (an object or a datum-marker buoy "
                           f"seen drifting); {fld('fixes')} span {t[-1] - t[0]:g} s")
    recent = np.flatnonzero(t >= t[-1] - RECENT_S - 1e-6)
    if recent.size < 2:
        recent = np.arange(len(t) - 2, len(t))
    frame = LocalFrame(float(lat[-1]), float(lon[-1]), 0.0)
    e, n, _ = frame.to_enu(lat[recent], lon[recent])
    tau = t[recent] - t[-1]
    v_obs = np.array([np.polyfit(tau, e, 1)[0], np.polyfit(tau, n, 1)[0]])
    t0 = np.array([t[-1]])
    wind = np.stack(field_at(forcing.wind, t0, lat[-1], lon[-1]), axis=-1)       # (1, 2)
    cur = np.stack(field_at(forcing.current, t0, lat[-1], lon[-1]), axis=-1)
    q = integrands(wind, cur)[0]                                                  # (5, 2)
    terms = [INTEGRANDS.index(n_) for n_ in ("wind", "wind_unit", "wind_cross", "wind_unit_cross")]
    v_law = q[INTEGRANDS.index("current")] + category_law(law) @ q[terms]
    r0 = v_obs - v_law
    return RecentError(float(r0[0]), float(r0[1]), T_s, T_from, int(recent.size), float(-tau[0]),
                       (float(v_obs[0]), float(v_obs[1])), (float(v_law[0]), float(v_law[1])))


def corrected_current(current: Field, r: RecentError, t0: float, t1: float, dt_s: float) -> Field:
    """The current plus the recent error ``r0 exp(-(t - t0) / T)`` (uniform in space) between t0 and
    t1, on a time axis refined to the step (and to T / 8, a divisor of the step) there, so that the ensemble's linear
    interpolation in time follows the decay; the current itself is unchanged at every node."""
    step = dt_s / max(1, int(np.ceil(8.0 * dt_s / r.T_s)))     # at most T / 8, and every step a node
    fine = np.arange(t0, t1 + step / 2, step)
    times = np.union1d(current.time, np.append(fine[fine < t1], t1))       # never past the product's own end
    if len(current.time) > 1:
        i = np.clip(np.searchsorted(current.time, times, side="right") - 1, 0, len(current.time) - 2)
        w = np.clip((times - current.time[i]) / (current.time[i + 1] - current.time[i]), 0.0, 1.0)[:, None, None]
        interp = lambda a: (1 - w) * a[i] + w * a[i + 1]
    else:
        interp = lambda a: np.broadcast_to(a[:1], (len(times),) + a.shape[1:])
    u, v = interp(current.u), interp(current.v)
    g = np.where(times >= t0, np.exp(-np.clip(times - t0, 0, None) / r.T_s), 0.0)[:, None, None]
    note = (current.note + "; " if current.note else "") + (
        f"plus the recent error {r.east_mps:+.4f} E {r.north_mps:+.4f} N m/s decaying with T {r.T_s / 3600:.3g} h")
    return replace(current, time=times, u=u + r.east_mps * g, v=v + r.north_mps * g, note=note)


def recent_error(law: LeewayCategory, fixes, forcing: Forcing, duration_s: float, output_s: float,
                 settings: EnsembleSettings, object_id: str = "", info: dict | None = None, land: bool = True,
                 T_hours: float | None = None, fit_path: str | Path = RECENT_ERROR_FIT) -> ForecastResult:
    """The physics ensemble of ``law`` corrected by the observed residual of the recent track: every
    member's current carries ``r0 exp(-tau / T)``, so that its displacement gains
    ``r0 T (1 - exp(-tau / T))`` (the pipeline's ``recent_error`` baseline) and it strands and leaves
    the domain as the corrected drift takes it."""
    T_s, T_from = persistence_time(T_hours, fit_path)
    r = recent_residual(law, fixes, forcing, T_s, T_from)
    t0 = float(np.asarray(fixes[0])[-1])
    cur = forcing.current
    t1 = min(float(cur.time[-1]), t0 + duration_s + settings.dt_s)
    corrected = Forcing(forcing.wind, corrected_current(cur, r, t0, max(t1, t0), settings.dt_s))
    res = forecast(law, fixes, corrected, duration_s, output_s, settings, object_id, "table",
                   {**(info or {}), **r.info()}, land=land)
    res.model = "recent-error"
    return res
