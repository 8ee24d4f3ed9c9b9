"""Stage baselines@<dataset>: every baseline of the honest-forecasts contract on the dataset's windows
(leeway.models.baseline_run.write_baselines) -> ``data/<dataset>/baselines/``."""

import argparse

from leeway.data.datasets import DatasetPaths
from leeway.models.baseline_run import write_baselines
from leeway.params import load_params
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", required=True)
    args = ap.parse_args()
    at = DatasetPaths(args.dataset)
    write_baselines(load_params(), args.dataset, at.windows, at.baselines)


if __name__ == "__main__":
    run_stage("baselines", main)
