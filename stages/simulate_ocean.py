"""Stage simulate_ocean: the synthetic ocean drifter set, written in the documented drifter format.

One CF trajectory netCDF per track under ``--raw-dir`` (what a forecaster has: fixes and *modelled*
forcing along them) and the truth (true forcing, positions, leeway every ``ocean.dt_s``) in
``--truth`` for figures; ``--figure`` shows the tracks and the forcing model's errors.
"""


from leeway.data.catalogue import load_catalogue
from leeway.data.drifters.plots import plot_ocean_set
from leeway.data.drifters.simulate import (
    epoch_seconds,
    hidden_coefficients,
    log_forcing_errors,
    simulate_track,
    track_file,
    track_streams,
    truth_dataset,
)
from leeway.io import atomic_directory, provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import save_figure
from leeway.progress import track
from leeway.stage import run_stage, stage_paths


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
            rng, water = track_streams(p.seed, j, k, oc.released_together)
            truth, fixes = simulate_track(rng, t, hidden[t.id], oc, epoch, water)
            tid = f"{t.id}_{k:02d}"
            write_dataset(track_file(fixes, t.id, tid), raw / f"{tid}.nc", provenance("simulate_ocean", phash))
            truths.append((tid, t.id, truth, fixes))
    ds = truth_dataset(truths, types, hidden)
    write_dataset(ds, a.truth, provenance("simulate_ocean", phash))
    log_forcing_errors(truths)
    save_figure(plot_ocean_set(ds, truths), a.figure)


if __name__ == "__main__":
    run_stage("simulate_ocean", main)
