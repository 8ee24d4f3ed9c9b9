"""Stage train@<dataset>-<model>: fit the drift model on every t_h x protocol x fold of the dataset;
test predictions, weights, curves and the training figure (leeway.models.drift.run.train_model)."""

import argparse

from leeway.data.datasets import DatasetPaths
from leeway.models.drift.run import train_model
from leeway.params import load_params
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--model", required=True)
    args = ap.parse_args()
    at = DatasetPaths(args.dataset)
    train_model(load_params(), args.model, at.windows, at.models, at.predictions, at.figures, args.dataset)


if __name__ == "__main__":
    run_stage("train", main)
