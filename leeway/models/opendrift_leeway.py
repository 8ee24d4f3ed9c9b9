"""OpenDrift's own Leeway model as a baseline, seeded at each test window's last fix.

OpenDrift (GPL-2.0, the ``opendrift`` package) implements the USCG/Allen & Plourde leeway model
used operationally in search and rescue: per element a downwind and a crosswind leeway, each
``slope * U10 + offset`` with coefficients drawn from the object category's spread in its
``OBJECTPROP.DAT`` table, random jibing between the two crosswind sides, plus the current.

Each test window becomes ``members`` elements released at the window's forecast origin t0 and
last fix, of the object category mapped from the catalogue object's kind (``opendrift``
params), run with a time step of t_h; the forecast is the ensemble mean position at each lead.
Forcing follows the forecast contract: a reader gives every window its own wind and current --
the observed ones at the lead times (``hindcast``) or those observed at t0 held
(``persistence``) -- by giving every window its own place: window i is released at a virtual
site 0.01 deg (~1 km) from the next, far more than anything drifts in l_d t_h, and the reader
looks the window up from an element's position.  The virtual sites lie near 0 N 0 E, where
OpenDrift's float32 positions resolve ~1 cm (at the lake's 33 N, 97 W they would resolve only
~0.1-0.4 m, as much as the errors being measured); OpenDrift's Leeway has no latitude-dependent
physics, so nothing else changes.  Positions are converted back to the window's east/north by
the local scale of the ellipsoid at its virtual site.  Times are relative: OpenDrift runs on
an arbitrary epoch (2000-01-01), its physics does not depend on the date, and so (``clock =
common``) every window of a run is seeded at one virtual time, whatever its origin time: a run
holds as many windows as there are sites, and a drifter archive whose tracks each fall on their
own minute past the hour needs no more runs than one on the hour.  A window whose elements drift
out of their site's cell is found after the run and run again at twice the spacing.
"""

from __future__ import annotations

import logging
import os
from datetime import datetime, timedelta

import numpy as np

from leeway.progress import track

log = logging.getLogger("leeway.opendrift")
SPACING_DEG = 0.01
EPOCH = datetime(2000, 1, 1)
# OpenDrift's own log goes to a null stream (without a handler of ours it installs coloredlogs on
# the root logger at its level, which would silence the pipeline's own log)
_QUIET = logging.StreamHandler(open(os.devnull, "w"))
ROW = 200                     # windows per row of virtual sites


