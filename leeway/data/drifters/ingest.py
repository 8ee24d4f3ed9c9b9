"""Drifter tracks onto a regular time grid: the ragged observations contract.

Every track is put on the grid of multiples of ``sample_interval_s`` (UTC, on the hour for 3600 s):
a grid time takes the fix nearest to it within ``snap_tolerance_s`` (its position and forcing),
and a grid time with no such fix is missing.  A missing grid time between two fixes at most
``max_gap_s`` apart on the grid (the grid times nearest them: a fix's jitter about its hour does
not turn one missing hourly fix into a longer gap) is *filled* by linear interpolation between them
(flagged ``real_fix = 0``);
a longer gap **splits the track**: each run of grid times with fixes or fills, starting and
ending on a fix, is a segment, and segments shorter than ``min_samples`` are dropped (logged).
Positions are east/north metres about each segment's own first fix
(:class:`leeway.geo.LocalFrame`), lat/lon kept.  A track whose file has no wind or current
takes them from the gridded CF fields of ``raw_dir/forcing/*.nc``, sampled at its fixes.

Causality: the windows stage puts forecast origins on real fixes only, so a filled encoder sample
rests on fixes at or before the origin; and since a fix up to ``snap_tolerance_s`` after a grid
time may stand for it, a forecast from origin t0 is one a planner could issue at
t0 + snap_tolerance_s (the README says so): nothing later than that is in its inputs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.data.observations import Trajectory, observations_dataset
from leeway.data.readers.drifter_tracks import Track, read_tracks
from leeway.errors import LogError
from leeway.geo import LocalFrame

log = logging.getLogger("leeway.data.drifters")


@dataclass
class Segment:
    track: Track
    seg_id: str
    t: np.ndarray           # grid times, s since 1970 UTC
    fix_offset: np.ndarray  # fix time - grid time (s); 0 where filled
    real: np.ndarray        # a fix stands for the grid time (False: filled between fixes)
    lat: np.ndarray
    lon: np.ndarray
    east: np.ndarray        # m about the segment's first fix
    north: np.ndarray
    wind: np.ndarray
    current: np.ndarray


def _at_grid(f, t, g, real, idx):
    """(G, 2) a fix's own forcing at its grid time; between the fixes around a filled time."""
    return np.where(real[:, None], f[idx], np.stack([np.interp(g, t, f[:, j]) for j in range(2)], 1))


def _why(t: Tally, tr: Track, dt: float, tol: float, grid_phase: str, key: str = "datasets.<name>") -> str:
    parts = []
    if t.off_grid:
        text = f"{t.off_grid} off the grid: no grid time within snap_tolerance_s = {tol:g} s"
        if grid_phase == "utc" and t.off_grid > 0.5 * (t.fixes - t.no_position):
            text += (f"; the fixes fall {track_phase(tr.t, dt) / 60:.0f} min after the grid times: "
                     f"{key}.source.grid_phase: track follows them")
        parts.append(text)
    if t.short:
        parts.append(f"{t.short} in segments too short")
    if t.no_position:
        parts.append(f"{t.no_position} without a position")
    return "; ".join(parts)


def read_fields(folder: Path) -> dict:
    """Gridded CF wind and current fields of ``folder/*.nc`` (by standard_name, as `leeway forecast`
    reads them): {"wind": [Field, ...], "current": [...]}."""
    from leeway.data.readers.forcing import read_field
    from leeway.errors import UsageError

    out = {"wind": [], "current": []}
    for f in sorted(folder.glob("*.nc")) if folder.is_dir() else []:
        for what in out:
            try:
                out[what].append(read_field(f, what))
            except UsageError as exc:
                if "no " + what + " variables" not in str(exc):
                    raise LogError(f, None, str(exc).removeprefix(f"{f}: ")) from None
    return out


