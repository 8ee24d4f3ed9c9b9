"""Benchmark: the drifter branch at a real dataset's size, on hourly tracks whose fixes fall at
their own minutes past the hour (as real drifter archives do: track k at k mod 60 minutes).

Writes ``--tracks`` synthetic CF trajectory files (hourly fixes at hh:32, ``--hours`` long; current
plus 3 % of the wind, the forcing in the files), then times, on them:

* the ingest with ``grid_phase: utc`` -- refused, since it would drop every fix (the message is
  printed) -- and with ``grid_phase: track`` (every fix kept);
* the forecast windows (t_h = 1 h, l_e = 6, l_d = 24; the text embedding zeros, no model loaded);
* OpenDrift's Leeway baseline on every window (both forcing modes, ``--members`` elements each),
  the virtual sites reused run by run, on one virtual clock (``clock = common``); and, before and
  after in the same run, both clocks on the first ``--compare`` windows: ``origin`` (each window
  seeded at its own origin time, one run per phase and day of origins: the schedule before) and
  ``common``, with their windows per second, the ratio and how far apart their forecasts are;

and prints each stage's time per 10,000 windows.

    python bench/drifter_scale.py [--tracks 240] [--hours 200] [--members 10] [--compare 2000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

CATALOGUE = """objects:
  - {id: raft, name: Life raft, kind: inflatable, description: "Four-person inflatable life raft, no drogue.",
     mass_kg: 30.0, air_area_m2: 1.2, water_area_fraction: 0.4, opendrift_category: LIFE-RAFT-NB-2, cd: 1.1, cl: 0.0}
  - {id: skiff, name: Skiff, kind: rigid, description: "Small open aluminium skiff, swamped.",
     mass_kg: 150.0, air_area_m2: 0.8, water_area_fraction: 1.2, opendrift_category: SKIFF-2, cd: 1.0, cl: 0.1}
