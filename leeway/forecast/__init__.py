"""`leeway forecast`: a last known position, an object and a wind/current forecast -> a trajectory
ensemble and search areas, as CF trajectory netCDF, GeoJSON and a PNG map.

The model is the operational leeway model (downwind and crosswind leeway linear in the 10 m wind,
plus the current) with the published coefficients of the object's category
(:mod:`leeway.objectprop`), run as a seeded JAX ensemble (:mod:`leeway.forecast.ensemble`).
The forcing files *are* the forecast (forcing mode ``forcing-forecast``): nothing after the last
fix enters but them. A catalogue object (``data/objects.yaml``) maps to a category by its kind
(params ``opendrift``: inflatable -> a life raft, rigid -> a skiff).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from leeway.data.forcing import Forcing, read_forcing
from leeway.errors import UsageError
from leeway.forecast.areas import containment
from leeway.forecast.ensemble import EnsembleSettings, leeway_ensemble
from leeway.objectprop import LeewayCategory, category

__all__ = ["FORCING_MODE", "ForecastResult", "forecast", "object_category", "read_fixes", "read_forcing"]
LEVELS = (0.5, 0.9)
FORCING_MODE = "forcing-forecast"


@dataclass
class ForecastResult:
    category: LeewayCategory
    object_id: str
    time: np.ndarray            # (K,) POSIX s, the last fix first
    lat: np.ndarray             # (K, M)
    lon: np.ndarray
    settings: EnsembleSettings
    forcing: Forcing
    areas: list = field(default_factory=list)   # per output time: {level: (Polygon lon/lat, km2)}
    model: str = "table"                        # leeway.forecast.models.MODELS
    info: dict = field(default_factory=dict)    # where the law came from (fitted fold, new object's CNN, ...)
    status: np.ndarray | None = None            # (K, M) uint8 leeway.forecast.land codes; None: all active

    def __post_init__(self):
        if self.status is None:
            self.status = np.zeros(self.lat.shape, np.uint8)

    @property
    def median(self) -> tuple[np.ndarray, np.ndarray]:
        return np.median(self.lat, axis=1), np.median(self.lon, axis=1)

    def counts(self) -> dict[str, int]:
        """Members by their status at the end: active, stranded, outside_domain."""
        from leeway.forecast.land import STATUS_MEANINGS

        last = self.status[-1]
        return {name: int(np.sum(last == code)) for code, name in enumerate(STATUS_MEANINGS.split())}


def read_fixes(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, lat, lon) of a CSV ``time,lat,lon`` (ISO UTC ...Z; UTF-8, an Excel BOM allowed) or a
    CF trajectory netCDF; the last row is the last known position. Positions must be latitudes in
    -90..90 and longitudes in -180..360, times must increase, and no fix may lack a position: a
    refusal names the row (CSV line or netCDF index)."""
    from leeway.utc import parse_utc

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such file of fixes")
    if path.suffix.lower() == ".csv":
        try:
            with path.open(newline="", encoding="utf-8-sig") as f:
                rows = [r for r in csv.reader(f) if any(x.strip() for x in r)]
        except UnicodeDecodeError as exc:
            raise UsageError(f"{path}: not a UTF-8 text CSV (byte {exc.start}); expected lines time,lat,lon") from None
        except csv.Error as exc:
            raise UsageError(f"{path}: not a CSV file ({exc}); expected lines time,lat,lon") from None
        if not rows or [h.strip().lower() for h in rows[0]][:3] != ["time", "lat", "lon"]:
            raise UsageError(f"{path}:1: expected the header time,lat,lon")
        t, la, lo = [], [], []
        for n, r in enumerate(rows[1:], 2):
            if len(r) < 3:
                raise UsageError(f"{path}:{n}: {len(r)} column(s); expected time,lat,lon")
            try:
                t.append(parse_utc(r[0].strip()))
                la.append(float(r[1]))
                lo.append(float(r[2]))
            except ValueError as exc:
                raise UsageError(f"{path}:{n}: {str(exc)[:120]}") from None
            _check_fix(f"{path}:{n}", t, la, lo)
        if not t:
            raise UsageError(f"{path}: no fixes")
        return np.asarray(t), np.asarray(la), np.asarray(lo)
    import xarray as xr
    try:
        with xr.open_dataset(path) as ds:
            lat = next(v for v in ds.variables.values() if v.attrs.get("standard_name") == "latitude")
            lon = next(v for v in ds.variables.values() if v.attrs.get("standard_name") == "longitude")
            tv = ds["time"].values
            if not np.issubdtype(tv.dtype, np.datetime64):
                raise ValueError("time has no CF epoch units")
            t = tv.astype("datetime64[ns]").astype(np.int64) / 1e9
            la, lo = np.asarray(lat.values, float).reshape(-1), np.asarray(lon.values, float).reshape(-1)
    except (StopIteration, KeyError, OSError, ValueError, TypeError) as exc:
        raise UsageError(f"{path}: expected a trajectory netCDF with time and latitude/longitude "
                         f"(standard_name) variables ({str(exc)[:80]})") from None
    t = np.broadcast_to(t, la.shape) if t.size != la.size else t.reshape(-1)
    if not la.size:
        raise UsageError(f"{path}: no fixes")
    tt, aa, oo = [], [], []
    for i in range(la.size):
        tt.append(float(t[i]))
        aa.append(float(la[i]))
        oo.append(float(lo[i]))
        _check_fix(f"{path}: fix {i}", tt, aa, oo)
    return np.asarray(tt), np.asarray(aa), np.asarray(oo)


