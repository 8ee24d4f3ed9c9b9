"""Raw instrument logs -> the observations contract (:mod:`leeway.data.observations`: one CF
trajectory per object, east/north about the site origin, the instruments' forcing along it) (paper §II-A).

* wind: volts -> speed at the anemometer height -> 10 m speed by the power law of Eq. (1);
  direction (blowing *from*) rotated from magnetic to true north by the declination
  (``ingest.magnetic_declination_deg``, east positive: true = magnetic + declination)
  when ``ingest.wind_direction_reference`` is ``magnetic``; then east/north components
  of the velocity (pointing where the wind blows *to*).
* current: ft/s -> m/s, bearing of travel (magnetic) -> true -> east/north, and on the
  common grid the *last reading logged by then held* (a reading is known only once it is
  taken: interpolating towards the next one, up to 5 minutes ahead, would leak the future
  into every forecast).
* drift: GPS fixes -> local east/north metres about the site origin (geodetic -> ECEF ->
  topocentric, :class:`leeway.geo.LocalFrame`); at each grid time the last fix at or before
  it (a void fix is replaced by the previous one, never by an interpolation to the next).

The common grid runs at ``sample_interval_s`` over the span every record covers (the flow
probe's first reading included).  Every value at grid time t is known at t: observations are
causal by construction (the forecast contract, README).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.data.catalogue import CatalogueObject
from leeway.data.observations import Trajectory, observations_dataset
from leeway.data.readers.lake_logs import FT_TO_M, PROBE_HEADER, WIND_HEADER, LogError, format_utc, read_csv_log, read_nmea_track
from leeway.geo import LocalFrame, bearing_to_vector
from leeway.params import Ingest, Instruments, Site
from leeway.wind import power_law

log = logging.getLogger("leeway.ingest")


def _check_gaps(path, times: np.ndarray, lines: np.ndarray, max_gap: float, what: str) -> None:
    gaps = np.diff(times)
    bad = np.flatnonzero(gaps > max_gap)
    if bad.size:
        i = bad[0]
        raise LogError(path, int(lines[i + 1]),
                       f"gap of {gaps[i]:.1f} s in the {what} before this line "
                       f"(longer than ingest.max_gap {max_gap} s)")


def _check_range(log, column: str, lo: float, hi: float, units: str) -> None:
    vals = log.columns[column]
    bad = np.flatnonzero((vals < lo) | (vals > hi))
    if bad.size:
        i = bad[0]
        raise LogError(log.path, int(log.lines[i]),
                       f"{column} = {vals[i]} outside the instrument range [{lo}, {hi}] {units}")


def _check_speed(path, lines: np.ndarray, speed: np.ndarray, limit: float, what: str, param: str) -> None:
    bad = np.flatnonzero(~(speed <= limit))
    if bad.size:
        i = bad[0]
        raise LogError(path, int(lines[i]), f"{what} {speed[i]:.3g} m/s is implausible (above ingest.{param} = "
                       f"{limit:g} m/s)")


def check_track(tr, e: np.ndarray, n: np.ndarray, params: Ingest) -> None:
    """GPS fixes a drifting object could have logged: near the site, no jumps (a flipped hemisphere
    letter or a mistyped degree passes the checksum, and would put the object kilometres away)."""
    dist = np.hypot(e, n)
    far = np.flatnonzero(~(dist <= params.max_distance_from_site_m))
    if far.size:
        i = far[0]
        raise LogError(tr.path, int(tr.lines[i]), f"fix {dist[i]:.4g} m from the site origin (farther than "
                       f"ingest.max_distance_from_site_m = {params.max_distance_from_site_m:g} m)")
    if len(e) > 1:
        speed = np.hypot(np.diff(e), np.diff(n)) / np.diff(tr.time)
        fast = np.flatnonzero(speed > params.max_object_speed_mps)
        if fast.size:
            i = fast[0]
            raise LogError(tr.path, int(tr.lines[i + 1]),
                           f"fix {np.hypot(e[i + 1] - e[i], n[i + 1] - n[i]):.4g} m from the previous one "
                           f"(line {int(tr.lines[i])}) in {tr.time[i + 1] - tr.time[i]:g} s: {speed[i]:.3g} m/s, "
                           f"faster than ingest.max_object_speed_mps = {params.max_object_speed_mps:g} m/s")


def read_wind(path: Path, instruments: Instruments, params: Ingest):
    """Wind monitor log -> (POSIX time, 10 m wind east, north [m/s], from-bearing true [deg])."""
    log = read_csv_log(path, WIND_HEADER)
    fs = instruments.voltage_full_scale_v
    for col in ("speed_v", "direction_v"):
        _check_range(log, col, 0.0, fs, "V")
    _check_gaps(path, log.time, log.lines, params.max_gap_s, "wind record")
    speed_ref = log.columns["speed_v"] / fs * instruments.wind_speed_full_scale_mps
    bearing_from = log.columns["direction_v"] / fs * instruments.wind_direction_full_scale_deg
    if params.wind_direction_reference == "magnetic":
        bearing_from = bearing_from + params.magnetic_declination_deg
    speed10 = power_law(speed_ref, instruments.anemometer_height_m, params.wind_height_m,
                        params.power_law_beta)
    _check_speed(path, log.lines, speed10, params.max_wind_mps, "10 m wind speed", "max_wind_mps")
    east, north = bearing_to_vector(speed10, bearing_from + 180.0)
    return log.time, east, north, np.mod(bearing_from, 360.0)


def read_current(path: Path, params: Ingest):
    """Flow-probe log -> (POSIX time, current east, north [m/s])."""
    log = read_csv_log(path, PROBE_HEADER)
    _check_range(log, "speed_ftps", 0.0, 25.0, "ft/s")  # FP111 range 0.3-19.9 ft/s, with margin
    _check_range(log, "direction_deg_magnetic", 0.0, 360.0, "deg")
    _check_gaps(path, log.time, log.lines, params.max_probe_gap_s, "flow-probe readings")
    speed = log.columns["speed_ftps"] * FT_TO_M
    _check_speed(path, log.lines, speed, params.max_current_mps, "current speed", "max_current_mps")
    east, north = bearing_to_vector(speed, log.columns["direction_deg_magnetic"]
                                    + params.magnetic_declination_deg)
    return log.time, east, north


def hold_last(grid: np.ndarray, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The last value logged at or before each grid time (zero-order hold; causal).

    ``times`` increasing; every grid time must be at or after ``times[0]``.
    """
    i = np.searchsorted(times, grid + 1e-6, side="right") - 1
    if (i < 0).any():
        raise ValueError(f"grid starts at {grid[0]} before the first record time {times[0]}")
    return np.asarray(values)[i]


