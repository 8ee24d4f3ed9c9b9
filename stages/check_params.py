"""Stage check_params, the root of the pipeline: params.yaml validated (every key known, every value
in range, the input paths there) before any other stage runs, so that a misspelt key is refused
before DVC removes the outputs of the stages it would re-run.

Its output, ``data/params.checked``, is the same bytes for every valid params file: every stage
depends on it, and a params change re-runs only the stages that read the changed keys."""

import argparse
from pathlib import Path

from leeway.io import atomic_write_text
from leeway.params import DEFAULT_PATH, check_paths, load_params
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--params", type=Path, default=DEFAULT_PATH)
    ap.add_argument("--out", type=Path, default=Path("data/params.checked"))
    args = ap.parse_args()
    check_paths(load_params(args.params), args.params)
    atomic_write_text(args.out, "params.yaml: valid (stage check_params: every key known, every value in range, "
                                "the input paths there)\n")


if __name__ == "__main__":
    run_stage("check_params", main)