def _check_fix(where: str, t: list, la: list, lo: list) -> None:
    """The newest fix of the lists: a position, in range, later than the one before."""
    if not (np.isfinite(la[-1]) and np.isfinite(lo[-1]) and np.isfinite(t[-1])):
        raise UsageError(f"{where}: the fix has no position or time (NaN); remove it or give it")
    if not (-90 <= la[-1] <= 90 and -180 <= lo[-1] <= 360):
        raise UsageError(f"{where}: position {la[-1]}, {lo[-1]} is not a latitude (-90..90), longitude (-180..360)")
    if len(t) > 1 and t[-1] <= t[-2]:
        raise UsageError(f"{where}: fix times must increase ({t[-1] - t[-2]:+g} s after the previous fix)")


def object_category(object_id: str | None, category_key: str | None, params_path="params.yaml",
                    objects_path="data/objects.yaml") -> tuple[str, LeewayCategory]:
    """The leeway category of a catalogue object (by its kind) or a category given by key."""
    if category_key:
        return category_key, category(category_key)
    from leeway.data.catalogue import load_catalogue
    from leeway.params import load_params

    objs = {o.id: o for o in load_catalogue(objects_path)}
    if object_id not in objs:
        raise UsageError(f"unknown object {object_id!r}; catalogue objects ({objects_path}): {sorted(objs)}; "
                         "or give --category (a leeway category)")
    od = load_params(params_path).opendrift
    return object_id, category(objs[object_id].category({"inflatable": od.inflatable, "rigid": od.rigid}))


def forecast(category_: LeewayCategory, fixes: tuple, forcing: Forcing, duration_s: float, output_s: float,
             settings: EnsembleSettings, object_id: str = "", model: str = "table", info: dict | None = None,
             land: bool = True) -> ForecastResult:
    """Drift ``duration_s`` from the last fix; positions every ``output_s`` (a multiple of dt).
    ``model``: ``table`` / ``leeway-fit`` (``category_`` is then the fitted law) run our JAX ensemble,
    ``opendrift`` OpenDrift's Leeway (:mod:`leeway.forecast.models`). Members strand on the GSHHG
    coastline (``land=False``: open sea everywhere) and stop at the edges of gridded forcing
    (:mod:`leeway.forecast.land`); longitudes are continuous about the fix (outputs wrap them)."""
    from leeway.forecast.models import MODELS, opendrift_ensemble

    if model not in MODELS:   # the learned models run through :func:`learned`
        raise UsageError(f"--model {model!r}: expected one of {list(MODELS)}")
    t, lat, lon = fixes
    t0, lat0, lon0 = float(t[-1]), float(lat[-1]), float(lon[-1])
    if duration_s <= 0 or output_s <= 0 or settings.dt_s <= 0:
        raise UsageError("--hours, --output-minutes and --step-minutes must be positive")
    every = int(round(output_s / settings.dt_s))
    if every < 1 or abs(every * settings.dt_s - output_s) > 1e-6:
        raise UsageError(f"--output-minutes ({output_s / 60:g}) must be a multiple of --step-minutes "
                         f"({settings.dt_s / 60:g})")
    if settings.members < 2:
        raise UsageError("--members must be at least 2 (an ensemble)")
    n_steps = int(np.ceil(duration_s / settings.dt_s / every)) * every
    forcing = forcing.centred(lon0)
    for f in (forcing.wind, forcing.current):
        f.check_covers(t0, t0 + n_steps * settings.dt_s, lat0, lon0)
    if land:
        from leeway.forecast.land import on_land

        if on_land(lat0, lon0)[0]:
            raise UsageError(f"the last fix {lat0:.5f} N, {lon0:.5f} E is on land (GSHHG coastline); is the fix "
                             "latitude, longitude, and is it right?")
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
                                     info=dict(info or {}), status=st))


def with_areas(res: ForecastResult) -> ForecastResult:
    """The 50 % and 90 % search areas of every output time after the fix."""
    res.areas = [{q: containment(res.lat[k], res.lon[k], q) for q in LEVELS} if k else {} for k in range(len(res.time))]
    return res


def learned_ensemble(model: str, object_id: str, fixes: tuple, forcing: Forcing, duration_s: float, settings: EnsembleSettings,
            params, objects, t_h: int | None = None) -> ForecastResult:
    """A learned drift model of the pipeline as the forecaster (:mod:`leeway.forecast.learned`)."""
    from dataclasses import replace

    from leeway.forecast.learned import learned_forecast

    if settings.members < 2:
        raise UsageError("--members must be at least 2 (an ensemble)")
    times, la, lo, _, info = learned_forecast(model, object_id, fixes, forcing, duration_s, settings.members,
                                              settings.seed, params, objects, t_h)
    law = LeewayCategory(f"LEARNED-{model}", f"the pipeline's {model} (fold without {object_id}) plus its residuals on "
                         "the other held-out objects", *([0.0] * 9))
    s = replace(settings, dt_s=float(info["t_h_s"]), wind_error_mps=0.0, current_error_mps=0.0, jibe_per_hour=0.0)
    return with_areas(ForecastResult(law, object_id, times, la, lo, s, forcing, model=model, info=info))
