"""The ``leeway`` command line: one entry point, a subcommand per step a person runs by hand."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from leeway.errors import USER_ERRORS, UsageError
from leeway.stage import stage_times_table


def _params_show(args) -> None:
    from leeway.params import describe

    rows = describe()
    width = max(len(r[0]) for r in rows)
    for key, default, units, help_ in rows:
        print(f"{key:<{width}}  {default:<22} {units:<6} {help_}")


def _params_check(args) -> None:
    from leeway.params import check_paths, load_params

    p = load_params(args.file)
    check_paths(p, args.file)
    print(f"{args.file}: ok")


def _ingest(args) -> None:
    from leeway.data.catalogue import load_catalogue
    from leeway.data.lake.ingest import ingest
    from leeway.io import provenance, write_dataset
    from leeway.params import load_params, params_hash

    p = load_params(args.params)
    objects = load_catalogue(args.objects)
    obs = ingest(args.raw_dir, objects, p.site, p.instruments, p.ingest, key="the RAW_DIR argument")
    write_dataset(obs, args.out, provenance("leeway ingest", params_hash(p.ingest)))
    print(f"{args.out}: {obs.sizes['time']} samples x {obs.sizes['object']} objects")


def _check_cfd_args(args) -> None:
    """Refuse impossible options before meshing and solving (minutes of work)."""
    import math

    checks = [("--re", args.re, lambda v: v > 0, "a positive Reynolds number"),
              ("--size", args.size, lambda v: v > 0, "a positive characteristic length"),
              ("--aspect", args.aspect, lambda v: 0 < v <= 1, "a minor/major ratio in (0, 1]"),
              ("--angle", args.angle, lambda v: True, "an angle in degrees")]
    for opt, v, ok, what in checks:
        if not (math.isfinite(v) and ok(v)):
            raise UsageError(f"{opt} = {v:g}: expected {what}")
    out = Path(args.out)
    if out.is_dir():
        raise UsageError(f"--out {out}: is a directory; expected a .nc file path")
    if out.exists() and not args.force:
        raise UsageError(f"--out {out}: exists; pass --force to overwrite it")
    if not out.parent.is_dir():
        raise UsageError(f"--out {out}: folder {out.parent} does not exist")


def _cfd_run(args) -> None:
    import jax

    from leeway.cfd.case import solve_case
    from leeway.cfd.geometry import Shape
    from leeway.io import provenance, write_dataset
    from leeway.params import load_params, params_hash
    from leeway.progress import Progress

    p = load_params(args.params)
    cfd = p.cfd
    _check_cfd_args(args)
    options = {"mach": "--mach", "t_end": "--t-end", "t_avg_start": "--t-avg-start", "scheme": "--scheme",
               "dt": "--dt"}
    updates = {k: getattr(args, k) for k in options if getattr(args, k) is not None}
    if updates:
        from pydantic import ValidationError

        from leeway.params import Cfd
        try:
            cfd = Cfd.model_validate({**cfd.model_dump(), **updates})
        except ValidationError as exc:
            e = exc.errors()[0]
            key = str(e["loc"][0]) if e["loc"] else ""
            opt = options.get(key, "/".join(options[k] for k in updates))
            raise UsageError(f"{opt} = {updates.get(key, '')}: expected "
                             f"{e['msg'].removeprefix('Value error, ')}") from None
    shape = Shape(args.shape, args.size, args.angle, args.aspect)
    with jax.enable_x64(cfd.float64), Progress(100, f"{args.shape} Re {args.re:g}", "%") as bar:
        def progress(done, target):
            bar.set_n(round(100 * done / target, 1))
        ds = solve_case(shape, args.re, cfd, progress=progress)
    write_dataset(ds, args.out, provenance("leeway cfd run", params_hash(cfd), revision=True))
    print(f"{args.out}: cd_mean {float(ds.cd_mean):.4f}  cl_mean {float(ds.cl_mean):+.4f}  "
          f"cl_amplitude {float(ds.cl_amplitude):.4f}  strouhal {float(ds.strouhal):.4f}  "
          f"({int(ds.n_cells)} cells, {float(ds.run_time_s):.0f} s)")


def _coef_predict(args) -> None:
    from leeway.models.coefficients.predict import predict_silhouette
    from leeway.params import load_params

    cd, cl = predict_silhouette(args.shape, load_params(args.params), args.model, args.weights, args.size, args.angle)
    print(json.dumps({"source": str(args.shape), "model": args.model, "cd": cd, "cl": cl}))


def _forecast_request(args):
    """The flags as a :class:`leeway.forecast.ForecastRequest` (each flag is one field of it)."""
    from leeway.forecast import ForecastRequest, NewObject

    new = any(x is not None for x in (args.silhouette, args.description, args.air_area, args.water_area))
    obj = NewObject(args.silhouette, args.description, args.air_area, args.water_area, args.object_name,
                    args.cnn_weights) if new else None
    return ForecastRequest(fixes=args.fix, forcing=args.forcing, object_id=args.object, category=args.category,
                           new_object=obj, model=args.model, hours=args.hours, step_minutes=args.step_minutes,
                           output_minutes=args.output_minutes, members=args.members, seed=args.seed,
                           wind_error_mps=args.wind_error, current_error_mps=args.current_error,
                           error_hours=args.error_hours, jibe_per_hour=args.jibe_per_hour, land=not args.no_land,
                           learned_th=args.learned_th, recent_error_hours=args.recent_error_hours,
                           wind_fallback_mps=tuple(args.wind_fallback), current_fallback_mps=tuple(args.current_fallback),
                           params=args.params,
                           objects=args.objects, calibration=args.calibration)


def _forecast(args) -> None:
    """Flags -> request -> ``run`` -> outputs and the summary; a refusal names the flags."""
    from leeway.forecast import RequestError, run
    from leeway.forecast.output import check_targets, write_all
    from leeway.forecast.request import CLI_FLAGS
    from leeway.leeway_table import load_categories

    if args.list_categories:
        for key, c in load_categories().items():
            print(f"{key:24s} {c.description}")
        return
    try:
        req = _forecast_request(args).validate()
        check_targets(args.out_dir, args.name, args.force)          # before the minutes of work
        res = run(req)
        paths = write_all(res, args.out_dir, args.name)
    except RequestError as exc:
        raise UsageError(exc.render(CLI_FLAGS)) from None
    if res.info and not req.learned:
        print("law: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in res.info.items()))
    print(res.headline())
    print(res.summary(paths))


def _predictions_lonlat(args) -> None:
    from leeway.io.lonlat import write_predictions_lonlat

    if args.out.exists() and not args.force:
        raise UsageError(f"{args.out} exists; pass --force to overwrite it")
    print(f"wrote {write_predictions_lonlat(args.predictions, args.observations, args.out)}")


def _profile(args) -> None:
    import yaml

    from leeway.io import atomic_write_text
    from leeway.params import read_params_yaml
    from leeway.profiles import apply_profile, flatten, set_args

    profile = read_params_yaml(args.profile)
    if args.action == "set-args":
        print(set_args(profile))
        return
    merged = apply_profile(read_params_yaml(args.params), profile, args.profile)
    atomic_write_text(args.params, yaml.safe_dump(merged, sort_keys=False))
    print(f"{args.params}: applied {args.profile} ({len(list(flatten(profile)))} values)")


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
    fr.add_argument("--scheme", choices=("implicit", "explicit"),
                    help="time integration (default: params cfd.scheme): implicit BDF2/Newton or explicit SSP-RK3")
    fr.add_argument("--dt", type=float, help="implicit time step in t* (default: params cfd.dt)")
    fr.add_argument("--params", type=Path, default=Path("params.yaml"))
    fr.add_argument("--out", type=Path, default=Path("cfd_case.nc"))
    fr.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    fr.set_defaults(fn=_cfd_run)

    pc2 = sub.add_parser("coefficients", help="the coefficient CNN")
    csub = pc2.add_subparsers(dest="action", required=True)
    cp = csub.add_parser("predict", help="C_D, C_L of a silhouette: a 128x128 grayscale image "
                                         "(body white) or a YAML/JSON polygon [[x, y], ...] in metres")
    cp.add_argument("shape")
    cp.add_argument("--model", default="lightweight_cnn")
    cp.add_argument("--weights", help="weights .npz (default data/coefficients/<model>.npz)")
    cp.add_argument("--size", type=float, default=1.0, help="polygon: characteristic length to draw it at (L_ref)")
    cp.add_argument("--angle", type=float, default=0.0, help="polygon: orientation to the flow, degrees")
    cp.add_argument("--params", type=Path, default=Path("params.yaml"))
    cp.set_defaults(fn=_coef_predict)

    pp2 = sub.add_parser("profile", help="apply a profile (e.g. profiles/paper.yaml) to params.yaml")
    ppsub = pp2.add_subparsers(dest="action", required=True)
    for name, help_ in (("apply", "merge the profile into params.yaml (validated)"),
                        ("set-args", "print `dvc exp run` -S arguments for the profile")):
        q = ppsub.add_parser(name, help=help_)
        q.add_argument("profile", type=Path)
        q.add_argument("--params", type=Path, default=Path("params.yaml"))
        q.set_defaults(fn=_profile)

    pfc = sub.add_parser("forecast", help="drift forecast: trajectory ensemble and search areas from a last fix "
                                          "and a wind/current forecast (CF netCDF, GeoJSON, KML, GPX, PNG chart)")
    pfc.add_argument("--object", help="catalogue object id (data/objects.yaml); its kind picks the category")
    pfc.add_argument("--category", help="a leeway category instead (e.g. LIFE-RAFT-NB-2; --list-categories)")
    pfc.add_argument("--model", default="table",
                     help="table: the category's published coefficients; leeway-fit: the law fitted on the lake "
                          "hold-out without this object (stage calibrate); opendrift: OpenDrift's Leeway itself; "
                          "recent-error: the table law plus the decaying persistence of its recent error (a track of "
                          "an hour or more in --fix); "
                          "or a learned model of the pipeline (rnn, tcn, sts_lstm, mm_attention_sts_lstm, "
                          "mm_sts_transformer, or ensemble, their mean: leads of t_h up to its decoder's end, a recent "
                          "track in --fix)")
    pfc.add_argument("--learned-th", type=int, help="a learned model's time horizon t_h (s; default the longest)")
    pfc.add_argument("--recent-error-hours", type=float,
                     help="--model recent-error: the persistence time T of the track's recent error (h; default the "
                          "pipeline's fit on the ocean set, else 6)")
    pfc.add_argument("--silhouette", help="new object: plan-view silhouette, 128x128 grayscale PNG or polygon YAML/JSON")
    pfc.add_argument("--description", help="new object: its description (picks the nearest leeway category)")
    pfc.add_argument("--air-area", type=float, help="new object: area exposed to the wind (m2)")
    pfc.add_argument("--water-area", type=float, help="new object: submerged area (m2)")
    pfc.add_argument("--object-name", default="new_object", help="new object: its name in the outputs")
    pfc.add_argument("--cnn-weights", help="new object: CNN weights (default data/coefficients/lightweight_cnn.npz)")
    pfc.add_argument("--calibration", default="data/calibration/leeway_fit.nc",
                     help="--model leeway-fit: the fitted laws (stage calibrate)")
    pfc.add_argument("--fix", help="last known position(s): CSV time,lat,lon or a CF trajectory netCDF")
    pfc.add_argument("--forcing", nargs="+", metavar="FILE",
                     help="wind and current forecast files as downloaded (ERA5, CMEMS, GFS, HYCOM, MET Norway or any CF "
                          "netCDF; GRIB2 such as ECMWF open data or GFS pgrb2; or a CSV time series): wind and current may be "
                          "in different files and grids")
    pfc.add_argument("--wind-fallback", type=float, nargs=2, default=(0.0, 0.0), metavar=("EAST", "NORTH"),
                     help="the wind (m/s) when no --forcing file has one: a stated constant (default 0 0)")
    pfc.add_argument("--current-fallback", type=float, nargs=2, default=(0.0, 0.0), metavar=("EAST", "NORTH"),
                     help="the current (m/s) when no --forcing file has one: a stated constant (default 0 0)")
    pfc.add_argument("--hours", type=float, default=6.0, help="forecast length after the last fix (h)")
    pfc.add_argument("--step-minutes", type=float, default=10.0, help="integration step (min)")
    pfc.add_argument("--output-minutes", type=float, default=60.0, help="output interval (min)")
    pfc.add_argument("--members", type=int, default=500)
    pfc.add_argument("--seed", type=int, default=0)
    pfc.add_argument("--wind-error", type=float, default=1.0, help="wind forecast error, std per component (m/s)")
    pfc.add_argument("--current-error", type=float, default=0.05, help="current forecast error, std (m/s)")
    pfc.add_argument("--error-hours", type=float, default=3.0, help="decorrelation time of the forcing errors (h)")
    pfc.add_argument("--jibe-per-hour", type=float, default=0.04, help="probability per hour of changing side")
    pfc.add_argument("--out-dir", default="forecast", help="folder of the outputs")
    pfc.add_argument("--name", default="forecast", help="file stem of the outputs")
    pfc.add_argument("--force", action="store_true", help="overwrite existing outputs")
    pfc.add_argument("--no-land", action="store_true", help="open sea: no coastline (members never strand)")
    pfc.add_argument("--list-categories", action="store_true", help="print the leeway categories and exit")
    pfc.add_argument("--params", type=Path, default=Path("params.yaml"))
    pfc.add_argument("--objects", type=Path, default=Path("data/objects.yaml"))
    pfc.set_defaults(fn=_forecast)

    pl = sub.add_parser("predictions", help="pipeline predictions for use elsewhere")
    plsub = pl.add_subparsers(dest="action", required=True)
    pll = plsub.add_parser("lonlat", help="a predictions file's positions as latitude/longitude with CF times")
    pll.add_argument("predictions", type=Path, help="data/<dataset>/predictions/<model>/<protocol>_th<t_h>.nc")
    pll.add_argument("--observations", type=Path, default=Path("data/lake/observations.nc"),
                     help="the dataset's observations (the frame of each trajectory)")
    pll.add_argument("--out", type=Path, required=True)
    pll.add_argument("--force", action="store_true")
    pll.set_defaults(fn=_predictions_lonlat)

    pt = sub.add_parser("times", help="the latest wall time of every pipeline stage on this machine")
    pt.add_argument("--log", default="logs/stage_times.json")
    pt.set_defaults(fn=lambda a: print(stage_times_table(a.log)))
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    except USER_ERRORS as exc:
        print(f"leeway {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"leeway {args.command}: interrupted; outputs are written all or none, so none of this run's were kept",
              file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
