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


def _cfd_run(args) -> None:
    from tqdm import tqdm

    from leeway.cfd.case import solve_case
    from leeway.cfd.geometry import Shape
    from leeway.io import provenance, write_dataset
    from leeway.params import load_params, params_hash

    p = load_params(args.params)
    cfd = p.cfd
    updates = {k: v for k, v in (("mach", args.mach), ("t_end", args.t_end),
                                 ("t_avg_start", args.t_avg_start)) if v is not None}
    if updates:
        from leeway.params import Cfd, ParamsError
        from pydantic import ValidationError
        try:
            cfd = Cfd.model_validate({**cfd.model_dump(), **updates})
        except ValidationError as exc:
            raise ParamsError(f"command-line options: {exc.errors()[0]['msg']}") from None
    shape = Shape(args.shape, args.size, args.angle, args.aspect)
    with tqdm(total=100, desc=f"{args.shape} Re {args.re:g}", unit="%", disable=None) as bar:
        def progress(done, target):
            bar.n = round(100 * done / target, 1)
            bar.refresh()
        ds = solve_case(shape, args.re, cfd, progress=progress)
    write_dataset(ds, args.out, provenance("leeway cfd run", params_hash(cfd)))
    print(f"{args.out}: cd_mean {float(ds.cd_mean):.4f}  cl_mean {float(ds.cl_mean):+.4f}  "
          f"cl_amplitude {float(ds.cl_amplitude):.4f}  strouhal {float(ds.strouhal):.4f}  "
          f"({int(ds.n_cells)} cells, {float(ds.run_time_s):.0f} s)")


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
    pf = sub.add_parser("cfd", help="CFD: run one case of the Navier-Stokes solver")
    fsub = pf.add_subparsers(dest="action", required=True)
    fr = fsub.add_parser("run", help="flow past one shape; writes the Cd/Cl history and averages")
    from leeway.cfd.geometry import ALL_SHAPES
    fr.add_argument("--shape", required=True, choices=ALL_SHAPES)
    fr.add_argument("--re", type=float, required=True, help="Reynolds number on the characteristic length")
    fr.add_argument("--size", type=float, default=1.0, help="characteristic length (L_ref)")
    fr.add_argument("--angle", type=float, default=0.0, help="orientation to the flow, degrees")
    fr.add_argument("--aspect", type=float, default=0.5, help="minor/major extent ratio")
    fr.add_argument("--mach", type=float, help="free-stream Mach number (default: params cfd.mach)")
    fr.add_argument("--t-end", type=float, help="end time in t* (default: params cfd.t_end)")
    fr.add_argument("--t-avg-start", type=float, help="averaging window start in t*")
    fr.add_argument("--params", type=Path, default=Path("params.yaml"))
    fr.add_argument("--out", type=Path, default=Path("cfd_case.nc"))
    fr.set_defaults(fn=_cfd_run)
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