"""


def write_tracks(folder: Path, n: int, hours: int, seed: int = 0) -> None:
    from leeway.data.drifters.simulate import epoch_seconds, track_file

    rng = np.random.default_rng(seed)
    t0 = epoch_seconds("2024-01-01T00:00:00Z")
    for k in range(n):
        t = t0 + 60.0 * (k % 60) + 86400.0 * (k % 30) + 3600.0 * np.arange(hours)
        wind = np.stack([6 + 3 * np.sin(t / 9e4 + k), 2 * np.cos(t / 7e4)], 1) + rng.normal(0, 0.5, (hours, 2))
        cur = np.stack([0.15 + 0.1 * np.sin(t / 44712.0), 0.05 * np.cos(t / 44712.0)], 1)
        vel = cur + 0.03 * wind
        lat0, lon0 = 50.0 + (k % 20) * 0.5, -30.0 + (k // 20) * 0.5
        north = np.concatenate([[0.0], np.cumsum(vel[:-1, 1] * 3600.0)])
        east = np.concatenate([[0.0], np.cumsum(vel[:-1, 0] * 3600.0)])
        lat = lat0 + np.rad2deg(north / 6371e3)
        lon = lon0 + np.rad2deg(east / (6371e3 * np.cos(np.deg2rad(lat0))))
        ds = track_file({"t": t, "lat": lat, "lon": lon, "wind": wind, "current": cur},
                        "raft" if k % 2 else "skiff", f"t{k:04d}")
        ds.to_netcdf(folder / f"t{k:04d}.nc")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tracks", type=int, default=240)
    ap.add_argument("--hours", type=int, default=200)
    ap.add_argument("--members", type=int, default=10)
    ap.add_argument("--compare", type=int, default=2000, help="windows run on both clocks (before/after)")
    ap.add_argument("--json")
    a = ap.parse_args()
    logging.getLogger("opendrift").setLevel(logging.ERROR)
    from leeway.data.catalogue import load_catalogue
    from leeway.data.drifters.ingest import ingest_directory
    from leeway.data.windows import protocol_spec, windows_from_observations
    from leeway.errors import LogError
    from leeway.models.opendrift_leeway import leeway_forecasts

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw"
        raw.mkdir()
        write_tracks(raw, a.tracks, a.hours)
        (Path(tmp) / "catalogue.yaml").write_text(CATALOGUE)
        types = load_catalogue(Path(tmp) / "catalogue.yaml")
        ids = [t.id for t in types]
        l_e, l_d = 6, 24
        args = (ids, 3600.0, 600.0, (l_e + l_d), 5.0, 0.11, 7200.0)
        try:
            ingest_directory(raw, *args, grid_phase="utc", max_dropped_fraction=0.25)
            print("grid_phase utc: ingested (unexpected)")
        except LogError as exc:
            print(f"grid_phase utc: refused: {exc}")
        t = time.perf_counter()
        obs = ingest_directory(raw, *args, grid_phase="track", max_dropped_fraction=0.25)
        rows["ingest_s"] = time.perf_counter() - t
        print(f"grid_phase track: {obs.attrs['fixes_kept']} of {obs.attrs['fixes_read']} fixes kept, "
              f"{obs.sizes['trajectory']} segments, {rows['ingest_s']:.1f} s")
        coef = np.array([[t.cd, t.cl] for t in types])
        t = time.perf_counter()
        win = windows_from_observations(obs, types, coef, np.zeros((len(types), 384), np.float32),
                                        protocol_spec("forecast", "leave_type_out", 3600, l_e, l_d))
        rows["windows_s"] = time.perf_counter() - t
        n = win.sizes["window"]
        rows["windows"] = n
        print(f"windows: {n} in {rows['windows_s']:.1f} s")
        cat = [types[j].opendrift_category for j in win.window_object.values]
        args = (win.origin.values.astype(float), win.origin_time_s.values.astype(float),
                win.forcing_lead.values.astype(float), cat, win.lead.values.astype(float), 3600.0)
        kw = dict(members=a.members, seed=1, chunk_s=86400.0, progress=True, spacing_deg=2.0, row=60)
        t = time.perf_counter()
        fc = leeway_forecasts(*args, **kw)
        rows["opendrift_s"] = time.perf_counter() - t
        assert np.isfinite(fc).all()
        print(f"OpenDrift Leeway, one virtual clock: {n} windows x 2 modes in {rows['opendrift_s']:.1f} s "
              f"({n / rows['opendrift_s']:.0f} windows/s)")
        c = min(a.compare, n)
        sub = tuple(x[:c] for x in args[:4]) + args[4:]
        phases = len(np.unique(np.round(np.mod(sub[1], 3600.0), 3)))
        both = {}
        for clock in ("origin", "common"):
            t = time.perf_counter()
            both[clock] = leeway_forecasts(*sub, clock=clock, **kw)
            rows[f"{clock}_clock_windows_per_s"] = c / (time.perf_counter() - t)
        drift = np.hypot(*(fc[:, :c, -1] - args[0][None, :c]).transpose(2, 0, 1))
        gap = np.hypot(*(both["common"][:, :, -1] - both["origin"][:, :, -1]).transpose(2, 0, 1))
        rows["clock_gap_over_drift"] = float(np.median(gap) / np.median(drift))
        print(f"{c} windows ({phases} phases of the hour) before/after: origin clock "
              f"{rows['origin_clock_windows_per_s']:.0f} windows/s, common clock {rows['common_clock_windows_per_s']:.0f} "
              f"windows/s, ratio {rows['common_clock_windows_per_s'] / rows['origin_clock_windows_per_s']:.1f}x; "
              f"the forecasts {np.median(gap) / 1e3:.2f} km apart at +24 h (median; the members' random leeway), "
              f"{100 * rows['clock_gap_over_drift']:.1f} % of the median drift {np.median(drift) / 1e3:.1f} km")
    for k in ("ingest_s", "windows_s", "opendrift_s"):
        rows[k.replace("_s", "_s_per_10k_windows")] = rows[k] / n * 1e4
    print("per 10,000 windows: " + ", ".join(f"{k.split('_s')[0]} {rows[k.replace('_s', '_s_per_10k_windows')]:.1f} s"
                                               for k in ("ingest_s", "windows_s", "opendrift_s")))
    if a.json:
        Path(a.json).write_text(json.dumps({"tracks": a.tracks, "hours": a.hours, "members": a.members, **rows},
                                           indent=1) + "\n")


if __name__ == "__main__":
    main()
