"""``run(request)``: one forecast, from a :class:`leeway.forecast.request.ForecastRequest` to a
:class:`leeway.forecast.result.ForecastResult`. The steps, each in its own module: validate the
request; resolve the object's law (:mod:`leeway.forecast.laws`); read the fixes
(:mod:`leeway.forecast.fixes`) and refuse one on land; read the forcing (or take it as given); run
the physics ensemble, its track-corrected form or OpenDrift (:mod:`leeway.forecast.physics`), or a
learned model of the pipeline (:mod:`leeway.forecast.learned`)."""

from __future__ import annotations

from pathlib import Path

from leeway.data.readers.forcing import Forcing, read_forcing
from leeway.forecast.fixes import load_fixes
from leeway.forecast.laws import resolve_object
from leeway.forecast.learned import learned_ensemble
from leeway.forecast.physics import check_at_sea, forecast, recent_error
from leeway.forecast.request import ForecastRequest, fld
from leeway.forecast.result import ForecastResult
from leeway.forecast.trajectory_ensemble import EnsembleSettings


def settings_of(req: ForecastRequest) -> EnsembleSettings:
    """The ensemble settings of a request (a learned model's ensemble draws residuals: only members and seed)."""
    if req.learned:
        return EnsembleSettings(int(req.members), 1.0, seed=int(req.seed))
    return EnsembleSettings(int(req.members), req.step_minutes * 60.0, req.wind_error_mps, req.current_error_mps,
                            req.error_hours * 3600.0, req.jibe_per_hour, int(req.seed))


def load_forcing(req: ForecastRequest) -> Forcing:
    if isinstance(req.forcing, Forcing):
        return req.forcing
    fallback = {w: tuple(v) for w, v in (("wind", req.wind_fallback_mps), ("current", req.current_fallback_mps))
                if v is not None}
    return read_forcing(*req.forcing_paths, fallback=fallback)


def run(request: ForecastRequest) -> ForecastResult:
    """The forecast the request asks for. Every refusal is a :class:`leeway.errors.UsageError` (a
    :class:`leeway.forecast.request.RequestError` names the request's field) raised before the long work."""
    req = request.validate()
    oid, law, info = resolve_object(req)
    fixes = load_fixes(req.fixes)
    where = str(req.fixes) if isinstance(req.fixes, str | Path) else fld("fixes")
    if law is not None and req.land:
        check_at_sea(float(fixes.lat[-1]), float(fixes.lon[-1]), where)
    forcing = load_forcing(req)
    s = settings_of(req)
    fx = (fixes.time, fixes.lat, fixes.lon)
    if law is None:
        from leeway.data.catalogue import load_catalogue
        from leeway.params import load_params

        return learned_ensemble(req.model, oid, fx, forcing, req.hours * 3600.0, s, load_params(req.params),
                                load_catalogue(req.objects), req.learned_th)
    if req.model == "recent-error":
        return recent_error(law, fx, forcing, req.hours * 3600.0, req.output_minutes * 60.0, s, oid, info,
                            land=req.land, T_hours=req.recent_error_hours)
    return forecast(law, fx, forcing, req.hours * 3600.0, req.output_minutes * 60.0, s, oid, req.model, info,
                    land=req.land)
