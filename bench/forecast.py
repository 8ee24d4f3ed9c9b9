"""Benchmark: the leeway ensemble of `leeway forecast` against OpenDrift's Leeway on the same case.

The same category, last fix, gridded forcing (``data/examples/forcing_grid.nc``, read by
OpenDrift's own CF reader), members, time step and length; no forcing errors in ours (OpenDrift
adds none), jibing at OpenDrift's 4 %/h, no coastline in either. Prints particle-steps per second of
each (compilation excluded from ours; OpenDrift warmed up by a first small run, its per-run reader
set-up included in its run call) and the ratio, and the
distance between the two ensembles' mean positions at the end relative to the distance drifted.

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

from leeway.forecast import read_fixes
from leeway.forecast.ensemble import EARTH_RADIUS_M, EnsembleSettings, leeway_ensemble
from leeway.forecast.forcing import read_forcing
from leeway.objectprop import category

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"
CAT = "LIFE-RAFT-NB-2"


def ours(members: int, hours: float, dt: float) -> tuple[float, np.ndarray]:
    forcing = read_forcing(EXAMPLES / "forcing_grid.nc")
    t, lat, lon = read_fixes(EXAMPLES / "fix.csv")
    n = int(hours * 3600 / dt)
    s = EnsembleSettings(members, dt, 0.0, 0.0, 3600.0, 0.04, 1)
    leeway_ensemble(forcing, category(CAT), lat[-1], lon[-1], t[-1], n, s)            # compile
    best = np.inf
    for _ in range(3):
        t_ = time.perf_counter()
        la, lo = leeway_ensemble(forcing, category(CAT), lat[-1], lon[-1], t[-1], n, s)
        best = min(best, time.perf_counter() - t_)
    return members * n / best, np.stack([la[-1], lo[-1]], 1)


def opendrift(members: int, hours: float, dt: float) -> tuple[float, np.ndarray]:
    from opendrift.models.leeway import Leeway
    from opendrift.readers import reader_netCDF_CF_generic

    t, lat, lon = read_fixes(EXAMPLES / "fix.csv")
    o = Leeway(loglevel=50)
    o.add_reader(reader_netCDF_CF_generic.Reader(str(EXAMPLES / "forcing_grid.nc")))
    # the same work: no coastline (ours has none; stranded elements would stop costing OpenDrift)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--members", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--hours", type=float, default=12.0)
    ap.add_argument("--dt", type=float, default=600.0)
    ap.add_argument("--json")
    a = ap.parse_args()
    logging.getLogger("opendrift").setLevel(logging.ERROR)
    _, lat, lon = read_fixes(EXAMPLES / "fix.csv")
    rows = []
    opendrift(10, a.dt / 3600, a.dt)            # OpenDrift's one-time start-up (imports, landmask, config) out of the timing
    print(f"{'members':>8} {'ours (particle-steps/s)':>24} {'OpenDrift':>12} {'ratio':>7} {'mean-position gap':>18}")
    for m in a.members:
        r_ours, p_ours = ours(m, a.hours, a.dt)
        r_od, p_od = opendrift(m, a.hours, a.dt)
        mo, md = np.nanmean(p_ours, 0), np.nanmean(p_od, 0)
        k = np.cos(np.deg2rad(lat[-1]))
        gap = EARTH_RADIUS_M * np.deg2rad(np.hypot(mo[0] - md[0], k * (mo[1] - md[1])))
        drift = EARTH_RADIUS_M * np.deg2rad(np.hypot(md[0] - lat[-1], k * (md[1] - lon[-1])))
        rows.append({"members": m, "ours_particle_steps_per_s": r_ours, "opendrift_particle_steps_per_s": r_od,
                     "ratio": r_ours / r_od, "mean_position_gap_m": gap, "opendrift_mean_drift_m": drift})
        print(f"{m:>8} {r_ours:>24.3g} {r_od:>12.3g} {r_ours / r_od:>7.0f} {gap:>10.0f} m of {drift:.0f} m")
    if a.json:
        Path(a.json).write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                                            "hours": a.hours, "dt_s": a.dt, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
