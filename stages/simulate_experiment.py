"""Stage simulate_experiment: the simulated lake experiment -> raw instrument logs + hidden truth."""

from pathlib import Path

from leeway.data.catalogue import load_catalogue
from leeway.data.lake.instruments import write_raw_logs
from leeway.data.lake.simulate import simulate, truth_dataset
from leeway.io import atomic_directory, provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.stage import run_stage, stage_paths

RAW_DIR = Path("data/raw/lake")
TRUTH = Path("data/truth/lake_truth.nc")


def main() -> None:
    a = stage_paths(raw_dir=RAW_DIR, truth=TRUTH)
    p = load_params()
    objects = load_catalogue()
    run = simulate(p.experiment, p.instruments, objects, p.seed)
    used = {"seed": p.seed, "experiment": p.experiment.model_dump(), "site": p.site.model_dump(),
            "instruments": p.instruments.model_dump()}
    with atomic_directory(a.raw_dir) as tmp:
        write_raw_logs(run, objects, p.site, p.experiment, p.instruments, p.seed, tmp)
    write_dataset(truth_dataset(run, objects), a.truth, provenance("simulate_experiment", params_hash(used)))


if __name__ == "__main__":
    run_stage("simulate_experiment", main)
