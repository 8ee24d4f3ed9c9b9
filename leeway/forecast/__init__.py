"""`leeway forecast` as a library: a last known position, an object and a wind/current forecast ->
a trajectory ensemble, search areas and stranding, as CF trajectory netCDF, GeoJSON, KML, GPX and a
chart. ``run(ForecastRequest(...))`` returns a :class:`ForecastResult` (docs/api.md); the CLI is a
shell over it.

The modules, top-down: :mod:`~leeway.forecast.api` (``run``) over :mod:`~leeway.forecast.learned`
(a learned model of the pipeline), :mod:`~leeway.forecast.physics` (the leeway ensemble, its
track-corrected form, OpenDrift), :mod:`~leeway.forecast.laws` (the object's law),
:mod:`~leeway.forecast.result` and its outputs (:mod:`~leeway.forecast.output`,
:mod:`~leeway.forecast.chart`), and below them :mod:`~leeway.forecast.fixes`,
:mod:`~leeway.forecast.request`, the ensemble, land and areas.
"""

from leeway.data.readers.forcing import Forcing, read_forcing
from leeway.forecast.api import run
from leeway.forecast.fixes import read_fixes
from leeway.forecast.laws import object_category
from leeway.forecast.physics import forecast
from leeway.forecast.request import Fixes, ForecastRequest, NewObject, RequestError
from leeway.forecast.result import FORCING_MODE, ForecastResult
from leeway.forecast.trajectory_ensemble import EnsembleSettings

__all__ = ["FORCING_MODE", "EnsembleSettings", "Fixes", "Forcing", "ForecastRequest", "ForecastResult", "NewObject",
           "RequestError", "forecast", "object_category", "read_fixes", "read_forcing", "run"]
