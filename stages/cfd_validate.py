"""Stage cfd_validate: the circular cylinder at several Re against published values
(leeway.cfd.validation.run_validation)."""

import argparse
from pathlib import Path

from leeway.cfd.validation import run_validation
from leeway.params import load_params
from leeway.stage import run_stage


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("data/cfd/validation.nc"))
    ap.add_argument("--table", type=Path, default=Path("reports/cfd_validation.md"))
    ap.add_argument("--metrics", type=Path, default=Path("reports/cfd_validation.json"))
    ap.add_argument("--figure", type=Path, default=Path("reports/figures/cfd_validation.png"))
    ap.add_argument("--grid-table", type=Path, default=Path("reports/cfd_grid_study.md"))
    ap.add_argument("--grid-figure", type=Path, default=Path("reports/figures/cfd_grid_study.png"))
    ap.add_argument("--store", type=Path, default=Path("data/cfd/store_validate"))
    ap.add_argument("--cdcl-figure", type=Path, default=Path("reports/figures/cfd_cdcl.png"))
    args = ap.parse_args()
    run_validation(load_params(), args.out, args.table, args.metrics, args.figure, args.grid_table,
                   args.grid_figure, args.store, args.cdcl_figure)


if __name__ == "__main__":
    run_stage("cfd_validate", main)