def _check_overlap(wind_path: Path, wt: np.ndarray, tracks: list, params: Ingest) -> None:
    """Every record covers (nearly) the same span: one that starts late or stops early would
    silently cut every other record to its span."""
    spans = [(wind_path, wt[0], wt[-1])] + [(tr.path, tr.time[0], tr.time[-1]) for tr, _, _ in tracks]
    earliest, latest = min(s for _, s, _ in spans), max(e for _, _, e in spans)
    first, last = max(s for _, s, _ in spans), min(e for _, _, e in spans)
    tol = params.max_record_mismatch_s
    for path, s, e in spans:
        cut = []
        if s - earliest > tol:
            cut.append(f"starts {s - earliest:.0f} s after the earliest record")
        if latest - e > tol:
            cut.append(f"ends {latest - e:.0f} s before the latest record")
        if not cut:
            continue
        what = (f"this record {' and '.join(cut)} (more than ingest.max_record_mismatch_s = {tol:g} s): every "
                f"record would be cut to {format_utc(first)} .. {format_utc(last)} ({max(last - first, 0):.0f} s)")
        if params.on_short_record == "error":
            raise LogError(path, None, what + "; set ingest.on_short_record: warn to accept the cut")
        log.warning("%s: %s", path, what)


SESSION_PREFIX = "session_"


def session_dir(k: int) -> str:
    """The folder of a campaign's session ``k`` under the raw directory."""
    return f"{SESSION_PREFIX}{k:02d}"


def session_dirs(raw_dir: Path, key: str) -> list[Path]:
    """The session folders of a campaign (``session_00``, ``session_01``, ... in order), or
    ``[raw_dir]`` where the logs lie in the raw directory itself (one session, as the paper's)."""
    if not raw_dir.is_dir():
        raise LogError(raw_dir, None, f"raw log directory not found (param {key})")
    sessions = sorted(d for d in raw_dir.iterdir() if d.is_dir() and d.name.startswith(SESSION_PREFIX))
    if (raw_dir / "wind.csv").exists():
        if sessions:
            raise LogError(raw_dir, None, f"both a wind.csv and session folders ({sessions[0].name}, ...): expected the "
                           "logs of one session in the folder itself or one folder session_<kk>/ per session, not both")
        return [raw_dir]
    if not sessions:
        raise LogError(raw_dir, None, "no wind.csv and no session_<kk>/ folders: expected the logs of one session "
                       "(wind.csv, flow_probe.csv, gps_<id>.nmea) or one folder of them per session (docs/data.md)")
    want = [session_dir(k) for k in range(len(sessions))]
    if [d.name for d in sessions] != want:
        raise LogError(raw_dir, None, f"session folders {[d.name for d in sessions]}: expected {want} (numbered "
                       "from 00 without a gap; session 00 is the paper protocol's)")
    return sessions