def sample_fields(fields: list, what: str, tr: Track) -> np.ndarray:
    """(N, 2) a gridded field's values at the track's fixes (linear in time, latitude and longitude)."""
    from scipy.interpolate import RegularGridInterpolator

    for fl in fields:
        inside = fl.time[0] <= tr.t.min() and tr.t.max() <= fl.time[-1]
        if fl.gridded:
            inside &= bool((fl.lat[0] <= tr.lat.min()) & (tr.lat.max() <= fl.lat[-1])
                           & (fl.lon[0] <= tr.lon.min()) & (tr.lon.max() <= fl.lon[-1]))
        if not inside:
            continue
        if not fl.gridded:
            return np.stack([np.interp(tr.t, fl.time, c[:, 0, 0]) for c in (fl.u, fl.v)], axis=1)
        pts = np.stack([tr.t, tr.lat, tr.lon], axis=1)
        return np.stack([RegularGridInterpolator((fl.time, fl.lat, fl.lon), c)(pts) for c in (fl.u, fl.v)], axis=1)
    raise LogError(tr.source, None, f"track {tr.track_id}: no {what} in the file and no gridded {what} field in "
                                    f"forcing/ covering its times and positions ({len(fields)} {what} fields there)")


def track_phase(t: np.ndarray, dt: float) -> float:
    """The phase (s after a multiple of ``dt``) of a track's grid: that of its first fix, so hourly
    fixes at 32 min past the hour give 1920 s. Only the first fix decides (causal: no later fix
    moves the grid times of earlier ones)."""
    return float(np.mod(t[0], dt))


@dataclass
class Tally:
    """What one track gave and lost: fixes read, used, off the grid, in short segments, no position."""

    fixes: int = 0
    used: int = 0
    off_grid: int = 0
    short: int = 0
    no_position: int = 0
    segments: int = 0

    def __iadd__(self, o):
        for k in vars(self):
            setattr(self, k, getattr(self, k) + getattr(o, k))
        return self

    @property
    def dropped(self) -> int:
        return self.fixes - self.used


def segments(tr: Track, dt: float, tol: float, min_samples: int, max_speed: float, max_gap: float,
             phase: float = 0.0, tally: Tally | None = None, key: str = "datasets.<name>") -> list[Segment]:
    """The gap-free segments of one track on the grid ``phase + k dt`` (see the module docstring);
    ``tally`` counts what was used and dropped, and why."""
    grid = phase + np.arange(np.ceil((tr.t[0] - tol - phase) / dt), np.floor((tr.t[-1] + tol - phase) / dt) + 1) * dt
    k = np.clip(np.searchsorted(tr.t, grid), 1, len(tr.t) - 1)
    near = np.where(np.abs(tr.t[k - 1] - grid) <= np.abs(tr.t[k] - grid), k - 1, k)
    ok = np.abs(tr.t[near] - grid) <= tol
    frame = LocalFrame(float(tr.lat[0]), float(tr.lon[0]))
    e, n, _ = frame.to_enu(tr.lat, tr.lon)
    # speed between consecutive fixes: an implausible one is refused, naming the sample
    sp = np.hypot(np.diff(e), np.diff(n)) / np.diff(tr.t)
    bad = np.flatnonzero(sp > max_speed)
    if len(bad):
        i = int(bad[0]) + 1
        raise LogError(tr.source, i, f"track {tr.track_id}: fix {i} implies {sp[bad[0]]:.2f} m/s from the previous "
                                     f"one, more than {key}.source.max_speed_mps = {max_speed:g}")
    # a grid time without a fix is filled between the fixes around it when they are <= max_gap apart on the
    # grid (the grid times nearest them), so that a fix's jitter does not make one missing fix a longer gap
    after = np.clip(np.searchsorted(tr.t, grid, side="right"), 1, len(tr.t) - 1)
    on_grid = lambda tt: np.round((tt - phase) / dt) * dt
    span = on_grid(tr.t[after]) - on_grid(tr.t[after - 1])
    inside = (tr.t[after - 1] <= grid) & (grid <= tr.t[after])
    filled = ~ok & inside & (span <= max_gap)
    if len(np.unique(near[ok])) != ok.sum():
        raise LogError(tr.source, None, f"track {tr.track_id}: one fix nearest two grid times; "
                                        f"{key}.source.snap_tolerance_s must be under half {key}.source.sample_interval_s")
    out = []
    tally = tally if tally is not None else Tally()
    tally.fixes += tr.n_read or len(tr.t)
    tally.no_position += (tr.n_read or len(tr.t)) - len(tr.t)
    tally.off_grid += len(tr.t) - int(ok.sum())
    runs = np.flatnonzero(np.diff(np.concatenate([[0], (ok | filled).astype(int), [0]])))
    for a, b in zip(runs[::2], runs[1::2]):
        # a segment starts and ends on a real fix
        while a < b and not ok[a]:
            a += 1
        while b > a and not ok[b - 1]:
            b -= 1
        if b - a < min_samples:
            if b - a > 0:
                n_fix = int(ok[a:b].sum())
                tally.short += n_fix
                log.info("%s: track %s: a segment of %d samples (%d fixes) dropped (fewer than %d)",
                         Path(tr.source).name, tr.track_id, b - a, n_fix, min_samples)
            continue
        tally.used += int(ok[a:b].sum())
        tally.segments += 1
        g = grid[a:b]
        real = ok[a:b]
        idx = near[a:b]
        ee = np.where(real, e[idx], np.interp(g, tr.t, e))
        nn = np.where(real, n[idx], np.interp(g, tr.t, n))
        lat, lon, _ = frame.to_geodetic(ee, nn)
        fr = LocalFrame(float(lat[0]), float(lon[0]))
        ee, nn, _ = fr.to_enu(lat, lon)
        # forcing at a fix's grid time is the fix's own (nothing after grid time + snap tolerance);
        # at a filled time it is interpolated between the fixes around it, like the position
        out.append(Segment(tr, f"{tr.track_id}-{len(out)}", g, np.where(real, tr.t[idx] - g, 0.0), real, lat, lon,
                           ee, nn, _at_grid(tr.wind, tr.t, g, real, idx), _at_grid(tr.current, tr.t, g, real, idx)))
    return out


