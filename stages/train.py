"""Stage train (one per model): fit the drift model on every t_h x protocol x fold; test
predictions, weights, curves and the training figure (leeway.models.drift.run.train_model)."""

import argparse
from pathlib import Path

from leeway.models.drift.run import train_model
from leeway.params import load_params
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--windows", type=Path, default=Path("data/windows"))
    ap.add_argument("--models", type=Path, default=Path("data/models"))
    ap.add_argument("--predictions", type=Path, default=Path("data/predictions"))
    ap.add_argument("--figures", type=Path, default=Path("reports/figures"))
    ap.add_argument("--dataset", default="lake", choices=["lake", "drifters"])
    args = ap.parse_args()
    train_model(load_params(), args.model, args.windows, args.models, args.predictions, args.figures, args.dataset)


if __name__ == "__main__":
    run_stage("train", main)
