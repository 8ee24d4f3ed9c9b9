"""Stage evaluate: every learned model beside every baseline -> Table IV, lead-time tables, the
headline, the split studies, metrics, figures and reports/README.md (leeway.evaluation.run)."""

import argparse
from pathlib import Path

from leeway.evaluation.run import evaluate
from leeway.params import DEFAULT_PATH, load_params, read_params_yaml
from leeway.profiles import profile_name
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--predictions", type=Path, default=Path("data/predictions"))
    ap.add_argument("--reports", type=Path, default=Path("reports"))
    ap.add_argument("--profile", type=Path, default=Path("profiles/paper.yaml"),
                    help="the profile the reports say whether the params are in")
    args = ap.parse_args()
    p = load_params()
    evaluate(p, args.predictions, args.reports,
             profile_name(read_params_yaml(DEFAULT_PATH), read_params_yaml(args.profile)))


if __name__ == "__main__":
    run_stage("evaluate", main)
