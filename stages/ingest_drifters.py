"""Stage ingest_drifters: a directory of CF trajectory files (``drifters.raw_dir``) -> the ragged
observations (CF DSG contiguous ragged array): tracks on the ``drifters.sample_interval_s`` grid,
gaps splitting them, east/north about each segment's first fix, lat/lon kept."""

import logging

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.drifters.ingest import ingest_directory
from leeway.io import provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.stage import run_stage, stage_paths

log = logging.getLogger("leeway.data.drifters")


def main() -> None:
    a = stage_paths(out="data/interim/drifter_observations.nc")
    p = load_params()
    d = p.drifters
    types = load_catalogue(d.catalogue)
    need = d.encoder_length + d.decoder_length
    min_samples = need * max(int(round(t / d.sample_interval_s)) for t in d.t_h)
    ds = ingest_directory(d.raw_dir, [t.id for t in types], d.sample_interval_s, d.snap_tolerance_s,
                          min_samples, d.max_speed_mps, d.wind_power_law_beta, d.max_gap_s, d.grid_phase,
                          d.max_dropped_fraction)
    write_dataset(ds, a.out, provenance("ingest_drifters", params_hash({"drifters": d.model_dump()})))
    n_tracks = len(set(ds.track_id.values))
    log.info("%s: %d tracks -> %d segments, %d samples (%.0f h, %d filled); |fix - grid time| median %.0f s, max %.0f s",
             a.out, n_tracks, ds.sizes["trajectory"], ds.sizes["obs"], ds.sizes["obs"] * d.sample_interval_s / 3600,
             int((ds.real_fix.values == 0).sum()),
             np.median(np.abs(ds.fix_offset_s.values)), np.abs(ds.fix_offset_s.values).max())


if __name__ == "__main__":
    run_stage("ingest_drifters", main)
