"""Stage ingest@<dataset>: the dataset's raw files (``datasets.<dataset>.source.raw_dir``) -> the
observations contract (CF DSG trajectories) at ``data/<dataset>/observations.nc``, by the source's
kind: a lake experiment's instrument logs (wind monitor volts, flow probe, GPS; Eq. (1); knobs
``ingest``, ``site``, ``instruments``) or a directory of CF trajectory files put on the source's
``sample_interval_s`` grid (gaps splitting tracks, east/north about each segment's first fix)."""

import argparse
from pathlib import Path

from leeway.data.catalogue import load_catalogue
from leeway.data.datasets import DatasetPaths
from leeway.io import provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import plot_observations, save_figure
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--out", type=Path, help="default: data/<dataset>/observations.nc")
    args = ap.parse_args()
    p, at = load_params(), DatasetPaths(args.dataset)
    out = args.out or at.observations
    d = p.dataset(args.dataset)
    src, key = d.source, f"datasets.{args.dataset}"
    objects = load_catalogue(d.catalogue, f"{key}.catalogue")
    if src.kind == "lake":
        from leeway.data.lake.ingest import ingest
        obs = ingest(src.raw_dir, objects, p.site, p.instruments, p.ingest, key=f"{key}.source.raw_dir")
        # the logs' folder beside the processing knobs, as when it was ingest.raw_dir: the same hash
        used = {"ingest": {**p.ingest.model_dump(), "raw_dir": src.raw_dir}, "site": p.site.model_dump(),
                "instruments": p.instruments.model_dump()}
    else:
        from leeway.data.drifters.ingest import ingest_source
        obs = ingest_source(src, [o.id for o in objects], d.windows, args.dataset)
        used = {"source": src.model_dump(), "windows": d.windows.model_dump()}
    write_dataset(obs, out, provenance(f"ingest@{args.dataset}", params_hash(used)))
    save_figure(plot_observations(obs), at.figures / "observations.png")


if __name__ == "__main__":
    run_stage("ingest", main)
