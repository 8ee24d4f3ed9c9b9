"""What a forecast is asked for: one typed request, validated once, whose errors name its own fields.

A :class:`ForecastRequest` holds the object (a catalogue id, a leeway category, or a
:class:`NewObject` described by silhouette, text and areas), the fixes (a file or arrays), the
forcing (files as downloaded, or an already-read :class:`leeway.data.readers.forcing.Forcing`), the
duration and output step, the ensemble settings, land on or off and the drift model.
:meth:`ForecastRequest.validate` checks every value before anything is read or computed; a
:class:`RequestError` names the field (``hours``, ``new_object.air_area_m2``, ...) so that a Python
caller is told about the arguments it passed, and the CLI renders the same error with its flags
(:data:`CLI_FLAGS`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from leeway.errors import UsageError

MAX_MEMBERS = 100_000
MAX_HOURS = 24 * 30
MAX_PARTICLE_STEPS = 5e9
# the physics models of our ensemble and OpenDrift's; every other name is a learned model of the pipeline
PHYSICS_MODELS = {"table": "published leeway table (our JAX ensemble)",
                  "leeway-fit": "leeway law fitted on the lake hold-out (stage calibrate)",
                  "opendrift": "OpenDrift's Leeway model",
                  "recent-error": "the table law plus the decaying persistence of its recent error (a track in the fixes)"}

_FIELD = re.compile(r"\x00([A-Za-z0-9_.=]+)\x00")


def fld(name: str) -> str:
    """A request field's name inside an error text, rendered as the field (Python) or its flag (CLI)."""
    return f"\x00{name}\x00"


class RequestError(UsageError):
    """A request that cannot be run. ``field`` is the request field at fault; the message names
    every field it mentions by its request name (``str``), or by any other names (:meth:`render`)."""

    def __init__(self, field_name: str, text: str):
        self.field, self.text = field_name, text
        super().__init__(self.render({}))

    def render(self, names: Mapping[str, str]) -> str:
        return _FIELD.sub(lambda m: names.get(m.group(1), m.group(1)), self.text)


# how `leeway forecast` spells each field (the CLI renders a RequestError with these)
CLI_FLAGS = {"object_id": "--object", "category": "--category", "new_object": "a new object (--silhouette ...)",
             "new_object.silhouette": "--silhouette", "new_object.description": "--description",
             "new_object.air_area_m2": "--air-area", "new_object.water_area_m2": "--water-area",
             "new_object.cnn_weights": "--cnn-weights", "new_object.name": "--object-name",
             "fixes": "--fix", "forcing": "--forcing", "model": "--model", "hours": "--hours",
             "step_minutes": "--step-minutes", "output_minutes": "--output-minutes", "members": "--members",
             "seed": "--seed", "wind_error_mps": "--wind-error", "current_error_mps": "--current-error",
             "error_hours": "--error-hours", "jibe_per_hour": "--jibe-per-hour", "land": "--no-land",
             "learned_th": "--learned-th", "recent_error_hours": "--recent-error-hours",
             "wind_fallback_mps": "--wind-fallback", "current_fallback_mps": "--current-fallback", "params": "--params",
             "objects": "--objects", "calibration": "--calibration", "out_dir": "--out-dir", "force": "--force", "name": "--name",
             "land=False": "--no-land"}


@dataclass(frozen=True)
class NewObject:
    """An object in no catalogue: its plan-view silhouette (a 128x128 PNG or a polygon YAML/JSON),
    its description, and its areas exposed to the wind and submerged (m2)."""

    silhouette: str | Path
    description: str
    air_area_m2: float
    water_area_m2: float
    name: str = "new_object"
    cnn_weights: str | Path | None = None     # default data/coefficients/lightweight_cnn.npz


@dataclass(frozen=True)
class Fixes:
    """Known positions, oldest first; the last is the forecast's origin."""

    time: np.ndarray           # POSIX s (UTC), increasing
    lat: np.ndarray            # degrees north
    lon: np.ndarray            # degrees east

    def __iter__(self):        # unpacks as (time, lat, lon)
        return iter((self.time, self.lat, self.lon))


