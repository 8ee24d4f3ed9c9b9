"""Stage evaluate@<dataset>: every learned model beside every baseline of the dataset, scored as its
``scoring`` says: in metres (Table IV, lead-time tables, the headline, the split studies;
leeway.evaluation.run) or as separation in km with the Liu-Weisberg skill along tracks
(leeway.evaluation.tracks) -> ``reports/<dataset>/`` and ``reports/figures/<dataset>/evaluation/``."""

import argparse
from pathlib import Path

from leeway.data.datasets import DatasetPaths
from leeway.evaluation.run import evaluate
from leeway.evaluation.tracks import evaluate_tracks
from leeway.params import DEFAULT_PATH, load_params, read_params_yaml
from leeway.profiles import profile_name
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--profile", type=Path, default=Path("profiles/paper.yaml"),
                    help="the profile the reports say whether the params are in")
    args = ap.parse_args()
    p = load_params()
    d, at = p.dataset(args.dataset), DatasetPaths(args.dataset)
    if d.scoring.metric == "rmse_m":
        evaluate(p, args.dataset, at.windows, at.predictions, at.baselines, at.reports,
                 profile_name(read_params_yaml(DEFAULT_PATH), read_params_yaml(args.profile)))
        return
    sc = d.scoring
    evaluate_tracks(at.windows, at.predictions, at.baselines, at.reports, at.figures / "evaluation",
                    t_h=list(d.windows.t_h), models=list(p.train.common.models), text_ablation=d.folds.text_ablation,
                    wind_fraction=d.baselines.wind_fraction, samples=sc.bootstrap_samples, confidence=sc.confidence,
                    seed=p.seed, dataset=f"dataset {args.dataset}",
                    source=f"Dataset `{args.dataset}` (catalogue `{d.catalogue}`)", opendrift=d.baselines.opendrift,
                    validation=d.folds.validation)


if __name__ == "__main__":
    run_stage("evaluate", main)
