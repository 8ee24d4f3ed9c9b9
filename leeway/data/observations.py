"""The one observations contract: a CF-1.11 discrete-sampling-geometry dataset of trajectories
(``featureType = trajectory``, contiguous ragged array: ``rowSize`` samples per trajectory along
``obs``), what every source writes and the windows builder reads.

Per trajectory (one lake object's record, or one gap-free segment of a drifter track):
``trajectory_id`` (``cf_role``), ``track_id``, ``object_type`` (a catalogue id), ``source_file``,
the frame origin ``origin_lat`` / ``origin_lon`` (east/north metres are about it), ``rowSize``,
and, from a lake campaign, ``session`` (the session the trajectory was logged in).
Per sample on the trajectory's regular grid: CF ``time`` (seconds since 1970-01-01T00:00:00Z),
``lat`` / ``lon``, ``east_m`` / ``north_m``, ``fix_offset_s`` (fix time minus grid time),
``real_fix`` (1: a fix stands for the grid time; 0: held or filled), and the forcing along the
trajectory: 10 m wind and surface current, east/north (``standard_name`` set).  The global
attribute ``sample_interval_s`` is the grid step.

Sources: the lake's instrument logs (:mod:`leeway.data.lake.ingest`), a directory of CF trajectory
files (:mod:`leeway.data.drifters.ingest`; the synthetic ocean set is one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

FORCING_VARS = ("wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")
REQUIRED = ("rowSize", "object_type", "trajectory_id", "track_id", "origin_lat", "origin_lon", "east_m", "north_m",
            "real_fix") + FORCING_VARS


@dataclass
class Trajectory:
    """One trajectory of the contract, as a source builds it."""

    seg_id: str
    track_id: str
    object_type: str
    source_file: str
    t: np.ndarray           # grid times, s since 1970 UTC
    fix_offset: np.ndarray  # fix time - grid time (s); 0 where filled
    real: np.ndarray        # a fix stands for the grid time (False: held or filled between fixes)
    lat: np.ndarray
    lon: np.ndarray
    east: np.ndarray        # m about (origin_lat, origin_lon)
    north: np.ndarray
    wind: np.ndarray        # (N, 2) m/s
    current: np.ndarray     # (N, 2) m/s
    origin_lat: float
    origin_lon: float
    session: int | None = None   # a lake campaign's session (None: a source without sessions)


def observations_dataset(trajs: list[Trajectory], attrs: dict, forcing_note: str = "forcing product",
                         frame_note: str = "the trajectory's frame origin") -> xr.Dataset:
    """The contract's dataset of ``trajs`` with the source's global ``attrs`` (``sample_interval_s``
    among them)."""
    cat = lambda f: np.concatenate([f(s) for s in trajs])
    A = lambda u, n, **kw: {"units": u, "long_name": n, **kw}
    obj = lambda f: np.array([f(s) for s in trajs], dtype=object)
    sessions = {} if all(s.session is None for s in trajs) else {"session": (
        "trajectory", np.array([-1 if s.session is None else s.session for s in trajs], np.int32),
        A("1", "the campaign session the trajectory was logged in (00: the paper protocol's)"))}
    return xr.Dataset(
        {
            "lat": ("obs", cat(lambda s: s.lat), A("degrees_north", "latitude of the fix", standard_name="latitude")),
            "lon": ("obs", cat(lambda s: s.lon), A("degrees_east", "longitude of the fix", standard_name="longitude")),
            "east_m": ("obs", cat(lambda s: s.east), A("m", f"east of {frame_note}")),
            "north_m": ("obs", cat(lambda s: s.north), A("m", f"north of {frame_note}")),
            "fix_offset_s": ("obs", cat(lambda s: s.fix_offset), A("s", "time of the fix minus the grid time")),
            "real_fix": ("obs", cat(lambda s: s.real).astype(np.int8),
                         A("1", "1: a fix stands for the grid time; 0: filled between the fixes around it")),
            "wind_east_mps": ("obs", cat(lambda s: s.wind[:, 0]), A("m s-1", f"10 m wind, east ({forcing_note})",
                                                                   standard_name="eastward_wind")),
            "wind_north_mps": ("obs", cat(lambda s: s.wind[:, 1]), A("m s-1", f"10 m wind, north ({forcing_note})",
                                                                    standard_name="northward_wind")),
            "current_east_mps": ("obs", cat(lambda s: s.current[:, 0]), A("m s-1", f"surface current, east ({forcing_note})",
                                                                         standard_name="eastward_sea_water_velocity")),
            "current_north_mps": ("obs", cat(lambda s: s.current[:, 1]), A("m s-1", f"surface current, north ({forcing_note})",
                                                                          standard_name="northward_sea_water_velocity")),
            "trajectory_id": ("trajectory", obj(lambda s: s.seg_id), A("1", "trajectory identifier (track-segment)",
                                                                       cf_role="trajectory_id")),
            "track_id": ("trajectory", obj(lambda s: s.track_id), A("1", "track identifier")),
            "object_type": ("trajectory", obj(lambda s: s.object_type), A("1", "catalogue object type")),
            "source_file": ("trajectory", obj(lambda s: s.source_file), A("1", "file the track came from")),
            "origin_lat": ("trajectory", np.array([s.origin_lat for s in trajs], float),
                           A("degrees_north", "latitude of the trajectory's frame origin")),
            "origin_lon": ("trajectory", np.array([s.origin_lon for s in trajs], float),
                           A("degrees_east", "longitude of the trajectory's frame origin")),
            "rowSize": ("trajectory", np.array([len(s.t) for s in trajs], np.int32),
                        A("1", "samples of each trajectory", sample_dimension="obs")),
            **sessions,
        },
        coords={"time": ("obs", cat(lambda s: s.t), A("seconds since 1970-01-01T00:00:00Z", "grid time (UTC)",
                                                      standard_name="time", calendar="standard"))},
        attrs={"Conventions": "CF-1.11", "featureType": "trajectory", **attrs},
    )