@dataclass(frozen=True)
class ForecastRequest:
    """One drift forecast. Give exactly one of ``object_id``, ``category`` and ``new_object``.

    ``fixes``: a CSV ``time,lat,lon`` or CF trajectory netCDF, or arrays (:class:`Fixes` or a
    ``(time, lat, lon)`` tuple, POSIX s UTC). ``forcing``: one or more files as downloaded (wind and
    current may come in different files), or a :class:`leeway.data.readers.forcing.Forcing`.
    ``model``: ``table``, ``leeway-fit``, ``opendrift``, ``recent-error`` (:data:`PHYSICS_MODELS`)
    or a learned model of the pipeline (``rnn``, ..., ``ensemble``)."""

    fixes: str | Path | Fixes | tuple
    forcing: object                                   # path, paths, or a Forcing
    object_id: str | None = None
    category: str | None = None
    new_object: NewObject | None = None
    model: str = "table"
    hours: float = 6.0
    step_minutes: float = 10.0
    output_minutes: float = 60.0
    members: int = 500
    seed: int = 0
    wind_error_mps: float = 1.0
    current_error_mps: float = 0.05
    error_hours: float = 3.0
    jibe_per_hour: float = 0.04
    land: bool = True
    learned_th: int | None = None                     # a learned model's t_h (s); default the longest
    recent_error_hours: float | None = None           # recent-error: T (h); default the pipeline's fit
    wind_fallback_mps: tuple | None = (0.0, 0.0)      # east, north: the wind if no forcing file has one (None: refuse)
    current_fallback_mps: tuple | None = (0.0, 0.0)   # the same for the current
    params: str | Path = "params.yaml"
    objects: str | Path = "data/objects.yaml"
    calibration: str | Path = "data/calibration/leeway_fit.nc"
    extras: dict = field(default_factory=dict, compare=False)   # free-form provenance the caller adds

    @property
    def learned(self) -> bool:
        return self.model not in PHYSICS_MODELS

    @property
    def forcing_paths(self) -> list[str | Path]:
        f = self.forcing
        return [f] if isinstance(f, str | Path) else list(f) if isinstance(f, Sequence) else []

    def validate(self) -> ForecastRequest:
        """Every check that needs no file, in the order a person reads the request; returns self."""
        given = [n for n in ("object_id", "category", "new_object") if getattr(self, n) is not None]
        no_fixes = self.fixes is None or (isinstance(self.fixes, str) and not self.fixes)
        no_forcing = self.forcing is None or (not self.forcing_paths and not hasattr(self.forcing, "wind"))
        if not given or no_fixes or no_forcing:
            missing = "object_id" if not given else "fixes" if no_fixes else "forcing"
            raise RequestError(missing, f"give {fld('object_id')} (a catalogue id), {fld('category')} or "
                               f"a new object ({fld('new_object.silhouette')}, {fld('new_object.description')}, "
                               f"{fld('new_object.air_area_m2')}, {fld('new_object.water_area_m2')}), and "
                               f"{fld('fixes')} and {fld('forcing')}")
        if "new_object" in given and len(given) > 1:
            raise RequestError("new_object", f"{fld('new_object')} or {fld('object_id')}/{fld('category')}, not both")
        if {"object_id", "category"} <= set(given):
            raise RequestError("category", f"{fld('object_id')} and {fld('category')}: give one (an object's kind "
                               "picks its category)")
        if self.new_object is not None:
            self._validate_new_object()
        checks = [("hours", self.hours, lambda v: 0 < v <= MAX_HOURS, f"a forecast length in hours, 0 < h <= {MAX_HOURS}"),
                  ("step_minutes", self.step_minutes, lambda v: 0 < v <= 360, "an integration step in minutes, 0 < m <= 360"),
                  ("output_minutes", self.output_minutes, lambda v: v > 0, "an output interval in minutes > 0"),
                  ("members", self.members, lambda v: 2 <= v <= MAX_MEMBERS and float(v).is_integer(),
                   f"2 to {MAX_MEMBERS} members (an ensemble)"),
                  ("wind_error_mps", self.wind_error_mps, lambda v: 0 <= v <= 20, "a wind error std in m/s, 0 to 20"),
                  ("current_error_mps", self.current_error_mps, lambda v: 0 <= v <= 2, "a current error std in m/s, 0 to 2"),
                  ("error_hours", self.error_hours, lambda v: v > 0, "a decorrelation time in hours > 0"),
                  ("jibe_per_hour", self.jibe_per_hour, lambda v: 0 <= v <= 1, "a probability per hour, 0 to 1")]
        if self.recent_error_hours is not None:
            checks.append(("recent_error_hours", self.recent_error_hours, lambda v: 0 < v <= 240,
                           "an error persistence time in hours, 0 < T <= 240"))
        for name, v, ok, what in checks:
            if not _finite_number(v) or not ok(v):
                raise RequestError(name, f"{fld(name)} {v}: expected {what}")
        for name in ("wind_fallback_mps", "current_fallback_mps"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, tuple | list) and len(v) == 2 and all(map(_finite_number, v))):
                raise RequestError(name, f"{fld(name)} {v}: expected (east, north) in m/s, or None to refuse a missing field")
        if self.learned_th is not None and not (_finite_number(self.learned_th) and self.learned_th > 0):
            raise RequestError("learned_th", f"{fld('learned_th')} {self.learned_th}: expected a time horizon in s > 0")
        if not isinstance(self.model, str) or not self.model:
            raise RequestError("model", f"{fld('model')} {self.model!r}: expected a drift model name")
        if self.new_object is not None and self.model not in ("table", "recent-error"):
            raise RequestError("model", f"{fld('model')} {self.model}: a new object has no fitted law and no OpenDrift "
                               f"category; use {fld('model')} table (its law from the CNN and the nearest category)")
        if self.model == "leeway-fit" and self.object_id is None:
            raise RequestError("object_id", f"{fld('model')} leeway-fit needs a catalogue {fld('object_id')} "
                               "(the law is fitted per object)")
        if self.learned and self.object_id is None:
            raise RequestError("object_id", f"{fld('model')} {self.model} (a learned model) needs a catalogue "
                               f"{fld('object_id')}")
        if not self.learned:
            steps = self.hours * 60 / self.step_minutes
            every = self.output_minutes / self.step_minutes
            if abs(every - round(every)) > 1e-6 or round(every) < 1:
                raise RequestError("output_minutes", f"{fld('output_minutes')} ({self.output_minutes:g}) must be a "
                                   f"multiple of {fld('step_minutes')} ({self.step_minutes:g})")
            if self.members * steps > MAX_PARTICLE_STEPS:
                raise RequestError("members", f"{fld('members')} {self.members} x {steps:.0f} steps: "
                                   f"{self.members * steps:.3g} particle-steps is more than this tool runs (5e9); fewer "
                                   f"members or a longer {fld('step_minutes')}")
            # memory: every step's positions (float64) and status of every member, and the per-step float32 copies
            need = (steps + 1) * self.members * (8 + 8 + 1 + 12) * 1.2
            avail = available_memory()
            if avail and need > 0.8 * avail:
                raise RequestError("members", f"{fld('members')} {self.members} x {steps:.0f} steps needs "
                                   f"~{need / 2**30:.1f} GiB; this machine has {avail / 2**30:.1f} GiB available: fewer "
                                   f"members, a shorter {fld('hours')} or a longer {fld('step_minutes')}")
        return self

    def _validate_new_object(self) -> None:
        n = self.new_object
        if not isinstance(n, NewObject):
            raise RequestError("new_object", f"{fld('new_object')}: expected a NewObject, got {type(n).__name__}")
        if n.silhouette is None or n.description is None or n.air_area_m2 is None or n.water_area_m2 is None:
            raise RequestError("new_object", f"a new object needs all of {fld('new_object.silhouette')}, "
                               f"{fld('new_object.description')}, {fld('new_object.air_area_m2')} and "
                               f"{fld('new_object.water_area_m2')}")
        if not str(n.description).strip():
            raise RequestError("new_object.description", f"{fld('new_object.description')}: the object's description "
                               "text is empty")
        for name in ("air_area_m2", "water_area_m2"):
            a = getattr(n, name)
            if not _finite_number(a) or a <= 0:
                raise RequestError(f"new_object.{name}", f"{fld('new_object.' + name)} {a}: expected an area in m2 > 0")


def _finite_number(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool) and math.isfinite(v)


def available_memory() -> float:
    """Bytes of memory available now (Linux /proc/meminfo), or 0 when unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    return 0.0
