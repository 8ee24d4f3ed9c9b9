"""The ``leeway`` command line: one entry point, a subcommand per step a person runs by hand."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from leeway.stage import USER_ERRORS


def _params_show(args) -> None:
    from leeway.params import describe

    rows = describe()
    width = max(len(r[0]) for r in rows)
    for key, default, units, help_ in rows:
        print(f"{key:<{width}}  {default:<22} {units:<6} {help_}")


def _params_check(args) -> None:
    from leeway.params import load_params

    load_params(args.file)
    print(f"{args.file}: ok")


def _ingest(args) -> None:
    from leeway.io import provenance, write_dataset
    from leeway.lake.ingest import ingest
    from leeway.objects import load_objects
    from leeway.params import load_params, params_hash

    p = load_params(args.params)
    objects = load_objects(args.objects)
    obs = ingest(args.raw_dir, objects, p.site, p.instruments, p.ingest)
    write_dataset(obs, args.out, provenance("leeway ingest", params_hash(p.ingest)))
    print(f"{args.out}: {obs.sizes['time']} samples x {obs.sizes['object']} objects")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="leeway", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    pp = sub.add_parser("params", help="show or validate parameters")
    psub = pp.add_subparsers(dest="action", required=True)
    psub.add_parser("show", help="every knob with default, units and help").set_defaults(fn=_params_show)
    pc = psub.add_parser("check", help="validate a params file")
    pc.add_argument("file", nargs="?", default="params.yaml", type=Path)
    pc.set_defaults(fn=_params_check)

    pi = sub.add_parser("ingest", help="parse a directory of raw logs into observations.nc")
    pi.add_argument("raw_dir", type=Path)
    pi.add_argument("--out", type=Path, default=Path("observations.nc"))
    pi.add_argument("--params", type=Path, default=Path("params.yaml"),
                    help="params file for site, instruments and ingest settings")
    pi.add_argument("--objects", type=Path, default=Path("data/objects.yaml"))
    pi.set_defaults(fn=_ingest)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    except USER_ERRORS as exc:
        print(f"leeway {args.command}: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
