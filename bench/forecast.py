"""Benchmark: the leeway ensemble of `leeway forecast` against OpenDrift's Leeway on the same case.

The same category, last fix, gridded forcing (``data/examples/forcing_grid.nc``, read by
OpenDrift's own CF reader), members, time step and length; no forcing errors in ours (OpenDrift
adds none), jibing at OpenDrift's 4 %/h, and **land and domain checks on in both**: OpenDrift strands
on its GSHHG landmask each step, ours on the status raster of :mod:`leeway.forecast.land` (GSHHG
through the same roaring-landmask, and the forcing grid's edges). Prints particle-steps per second of
each (compilation excluded from ours, the best of 7 runs; OpenDrift warmed up by a first small run,
the best of 2, its per-run reader set-up included in its run call) and the ratio; the one-off raster build of ours (per forecast) is
timed apart and a second ratio includes it; and the distance between the two ensembles' mean
positions at the end relative to the distance drifted. ``--no-land`` runs both without.

    python bench/forecast.py [--members 1000 10000] [--hours 12] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from leeway.data.readers.forcing import read_forcing
from leeway.forecast import read_fixes
from leeway.forecast.trajectory_ensemble import EARTH_RADIUS_M, EnsembleSettings, leeway_ensemble
from leeway.leeway_table import category

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"
CAT = "LIFE-RAFT-NB-2"


def ours(members: int, hours: float, dt: float, land: bool) -> tuple[float, float, np.ndarray]:
    from leeway.forecast.land import landmask, reach_m, status_grid

    t, lat, lon = read_fixes(EXAMPLES / "fix.csv")
    forcing = read_forcing(EXAMPLES / "forcing_grid.nc").centred(lon[-1])
    n = int(hours * 3600 / dt)
    s = EnsembleSettings(members, dt, 0.0, 0.0, 3600.0, 0.04, 1)
    landmask()                                      # loaded once per process (as OpenDrift's)
    t_ = time.perf_counter()
    grid = status_grid(forcing, lat[-1], lon[-1], reach_m(forcing, category(CAT), s, n * dt), land=land)
    build = time.perf_counter() - t_
    leeway_ensemble(forcing, category(CAT), lat[-1], lon[-1], t[-1], n, s, grid=grid)   # compile
    best = np.inf
    for _ in range(7):                              # short runs: the best of 7 (this machine's noise is +-40 %)
        t_ = time.perf_counter()
        run = leeway_ensemble(forcing, category(CAT), lat[-1], lon[-1], t[-1], n, s, grid=grid)
        best = min(best, time.perf_counter() - t_)
    return members * n / best, build, np.stack([run.lat[-1], run.lon[-1]], 1)


def opendrift(members: int, hours: float, dt: float, land: bool = True) -> tuple[float, np.ndarray]:
    from opendrift.models.leeway import Leeway
    from opendrift.readers import reader_netCDF_CF_generic

    t, lat, lon = read_fixes(EXAMPLES / "fix.csv")
    o = Leeway(loglevel=50)
    o.add_reader(reader_netCDF_CF_generic.Reader(str(EXAMPLES / "forcing_grid.nc")))
    if land:
        o.set_config("general:coastline_action", "stranding")
    else:
        o.set_config("general:use_auto_landmask", False)
        o.set_config("environment:fallback:land_binary_mask", 0)
    start = datetime.fromtimestamp(float(t[-1]), UTC).replace(tzinfo=None)
    objtype = next(k for k, v in o.leewayprop.items() if v["OBJKEY"] == CAT)
    o.seed_elements(lon=float(lon[-1]), lat=float(lat[-1]), number=members, time=start, object_type=objtype)
    n = int(hours * 3600 / dt)
    t_ = time.perf_counter()
    o.run(duration=timedelta(hours=hours), time_step=dt, time_step_output=dt * n)
    sec = time.perf_counter() - t_
    return members * n / sec, np.stack([o.result.lat.values[:, -1], o.result.lon.values[:, -1]], 1)


def opendrift_best(members: int, hours: float, dt: float, land: bool, reps: int = 2):
    """The best of ``reps`` OpenDrift runs (a fresh simulation each: OpenDrift runs once per object)."""
    runs = [opendrift(members, hours, dt, land) for _ in range(reps)]
    return max(runs, key=lambda r: r[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--members", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--hours", type=float, default=12.0)
    ap.add_argument("--dt", type=float, default=600.0)
    ap.add_argument("--json")
    ap.add_argument("--no-land", action="store_true", help="no coastline or domain checks in either")
    a = ap.parse_args()
    land = not a.no_land
    logging.getLogger("opendrift").setLevel(logging.ERROR)
    _, lat, lon = read_fixes(EXAMPLES / "fix.csv")
    rows = []
    opendrift(10, a.dt / 3600, a.dt, land)      # OpenDrift's one-time start-up (imports, landmask, config) out of the timing
    print(f"land and domain checks: {'on' if land else 'off'}")
    print(f"{'members':>8} {'ours (particle-steps/s)':>24} {'OpenDrift':>12} {'ratio':>7} {'raster build':>13} "
          f"{'ratio with it':>14} {'mean-position gap':>18}")
    for m in a.members:
        r_ours, build, p_ours = ours(m, a.hours, a.dt, land)
        r_od, p_od = opendrift_best(m, a.hours, a.dt, land)
        steps = m * a.hours * 3600 / a.dt
        with_build = steps / (steps / r_ours + build) if land else r_ours
        mo, md = np.nanmean(p_ours, 0), np.nanmean(p_od, 0)
        k = np.cos(np.deg2rad(lat[-1]))
        gap = EARTH_RADIUS_M * np.deg2rad(np.hypot(mo[0] - md[0], k * (mo[1] - md[1])))
        drift = EARTH_RADIUS_M * np.deg2rad(np.hypot(md[0] - lat[-1], k * (md[1] - lon[-1])))
        rows.append({"members": m, "land": land, "ours_particle_steps_per_s": r_ours,
                     "opendrift_particle_steps_per_s": r_od, "ratio": r_ours / r_od, "raster_build_s": build,
                     "ratio_with_raster_build": with_build / r_od, "mean_position_gap_m": gap,
                     "opendrift_mean_drift_m": drift})
        print(f"{m:>8} {r_ours:>24.3g} {r_od:>12.3g} {r_ours / r_od:>7.0f} {build:>11.2f} s {with_build / r_od:>14.0f} "
              f"{gap:>10.0f} m of {drift:.0f} m")
    if a.json:
        Path(a.json).write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                                            "hours": a.hours, "dt_s": a.dt, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
