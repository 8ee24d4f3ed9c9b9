"""Stage evaluate_drifters: separation (km) and Liu-Weisberg skill per lead of every forecaster on
the drifter set, track-bootstrap intervals, the headline, the text ablation
(:func:`leeway.evaluation.tracks.evaluate_tracks`) -> ``reports/drifters/``."""

import argparse
from pathlib import Path

from leeway.evaluation.tracks import evaluate_tracks
from leeway.params import load_params
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--windows", type=Path, default=Path("data/drifters/windows"))
    ap.add_argument("--predictions", type=Path, default=Path("data/drifters/predictions"))
    ap.add_argument("--reports", type=Path, default=Path("reports/drifters"))
    ap.add_argument("--figure", type=Path, default=Path("reports/figures/drifters_lead_time.png"))
    args = ap.parse_args()
    p = load_params()
    d = p.drifters
    evaluate_tracks(args.windows, args.predictions, args.reports, args.figure, t_h=list(d.t_h), models=list(d.models),
                    text_ablation=d.text_ablation, wind_fraction=d.wind_fraction, samples=d.bootstrap_samples,
                    confidence=d.confidence, seed=p.seed, dataset="the drifter set",
                    source=f"Dataset `{d.raw_dir}` (catalogue `{d.catalogue}`)")


if __name__ == "__main__":
    run_stage("evaluate_drifters", main)
