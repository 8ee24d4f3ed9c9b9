"""Stage simulate_ocean: the synthetic ocean drifter set, written in the documented drifter format.

One CF trajectory netCDF per track under ``--raw-dir`` (what a forecaster has: fixes and *modelled*
forcing along them) and the truth (true forcing, positions, leeway every ``ocean.dt_s``) in
``--truth`` for figures; ``--figure`` shows the tracks and the forcing model's errors.
"""

import logging

import numpy as np
import xarray as xr

from leeway.data.catalogue import load_catalogue
from leeway.data.drifters.plots import plot_ocean_set
from leeway.data.drifters.simulate import epoch_seconds, hidden_coefficients, simulate_track, track_file
from leeway.io import atomic_directory, provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import save_figure
from leeway.progress import track
from leeway.stage import run_stage, stage_paths

log = logging.getLogger("leeway.ocean")


def main() -> None:
    a = stage_paths(raw_dir="data/raw/ocean", truth="data/truth/ocean_truth.nc", figure="reports/figures/ocean_set.png")
    p = load_params()
    oc = p.ocean
    types = load_catalogue(p.dataset("ocean").catalogue, "datasets.ocean.catalogue")
    hidden = hidden_coefficients(types, oc, p.seed)
    epoch = epoch_seconds(oc.start_utc)
    phash = params_hash({"seed": p.seed, "ocean": oc.model_dump()})
    truths = []
    jobs = [(j, t, k) for j, t in enumerate(types) for k in range(oc.tracks_per_type)]
    with atomic_directory(a.raw_dir) as raw:
        for j, t, k in track(jobs, "simulate ocean tracks", "track"):
            rng = np.random.default_rng([p.seed, 41, j, k])
            truth, fixes = simulate_track(rng, t, hidden[t.id], oc, epoch)
            tid = f"{t.id}_{k:02d}"
            write_dataset(track_file(fixes, t.id, tid), raw / f"{tid}.nc", provenance("simulate_ocean", phash))
            truths.append((tid, t.id, truth, fixes))
    A = lambda u, nm: {"units": u, "long_name": nm}
    st = lambda key, j: np.stack([tr[2][key][:, j] for tr in truths])
    ds = xr.Dataset(
        {"wind_east_mps": (("track", "time"), st("wind", 0), A("m s-1", "true 10 m wind, east")),
         "wind_north_mps": (("track", "time"), st("wind", 1), A("m s-1", "true 10 m wind, north")),
         "current_east_mps": (("track", "time"), st("current", 0), A("m s-1", "true surface current, east")),
         "current_north_mps": (("track", "time"), st("current", 1), A("m s-1", "true surface current, north")),
         "leeway_east_mps": (("track", "time"), st("leeway", 0), A("m s-1", "true leeway (object - current), east")),
         "leeway_north_mps": (("track", "time"), st("leeway", 1), A("m s-1", "true leeway, north")),
         "east_m": (("track", "time"), st("pos", 0), A("m", "true position east of the release")),
         "north_m": (("track", "time"), st("pos", 1), A("m", "true position north of the release")),
         "release_lat": ("track", np.array([tr[2]["lat0"] for tr in truths]), A("degrees_north", "release latitude")),
         "release_lon": ("track", np.array([tr[2]["lon0"] for tr in truths]), A("degrees_east", "release longitude")),
         "object_type": ("track", np.array([tr[1] for tr in truths], dtype=object), A("1", "catalogue type")),
         "hidden_cd_air": ("type", np.array([hidden[t.id][0] for t in types]), A("1", "hidden true air C_D")),
         "hidden_cd_water": ("type", np.array([hidden[t.id][1] for t in types]), A("1", "hidden true water C_D")),
         "hidden_cl_abs": ("type", np.array([hidden[t.id][2] for t in types]), A("1", "hidden true |C_L|"))},
        coords={"track": ("track", [tr[0] for tr in truths], A("1", "track identifier")),
                "type": ("type", [t.id for t in types], A("1", "catalogue type")),
                "time": ("time", truths[0][2]["t"], A("seconds since 1970-01-01T00:00:00Z", "time (UTC)"))},
        attrs={"note": "the truth of the synthetic ocean set; the forecaster never reads this file"})
    write_dataset(ds, a.truth, provenance("simulate_ocean", phash))
    # the forcing model's errors at the fixes (what the README states)
    werr, cerr = [], []
    for _, _, truth, fixes in truths:
        at = [np.stack([np.interp(fixes["t"], truth["t"], truth[k][:, j]) for j in range(2)], 1) for k in ("wind", "current")]
        werr.append(fixes["wind"] - at[0])
        cerr.append(fixes["current"] - at[1])
    werr, cerr = np.concatenate(werr), np.concatenate(cerr)
    log.info("forcing model errors at the fixes: wind RMS %.2f m/s (mean %s), current RMS %.3f m/s (mean %s); "
             "%d tracks, %d fixes", np.sqrt((werr ** 2).sum(1).mean()), np.round(werr.mean(0), 2).tolist(),
             np.sqrt((cerr ** 2).sum(1).mean()), np.round(cerr.mean(0), 3).tolist(), len(truths), len(werr))
    save_figure(plot_ocean_set(ds, truths), a.figure)


if __name__ == "__main__":
    run_stage("simulate_ocean", main)