def ingest_directory(raw_dir: str | Path, types: list[str], dt: float, tol: float, min_samples: int,
                     max_speed: float, beta: float, max_gap: float, grid_phase: str = "utc",
                     max_dropped_fraction: float = 1.0, dataset: str | None = None) -> xr.Dataset:
    """Every ``*.nc`` of ``raw_dir`` -> the ragged observations dataset (CF DSG contiguous ragged).

    ``grid_phase``: ``utc`` puts every track on the multiples of ``dt`` (on the hour); ``track`` on
    the phase of its first fix (:func:`track_phase`). Every track that loses fixes says how many and why
    (a log line), a summary line counts tracks and fixes kept and dropped, and the ingest fails
    when it would drop more than ``max_dropped_fraction`` of the fixes, naming the main cause.
    ``dataset``: its name in params.yaml, which every message names (``datasets.<dataset>...``)."""
    key = f"datasets.{dataset}" if dataset else "datasets.<name>"
    raw_dir = Path(raw_dir)
    files = sorted(raw_dir.glob("*.nc"))
    if not files:
        raise LogError(raw_dir, None, f"no *.nc drifter files ({key}.source.raw_dir)")
    if not 0 <= tol < dt / 2:
        raise LogError(raw_dir, None, f"{key}.source.snap_tolerance_s = {tol:g} must be in [0, sample_interval_s / 2)")
    segs: list[Segment] = []
    total, n_tracks, kept_tracks = Tally(), 0, 0
    fields = read_fields(raw_dir / "forcing")
    for f in files:
        for tr in read_tracks(f, beta):
            if tr.wind is None:
                tr.wind = sample_fields(fields["wind"], "wind", tr)
            if tr.current is None:
                tr.current = sample_fields(fields["current"], "current", tr)
            if tr.object_type not in types:
                raise LogError(f, None, f"track {tr.track_id}: object type {tr.object_type!r} not in the catalogue "
                                        f"(types {types})")
            phase = track_phase(tr.t, dt) if grid_phase == "track" else 0.0
            mine = Tally()
            got = segments(tr, dt, tol, min_samples, max_speed, max_gap, phase, mine, key)
            segs += got
            total += mine
            n_tracks += 1
            kept_tracks += bool(got)
            if mine.dropped:
                why = _why(mine, tr, dt, tol, grid_phase, key)
                log.info("%s: track %s: %d of %d fixes kept, %d dropped (%s)%s", f.name, tr.track_id, mine.used,
                         mine.fixes, mine.dropped, why, "" if got else "; the whole track dropped")
    log.info("%s: %d of %d tracks kept (%d segments); %d of %d fixes kept, %d dropped (%d off the grid, %d in "
             "segments shorter than %d samples, %d without a position)", raw_dir, kept_tracks, n_tracks, total.segments,
             total.used, total.fixes, total.dropped, total.off_grid, total.short, min_samples, total.no_position)
    if total.fixes and total.dropped > max_dropped_fraction * total.fixes:
        main = max((("off the grid", total.off_grid), ("in too-short segments", total.short),
                    ("without a position", total.no_position)), key=lambda kv: kv[1])
        hint = (f" most fixes fall between grid times: set {key}.source.grid_phase: track (each track on its own phase)"
                if main[0] == "off the grid" and grid_phase == "utc" else
                f" lower {key}.windows.encoder_length/decoder_length or raise {key}.source.max_gap_s"
                if main[0] == "in too-short segments" else "")
        raise LogError(raw_dir, None, f"the ingest would drop {total.dropped} of {total.fixes} fixes "
                                      f"({total.dropped / total.fixes:.0%}; {key}.source.max_dropped_fraction = "
                                      f"{max_dropped_fraction:g}), most {main[0]} ({main[1]});{hint}")
    if not segs:
        raise LogError(raw_dir, None, f"no track holds a gap-free segment of {min_samples} samples")
    ids = [s.seg_id for s in segs]
    if len(set(ids)) != len(ids):
        where: dict[str, list[str]] = {}
        for sg in segs:
            where.setdefault(sg.seg_id, []).append(Path(sg.track.source).name)
        sid, files = next((k, v) for k, v in where.items() if len(v) > 1)
        tid = next(sg.track.track_id for sg in segs if sg.seg_id == sid)
        raise LogError(raw_dir, None, f"two tracks share the trajectory_id {tid!r} (in {' and '.join(files)}); "
                                      "give each track its own id")
    trajs = [Trajectory(sg.seg_id, sg.track.track_id, sg.track.object_type, Path(sg.track.source).name, sg.t,
                        sg.fix_offset, sg.real, sg.lat, sg.lon, sg.east, sg.north, sg.wind, sg.current,
                        float(sg.lat[0]), float(sg.lon[0])) for sg in segs]
    ds = observations_dataset(trajs, {
        "sample_interval_s": dt, "snap_tolerance_s": tol, "source_dir": str(raw_dir), "grid_phase": grid_phase,
        "tracks_read": n_tracks, "tracks_kept": kept_tracks, "fixes_read": total.fixes, "fixes_kept": total.used,
        "fixes_dropped_off_grid": total.off_grid, "fixes_dropped_short_segments": total.short,
        "fixes_dropped_no_position": total.no_position}, frame_note="the segment's first fix")
    return ds


def ingest_source(source, types: list[str], windows, dataset: str) -> xr.Dataset:
    """A dataset's trajectory source (``datasets.<dataset>.source``) -> the observations contract,
    keeping the segments long enough for one window (``windows``: encoder + decoder steps at the
    longest t_h), with a summary log line."""
    need = windows.encoder_length + windows.decoder_length
    min_samples = need * max(int(round(t / source.sample_interval_s)) for t in windows.t_h)
    ds = ingest_directory(source.raw_dir, types, source.sample_interval_s, source.snap_tolerance_s, min_samples,
                          source.max_speed_mps, source.wind_power_law_beta, source.max_gap_s, source.grid_phase,
                          source.max_dropped_fraction, dataset=dataset)
    log.info("datasets.%s: %d tracks -> %d segments, %d samples (%.0f h, %d filled); |fix - grid time| median %.0f s, "
             "max %.0f s", dataset, len(set(ds.track_id.values)), ds.sizes["trajectory"], ds.sizes["obs"],
             ds.sizes["obs"] * source.sample_interval_s / 3600, int((ds.real_fix.values == 0).sum()),
             np.median(np.abs(ds.fix_offset_s.values)), np.abs(ds.fix_offset_s.values).max())
    return ds
