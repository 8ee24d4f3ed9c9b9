"""Stage ingest: the lake's raw instrument logs (ingest.raw_dir) -> the observations contract (one CF
trajectory per object) at ``data/lake/observations.nc``."""

from pathlib import Path

from leeway.data.catalogue import load_catalogue
from leeway.data.datasets import DatasetPaths
from leeway.data.lake.ingest import ingest
from leeway.io import provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import plot_observations, save_figure
from leeway.stage import run_stage, stage_paths

FIGURE = Path("reports/figures/observations.png")


def main() -> None:
    a = stage_paths(out=DatasetPaths("lake").observations, figure=FIGURE)
    p = load_params()
    d = p.dataset("lake")
    objects = load_catalogue(d.catalogue, "datasets.lake.catalogue")
    obs = ingest(p.ingest.raw_dir, objects, p.site, p.instruments, p.ingest)
    used = {"ingest": p.ingest.model_dump(), "site": p.site.model_dump(),
            "instruments": p.instruments.model_dump()}
    write_dataset(obs, a.out, provenance("ingest", params_hash(used)))
    save_figure(plot_observations(obs), a.figure)


if __name__ == "__main__":
    run_stage("ingest", main)
