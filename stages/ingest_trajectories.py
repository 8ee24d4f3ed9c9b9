"""Stage ingest_trajectories@<dataset>: a directory of CF trajectory files (``datasets.<dataset>.source.raw_dir``)
-> the observations contract (CF DSG contiguous ragged array) at ``data/<dataset>/observations.nc``:
tracks on the source's ``sample_interval_s`` grid, gaps splitting them, east/north about each
segment's first fix, lat/lon kept."""

import argparse
import logging
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.datasets import DatasetPaths
from leeway.data.drifters.ingest import ingest_directory
from leeway.io import provenance, write_dataset
from leeway.params import ParamsError, load_params, params_hash
from leeway.stage import run_stage

log = logging.getLogger("leeway.data.drifters")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", default="ocean")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    p = load_params()
    d = p.dataset(args.dataset)
    src = d.source
    if src.kind != "trajectories":
        raise ParamsError(f"datasets.{args.dataset}.source.kind = {src.kind}: this stage ingests trajectories")
    out = args.out or DatasetPaths(args.dataset).observations
    types = load_catalogue(d.catalogue, f"datasets.{args.dataset}.catalogue")
    need = d.windows.encoder_length + d.windows.decoder_length
    min_samples = need * max(int(round(t / src.sample_interval_s)) for t in d.windows.t_h)
    ds = ingest_directory(src.raw_dir, [t.id for t in types], src.sample_interval_s, src.snap_tolerance_s,
                          min_samples, src.max_speed_mps, src.wind_power_law_beta, src.max_gap_s, src.grid_phase,
                          src.max_dropped_fraction, dataset=args.dataset)
    used = {"source": src.model_dump(), "windows": d.windows.model_dump()}
    write_dataset(ds, out, provenance("ingest_trajectories", params_hash(used)))
    log.info("%s: %d tracks -> %d segments, %d samples (%.0f h, %d filled); |fix - grid time| median %.0f s, max %.0f s",
             out, len(set(ds.track_id.values)), ds.sizes["trajectory"], ds.sizes["obs"],
             ds.sizes["obs"] * src.sample_interval_s / 3600, int((ds.real_fix.values == 0).sum()),
             np.median(np.abs(ds.fix_offset_s.values)), np.abs(ds.fix_offset_s.values).max())


if __name__ == "__main__":
    run_stage("ingest_trajectories", main)