def ingest(raw_dir: str | Path, objects: list[CatalogueObject], site: Site, instruments: Instruments,
           params: Ingest, key: str = "datasets.<name>.source.raw_dir") -> xr.Dataset:
    """Parse every log in ``raw_dir`` (the param ``key``) into the observations contract: one
    trajectory per object and session (a campaign: one ``session_<kk>/`` folder of logs per
    session, each on its own clock; their ``session`` numbers the trajectories)."""
    raw_dir = Path(raw_dir)
    dirs = session_dirs(raw_dir, key)
    campaign = dirs != [raw_dir]
    trajs, starts = [], []
    for k, d in enumerate(dirs):
        tr, start = _ingest_session(d, objects, site, instruments, params, k if campaign else None)
        trajs += tr
        starts.append(start)
    held = sum(int((~t.real).sum()) for t in trajs)
    if held:
        log.info("%s: %d of %d object samples hold an older GPS fix (gaps <= ingest.max_gap_s); they are never a "
                 "forecast origin", raw_dir, held, sum(len(t.t) for t in trajs))
    attrs = {"sample_interval_s": params.sample_interval_s, "start_utc": format_utc(starts[0], 0),
             "origin_lat_deg": site.origin_lat_deg, "origin_lon_deg": site.origin_lon_deg,
             "origin_height_m": site.lake_height_m,
             "frame": "local tangent plane (ENU) about the site origin (the dock), WGS84; x = east, y = north",
             "magnetic_declination_deg": params.magnetic_declination_deg, "source_dir": str(raw_dir)}
    if campaign:
        attrs |= {"sessions": len(dirs), "session_start_utc": "; ".join(format_utc(s, 0) for s in starts)}
        log.info("%s: a campaign of %d sessions, %d trajectories", raw_dir, len(dirs), len(trajs))
    return observations_dataset(trajs, attrs,
                                forcing_note="the site's instruments: wind monitor at 10 m, last flow-probe reading held",
                                frame_note="the site origin (the dock)")


def _ingest_session(raw_dir: Path, objects: list[CatalogueObject], site: Site, instruments: Instruments,
                    params: Ingest, session: int | None) -> tuple[list[Trajectory], float]:
    """One session's logs -> its trajectories (one per object, on the session's common grid) and its
    start (POSIX s)."""
    wt, we, wn, wfrom = read_wind(raw_dir / "wind.csv", instruments, params)
    ct, ce, cn = read_current(raw_dir / "flow_probe.csv", params)
    frame = LocalFrame(site.origin_lat_deg, site.origin_lon_deg, site.lake_height_m)
    tracks = []
    for obj in objects:
        tr = read_nmea_track(raw_dir / f"gps_{obj.id}.nmea")
        _check_gaps(tr.path, tr.time, tr.lines, params.max_gap_s, "GPS fixes")
        e, n, _ = frame.to_enu(tr.lat_deg, tr.lon_deg)
        check_track(tr, e, n, params)
        tracks.append((tr, e, n))
    _check_overlap(raw_dir / "wind.csv", wt, tracks, params)

    start = max([wt[0], ct[0]] + [tr.time[0] for tr, _, _ in tracks])
    end = min([wt[-1]] + [tr.time[-1] for tr, _, _ in tracks])
    start = np.ceil(start)
    if end - start < 10 * params.sample_interval_s:
        raise LogError(raw_dir, None, f"the records overlap for only {max(end - start, 0):.0f} s "
                       f"({format_utc(start)} to {format_utc(end)})")
    if end - ct[ct <= end][-1] > params.max_probe_gap_s:
        raise LogError(raw_dir / "flow_probe.csv", None,
                       f"the last flow-probe reading is more than ingest.max_probe_gap_s = "
                       f"{params.max_probe_gap_s:g} s before the record end ({format_utc(end)})")
    grid = np.arange(start, end + 1e-9, params.sample_interval_s)

    wind = np.stack([hold_last(grid, wt, we), hold_last(grid, wt, wn)], axis=1)
    current = np.stack([hold_last(grid, ct, ce), hold_last(grid, ct, cn)], axis=1)
    trajs = []
    for obj, (tr, e, n) in zip(objects, tracks):
        offset = hold_last(grid, tr.time, tr.time) - grid                 # the held fix's age (<= 0)
        name = obj.id if session is None else f"{raw_dir.name}/{obj.id}"
        trajs.append(Trajectory(name, name, obj.id, tr.path.name if session is None else f"{raw_dir.name}/{tr.path.name}",
                                grid.copy(), offset,
                                offset > -0.5 * params.sample_interval_s, hold_last(grid, tr.time, tr.lat_deg),
                                hold_last(grid, tr.time, tr.lon_deg), hold_last(grid, tr.time, e),
                                hold_last(grid, tr.time, n), wind, current, site.origin_lat_deg, site.origin_lon_deg,
                                session))
    return trajs, start