def _ellipsoid_scales(lat_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Metres per degree of longitude and latitude on WGS84 at ``lat_deg``."""
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = np.deg2rad(lat_deg)
    s = 1 - e2 * np.sin(phi) ** 2
    return np.deg2rad(1) * a * np.cos(phi) / np.sqrt(s), np.deg2rad(1) * a * (1 - e2) / s ** 1.5


def category_index(model, name: str) -> int:
    """The number of an OpenDrift Leeway object category from its OBJKEY (e.g. LIFE-RAFT-NB-2)."""
    for k, prop in model.leewayprop.items():
        if prop["OBJKEY"].strip() == name:
            return int(k)
    raise ValueError(f"OpenDrift has no Leeway object category {name!r} (see opendrift/models/OBJECTPROP.DAT)")


def category_names() -> dict[str, str]:
    """OBJKEY -> description of every OpenDrift Leeway object category."""
    from opendrift.models.leeway import Leeway
    o = Leeway(loglevel=50, logfile=[_QUIET])
    return {p["OBJKEY"].strip(): p["Description"].strip() for p in o.leewayprop.values()}


def _reader(lon0, lat0, t0: np.ndarray, t_h: float, forcing: np.ndarray, mode: int, start: datetime,
            spacing: float = SPACING_DEG, row_len: int = ROW, windows: np.ndarray | None = None):
    """A ContinuousReader that gives every virtual site its own window's forcing time series; site
    ``j`` (row-major, ``row_len`` per row) is window ``windows[j]`` (default: window ``j``)."""
    from opendrift.readers.basereader.continuous import ContinuousReader

    windows = np.arange(len(t0)) if windows is None else np.asarray(windows)

    class WindowForcing(ContinuousReader):
        def __init__(self):
            self.variables = ["x_wind", "y_wind", "x_sea_water_velocity", "y_sea_water_velocity",
                              "land_binary_mask"]
            self.proj4 = "+proj=latlong"
            self.xmin, self.xmax, self.ymin, self.ymax = -180, 180, -90, 90
            self.start_time = start
            self.end_time = start + timedelta(seconds=float(t0[windows].max() + (forcing.shape[2] + 2) * t_h))
            self.time_step = timedelta(seconds=t_h)
            self.name = "leeway_windows"
            super().__init__()

        def get_variables(self, requested, time=None, x=None, y=None, z=None):
            col = np.rint((np.asarray(x) - lon0) / spacing).astype(int)
            row = np.rint((np.asarray(y) - lat0) / spacing).astype(int)
            w = windows[np.clip(row * row_len + col, 0, len(windows) - 1)]
            tau = (time - start).total_seconds() - t0[w]
            # step k of the forcing: at the origin (k = 0) the value observed at t0, then each lead
            k = np.clip(np.floor(tau / t_h + 1e-6).astype(int), 0, forcing.shape[2])
            f = np.where(k[:, None] == 0, forcing[w, -1, 0], forcing[w, mode, np.maximum(k - 1, 0)])
            out = {"time": time, "x": x, "y": y, "z": z}
            names = ["x_wind", "y_wind", "x_sea_water_velocity", "y_sea_water_velocity"]
            for v in requested:
                out[v] = np.zeros(np.shape(x)) if v == "land_binary_mask" else f[:, names.index(v)]
            return out

    return WindowForcing()


def leeway_forecasts(origin_en: np.ndarray, origin_t_s: np.ndarray, forcing: np.ndarray, object_type: list[str],
                     lead_s: np.ndarray, t_h: float, members: int = 10, seed: int = 0, chunk_s: float = 400.0,
                     progress: bool = False, spacing_deg: float = SPACING_DEG, row: int = ROW,
                     clock: str = "common", max_elements: int = 200_000) -> np.ndarray:
    """(mode, W, L, 2) ensemble-mean OpenDrift Leeway forecasts (absolute east/north, m).

    ``origin_en`` (W, 2) last fixes; ``origin_t_s`` (W,) origin times (s, any epoch);
    ``forcing`` (W, mode, L, 4) wind and current at the leads per mode (the windows'
    ``forcing_lead``; its last mode must be ``persistence``, whose values are those at t0);
    ``object_type`` (W,) OpenDrift object category names.  ``spacing_deg`` / ``row``: the virtual
    sites' spacing and sites per row (a site must be farther from the next than anything drifts:
    hours-long leads need degrees).

    ``clock``: ``common`` (default) seeds every window of a run at one virtual time: the reader
    gives each window its forcing relative to its own origin and OpenDrift's Leeway has no clock
    of its own, so a run holds as many windows as there are sites (and at most ``max_elements``
    elements), whatever their origin times; ``origin`` seeds each window at its own origin time,
    one run per phase of the origins on the t_h grid and per ``chunk_s`` of origins (the schedule
    before, kept for the benchmark: a drifter archive whose tracks each have their own phase needs
    hundreds of runs).  A window whose elements drift out of their site's cell (the reader would
    hand them another window's forcing) is run again at twice the spacing.
    """
    if clock not in ("common", "origin"):
        raise ValueError(f"clock {clock!r}: expected 'common' or 'origin'")
    W, L = len(origin_t_s), len(lead_s)
    out = np.zeros((forcing.shape[1], W, L, 2))
    todo, spacing = np.arange(W), spacing_deg
    for _ in range(6):
        escaped = _forecasts(out, todo, origin_en, origin_t_s, forcing, object_type, lead_s, t_h, members, seed,
                             chunk_s, progress, spacing, row, clock, max_elements)
        if not len(escaped):
            break
        log.info("OpenDrift Leeway: %d of %d windows drifted out of their %.3g-degree site; run again at %.3g degrees",
                 len(escaped), len(todo), spacing, 2 * spacing)
        todo, spacing, row = escaped, 2 * spacing, max(1, row // 2)
    else:
        raise RuntimeError(f"OpenDrift Leeway: {len(todo)} windows drift farther than {spacing / 2:g} degrees")
    if not np.isfinite(out).all():
        raise RuntimeError("OpenDrift Leeway produced non-finite positions (elements deactivated?)")
    return out


def _forecasts(out, todo, origin_en, origin_t_s, forcing, object_type, lead_s, t_h, members, seed, chunk_s,
               progress, spacing_deg, row, clock, max_elements) -> np.ndarray:
    """Fill ``out`` for windows ``todo``; the windows whose elements left their site's cell."""
    from opendrift.models.leeway import Leeway

    start_utc = EPOCH
    site_lat = site_lon = 0.5 * spacing_deg
    n_modes = forcing.shape[1]
    # virtual sites are reused by every run: a run seeds at most `capacity` windows, each at its own site
    capacity = row * max(1, int((80.0 - site_lat) // spacing_deg) + 1)
    if row * spacing_deg + site_lon > 180:
        raise ValueError(f"{row} sites per row at {spacing_deg} deg spacing do not fit in 180 deg of longitude")
    if clock == "common":
        t_seed = np.zeros(len(origin_t_s))               # every window at the run's one virtual time
        per_run = max(1, min(capacity, max_elements // max(members, 1)))
        tasks = [(m, todo[b:b + per_run]) for b in range(0, len(todo), per_run) for m in range(n_modes)]
    else:
        t_seed = np.asarray(origin_t_s, float)
        # a run's windows share the phase of their origins on the t_h grid (OpenDrift steps them together)
        phase = np.round(np.mod(t_seed[todo] - t_seed[todo].min(), t_h), 6)
        tasks = []
        for ph in np.unique(phase):
            idx = todo[phase == ph]
            order = idx[np.argsort(t_seed[idx], kind="stable")]
            edges = np.arange(t_seed[order].min(), t_seed[order].max() + chunk_s, chunk_s)
            for a in edges:
                sel = order[(t_seed[order] >= a) & (t_seed[order] < a + chunk_s)]
                for b in range(0, len(sel), capacity):
                    tasks += [(m, sel[b:b + capacity]) for m in range(n_modes)]
    escaped = set()
    for m, sel in track(tasks, "OpenDrift Leeway", "run", enabled=progress, leave=False):
        # the same draws for every mode of the same windows: the modes differ by their forcing alone
        run_seed = (seed * 7919 + int(origin_t_s[sel[0]]) + len(sel)) % 2 ** 32
        j = np.arange(len(sel))                          # this run's sites, reused by the next run
        lon_j = site_lon + (j % row) * spacing_deg
        lat_j = site_lat + (j // row) * spacing_deg
        mx, my = _ellipsoid_scales(lat_j)
        site = {int(w): k for k, w in enumerate(sel)}     # window -> its position in this run (and in j)
        # a handler of ours (no coloredlogs on the root logger); the seed: OpenDrift reseeds numpy here
        o = Leeway(loglevel=50, logfile=[_QUIET], seed=run_seed)
        o.set_config("general:use_auto_landmask", False)
        o.add_reader(_reader(site_lon, site_lat, t_seed, t_h, forcing, m, start_utc, spacing_deg, row, sel))
        first = start_utc + timedelta(seconds=float(t_seed[sel].min()))
        seeded = []            # window of each element, in seeding order: category by category
        for cat in sorted(set(object_type[i] for i in sel)):
            s = np.array([i for i in sel if object_type[i] == cat])
            rep = np.repeat(s, members)
            seeded.append(rep)
            times = [start_utc + timedelta(seconds=float(t_seed[i])) for i in rep]
            js = np.array([site[i] for i in rep])
            o.seed_elements(lon=lon_j[js], lat=lat_j[js], time=times if len(times) > 2 else times[0],
                            object_type=category_index(o, cat), number=len(rep), radius=0)
        end = start_utc + timedelta(seconds=float(t_seed[sel].max() + lead_s[-1]))
        o.run(end_time=end, time_step=t_h, time_step_output=t_h)
        res = o.result
        lon, lat = np.asarray(res.lon.values, float), np.asarray(res.lat.values, float)   # (element, time)
        t_out = np.array([(np.datetime64(t, "ns") - np.datetime64(first.replace(tzinfo=None), "ns"))
                          / np.timedelta64(1, "s") for t in res.time.values])
        seeded = np.concatenate(seeded)
        base = float(t_seed[sel].min())
        for i in sel:
            e = np.flatnonzero(seeded == i)
            k = np.searchsorted(t_out, t_seed[i] - base + lead_s - 1e-6)
            if (k >= len(t_out)).any() or np.abs(t_out[np.minimum(k, len(t_out) - 1)] - (t_seed[i] - base + lead_s)).max() > 1e-3:
                raise RuntimeError(f"OpenDrift output does not reach every lead of window {i} (origin times "
                                   "must lie on the t_h grid of the earliest origin)")
            ji = site[int(i)]
            dlon_e, dlat_e = lon[e][:, k] - lon_j[ji], lat[e][:, k] - lat_j[ji]
            if np.nanmax(np.abs(dlon_e)) >= 0.5 * spacing_deg or np.nanmax(np.abs(dlat_e)) >= 0.5 * spacing_deg:
                escaped.add(int(i))                       # the reader looked up another site for them
                continue
            out[m, i, :, 0] = origin_en[i, 0] + np.nanmean(dlon_e, axis=0) * mx[ji]
            out[m, i, :, 1] = origin_en[i, 1] + np.nanmean(dlat_e, axis=0) * my[ji]
    return np.array(sorted(escaped), dtype=int)
