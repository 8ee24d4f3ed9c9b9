"""A corpus of bad inputs, one row each: every one ends in a non-zero exit with one clear message
naming the file and line, the key or the option; no traceback, nothing written, inputs untouched.

Each row is ``(id, command, setup, expected)``: ``setup(tmp)`` prepares the bad input in a fresh
folder and returns the ``leeway`` arguments; the output each command would write is under
``tmp/out`` and must not appear. The last test runs a few rows through the real console script.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

from leeway.cli import main
from leeway.data.readers.lake_logs import nmea_checksum

PARAMS = REPO / "params.yaml"
OUT = "out"


# ------------------------------------------------------------------ helpers to spoil inputs

def _raw(tmp: Path) -> Path:
    return Path(shutil.copytree(LAKE_RAW, tmp / "raw"))


def _edit(path: Path, lineno: int, fn) -> None:
    lines = path.read_text().splitlines(keepends=True)
    lines[lineno - 1] = fn(lines[lineno - 1])
    path.write_text("".join(lines))


def _resign(sentence: str) -> str:
    """An NMEA sentence with its checksum recomputed (the fault passes the checksum test)."""
    body = sentence.strip()[1:].rpartition("*")[0]
    return f"${body}*{nmea_checksum(body)}\r\n"


def _rmc_line(path: Path, k: int) -> int:
    """The line number of the k-th RMC sentence of a track."""
    rmc = [i for i, ln in enumerate(path.read_text().splitlines(), 1) if "RMC," in ln]
    return rmc[k]


def _gps(tmp: Path) -> Path:
    return sorted(tmp.glob("raw/gps_*.nmea"))[0]


def ingest_args(tmp: Path) -> list[str]:
    return ["ingest", str(tmp / "raw"), "--params", str(PARAMS), "--objects", str(REPO / "data" / "objects.yaml"),
            "--out", str(tmp / OUT / "observations.nc")]


def ingest_case(spoil):
    def setup(tmp):
        _raw(tmp)
        where = spoil(tmp)
        return ingest_args(tmp), where
    return setup


def flip_hemisphere(tmp):
    gps = _gps(tmp)
    n = _rmc_line(gps, 30)
    _edit(gps, n, lambda ln: _resign(ln.replace(",W,", ",E,", 1)))
    return f"{gps.name}:{n}"


def one_degree_north(tmp):
    gps = _gps(tmp)
    n = _rmc_line(gps, 40)
    _edit(gps, n, lambda ln: _resign(ln.replace(",33", ",34", 1)))
    return f"{gps.name}:{n}"


def jump_100_m(tmp):
    gps = _gps(tmp)
    n = _rmc_line(gps, 50)

    def move(ln):
        f = ln.split(",")
        f[3] = f"{float(f[3]) + 0.06:.6f}"        # 0.06 arc-minutes of latitude: ~111 m in 1 s
        return _resign(",".join(f))
    _edit(gps, n, move)
    return f"{gps.name}:{n}"


def offset_before_z(tmp):
    _edit(tmp / "raw" / "wind.csv", 5, lambda ln: ln.replace(".000Z", ".000-05:00Z", 1))
    return "wind.csv:5"


def track_stops_early(tmp):
    gps = _gps(tmp)
    lines = gps.read_text().splitlines(keepends=True)
    gps.write_text("".join(lines[:_rmc_line(gps, 120)]))
    return gps.name


def wind_storm(tmp):
    _edit(tmp / "raw" / "wind.csv", 9, lambda ln: ln.split(",")[0] + ",2.5000," + ln.split(",")[2])
    return "wind.csv:9"


def current_torrent(tmp):
    _edit(tmp / "raw" / "flow_probe.csv", 3, lambda ln: ln.split(",")[0] + ",15.0," + ln.split(",")[2])
    return "flow_probe.csv:3"


def nul_line(tmp):
    _edit(tmp / "raw" / "wind.csv", 6, lambda ln: "\0" * 4096 + "\n")
    return "wind.csv:6"


def malformed(tmp):
    _edit(tmp / "raw" / "wind.csv", 7, lambda ln: ln.replace(",", ";", 1))
    return "wind.csv:7"


def nan_value(tmp):
    _edit(tmp / "raw" / "flow_probe.csv", 3, lambda ln: ln.split(",")[0] + ",nan," + ln.split(",")[2])
    return "flow_probe.csv:3"


def bad_checksum(tmp):
    gps = _gps(tmp)
    _edit(gps, 5, lambda ln: ln.replace(",A,", ",A,1", 1))
    return f"{gps.name}:5"


def missing_track(tmp):
    gps = _gps(tmp)
    gps.unlink()
    return gps.name


def empty_probe(tmp):
    (tmp / "raw" / "flow_probe.csv").write_text("")
    return "flow_probe.csv"


def bad_header(tmp):
    _edit(tmp / "raw" / "wind.csv", 1, lambda ln: "time,speed,dir\n")
    return "wind.csv:1"


# ------------------------------------------------------------------ cfd run

def cfd_case(*extra, prepare=None):
    def setup(tmp):
        out = tmp / OUT / "case.nc"
        (tmp / OUT).mkdir(exist_ok=True)
        if prepare:
            prepare(out)
        args = ["cfd", "run", "--shape", "circle", "--re", "100", "--params", str(PARAMS), "--out", str(out)]
        for k in range(0, len(extra), 2):   # later options replace the defaults above
            if extra[k] in args:
                args[args.index(extra[k]) + 1] = extra[k + 1]
            else:
                args += [extra[k], extra[k + 1]]
        return args, None
    return setup


# ------------------------------------------------------------------ coefficients predict

def coef_case(make):
    def setup(tmp):
        src = make(tmp)
        return ["coefficients", "predict", str(src), "--params", str(PARAMS),
                "--weights", str(tmp / OUT / "absent.npz")], src.name
    return setup


def _png(tmp, array, name="shape.png"):
    from PIL import Image
    Image.fromarray(np.asarray(array, np.uint8)).save(tmp / name)
    return tmp / name


def _body(tmp):
    from leeway.cfd.geometry import Shape, outline, rasterise
    return rasterise(outline(Shape("ellipse", 1.0, 0.0, 0.5)), 128, 2.5)


def truncated_png(tmp):
    p = _png(tmp, _body(tmp))
    p.write_bytes(p.read_bytes()[:200])
    return p


def inverted_png(tmp):
    return _png(tmp, 255 - _body(tmp))


def white_png(tmp):
    return _png(tmp, np.full((128, 128), 255))


def yaml_syntax(tmp):
    (tmp / "boat.yaml").write_text("silhouette_m: [[-1, -0.3], [1, 0]\n  - oops: [\n")
    return tmp / "boat.yaml"


def bowtie(tmp):
    (tmp / "boat.yaml").write_text("silhouette_m: [[0, 0], [1, 1], [1, 0], [0, 1]]\n")
    return tmp / "boat.yaml"


# ------------------------------------------------------------------ params check / profile apply

def params_case(edit):
    def setup(tmp):
        f = tmp / "params.yaml"
        f.write_text(edit(PARAMS.read_text()))
        return ["params", "check", str(f)], "params.yaml"
    return setup


def drop_section(text: str) -> str:
    head, rest = text.split("\nopendrift:", 1)
    tail = rest.split("\n", 1)[1]
    while tail and tail[0] in " #":          # the section's own lines
        tail = tail.split("\n", 1)[1] if "\n" in tail else ""
    return head + "\n" + tail


def bad_profile(tmp):
    shutil.copy(PARAMS, tmp / "params.yaml")
    (tmp / "prof.yaml").write_text("windows:\n  encoder_length: [12\n")
    return ["profile", "apply", str(tmp / "prof.yaml"), "--params", str(tmp / "params.yaml")], "prof.yaml:"


# ------------------------------------------------------------------ the forecast tool (issue 27)

EX = REPO / "data" / "examples"
FORECAST = ["forecast", "--category", "LIFE-RAFT-NB-2", "--hours", "2", "--members", "8"]


def forecast_case(fix=None, forcing=None, extra=(), out=None):
    """``fix(tmp)`` / ``forcing(tmp)`` write a bad input and return its path (default: the examples)."""
    def setup(tmp):
        f = fix(tmp) if fix else EX / "fix.csv"
        g = forcing(tmp) if forcing else EX / "forcing_grid.nc"
        o = out(tmp) if out else tmp / OUT / "fc"
        return [*FORECAST, "--fix", str(f), "--forcing", str(g), "--out-dir", str(o), *extra], Path(f).name \
            if fix else (Path(g).name if forcing else "")
    return setup


def _fix_text(text, name="fix.csv", mode="w"):
    def make(tmp):
        path = tmp / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
        return path
    return make


def _fix_nc(lat, lon, times):
    def make(tmp):
        import xarray as xr

        path = tmp / "fix.nc"
        xr.Dataset({"lat": ("obs", np.asarray(lat, float), {"standard_name": "latitude", "units": "degrees_north"}),
                    "lon": ("obs", np.asarray(lon, float), {"standard_name": "longitude", "units": "degrees_east"})},
                   coords={"time": ("obs", np.asarray(times, float), {"units": "seconds since 2024-06-15 12:00:00"})},
                   attrs={"featureType": "trajectory"}).to_netcdf(path)
        return path
    return make


def _point_forcing(wind=(5.0, 0.0), cur=(0.1, 0.0)):
    def make(tmp):
        path = tmp / "point.csv"
        rows = ["time,wind_east_mps,wind_north_mps,current_east_mps,current_north_mps"]
        rows += [f"2024-06-15T{h:02d}:00:00Z,{wind[0]},{wind[1]},{cur[0]},{cur[1]}" for h in range(10, 20)]
        path.write_text("\n".join(rows) + "\n")
        return path
    return make


def _fix_nc_two_trajectories(tmp):
    import xarray as xr

    path = tmp / "two.nc"
    xr.Dataset({"lat": (("trajectory", "obs"), [[59.9, 59.91], [59.95, 59.96]], {"standard_name": "latitude"}),
                "lon": (("trajectory", "obs"), [[4.3, 4.3], [4.3, 4.3]], {"standard_name": "longitude"}),
                "trajectory": ("trajectory", np.array(["a", "b"], object), {"cf_role": "trajectory_id"})},
               coords={"time": ("obs", [0.0, 600.0], {"units": "seconds since 2024-06-15 12:00:00"})},
               attrs={"featureType": "trajectory"}).to_netcdf(path)
    return path


def _sst_only(tmp):
    import xarray as xr

    with xr.open_dataset(EX / "forcing_grid.nc") as ds:
        sst = ds[["uo"]].rename(uo="thetao").load()
    sst["thetao"].attrs = {"standard_name": "sea_water_potential_temperature", "units": "degC"}
    sst.to_netcdf(tmp / "sst_only.nc")
    return tmp / "sst_only.nc"


def _roms_without_angle(tmp):
    from test_forecast_products import roms
    return roms(tmp / "roms.nc", 59.95, 4.3, drop=("angle",))


def _lambert_mapping_elsewhere(tmp):
    """A MET Norway Lambert file whose grid_mapping was copied from another grid (false easting 400 km)."""
    import xarray as xr
    from test_forecast_products import metno

    path = metno(tmp / "lambert_src.nc", 59.95, 4.3)
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    ds["projection_lambert"].attrs["false_easting"] = 400e3
    ds.to_netcdf(tmp / "lambert.nc")
    return tmp / "lambert.nc"


def _grib(kind):
    def write(tmp):
        from test_forecast_grib import bad_grib
        return bad_grib(kind, tmp / "wind.grib2")
    return write


def _one_cell_far(tmp):
    import xarray as xr

    with xr.open_dataset(EX / "forcing_grid.nc") as ds:
        one = ds.isel(lat=[0], lon=[0]).load()
    one = one.assign_coords(lat=[10.0], lon=[-40.0])
    one.to_netcdf(tmp / "one_cell.nc")
    return tmp / "one_cell.nc"


def _under_a_file(tmp):
    (tmp / "afile").write_text("x")
    return tmp / "afile" / "fc"


def coef_opt_case(*extra, garbage_weights=False):
    """`coefficients predict` of a good polygon with a bad option or weights file."""
    def setup(tmp):
        box = tmp / "box.yaml"
        box.write_text("silhouette_m: [[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]\n")
        w = tmp / "garbage.npz"
        w.write_bytes(b"not a numpy archive" * 10)
        args = ["coefficients", "predict", str(box), "--params", str(PARAMS), *extra]
        return (args + ["--weights", str(w)] if garbage_weights else args), ("garbage.npz" if garbage_weights else "")
    return setup


CASES = [
    # ingest: plausibility (issue 13, item 1)
    ("gps-west-flipped-to-east", ingest_case(flip_hemisphere), ["from the site origin"]),
    ("gps-one-degree-north", ingest_case(one_degree_north), ["from the site origin"]),
    ("gps-jump-111-m-in-1-s", ingest_case(jump_100_m), ["max_object_speed_mps"]),
    ("utc-offset-before-z", ingest_case(offset_before_z), ["UTC offset"]),
    ("track-stops-early", ingest_case(track_stops_early), ["before the latest record", "on_short_record"]),
    ("wind-implausible", ingest_case(wind_storm), ["max_wind_mps"]),
    ("current-implausible", ingest_case(current_torrent), ["max_current_mps"]),
    # ingest: format (already caught before; kept as rows)
    ("nul-line-4-kib", ingest_case(nul_line), ["malformed line"]),
    ("malformed-csv-line", ingest_case(malformed), ["malformed line"]),
    ("nan-value", ingest_case(nan_value), ["not finite"]),
    ("nmea-checksum", ingest_case(bad_checksum), ["checksum mismatch"]),
    ("missing-track", ingest_case(missing_track), ["GPS track not found"]),
    ("empty-log", ingest_case(empty_probe), ["empty file"]),
    ("bad-header", ingest_case(bad_header), ["expected 'timestamp_utc,speed_v,direction_v'"]),
    # cfd run validates before solving (item 2)
    ("cfd-re-zero", cfd_case("--re", "0"), ["--re = 0"]),
    ("cfd-re-negative", cfd_case("--re", "-10"), ["--re = -10"]),
    ("cfd-re-nan", cfd_case("--re", "nan"), ["--re = nan"]),
    ("cfd-aspect-zero", cfd_case("--shape", "ellipse", "--aspect", "0"), ["--aspect = 0"]),
    ("cfd-size-negative", cfd_case("--size", "-1"), ["--size = -1"]),
    ("cfd-out-is-a-directory", cfd_case(prepare=lambda out: out.mkdir()), ["is a directory"]),
    ("cfd-out-exists", cfd_case(prepare=lambda out: out.write_text("keep")), ["--force"]),
    ("cfd-t-end-too-short", cfd_case("--t-end", "0.5"), ["--t-end = 0.5"]),
    ("cfd-dt-zero", cfd_case("--dt", "0"), ["--dt = 0.0: expected", "greater than 0"]),
    # coefficients predict (item 3)
    ("png-truncated", coef_case(truncated_png), ["not a readable image"]),
    ("png-inverted", coef_case(inverted_png), ["black body on white"]),
    ("png-all-white", coef_case(white_png), ["all body"]),
    ("polygon-yaml-syntax", coef_case(yaml_syntax), ["not valid YAML"]),
    ("polygon-self-intersecting", coef_case(bowtie), ["not a simple polygon"]),
    # params check agrees with the pipeline (item 4)
    ("params-t_h-floats", params_case(lambda t: t.replace("  t_h: [1, 3, 5, 10]", "  t_h: [1.0, 3.0]")),
     ["windows.t_h.0"]),
    ("params-t_h-too-long", params_case(lambda t: t.replace("  t_h: [1, 3, 5, 10]", "  t_h: [1, 10, 100000]")),
     ["windows.t_h = 100000 s"]),
    ("params-encoder-too-long", params_case(lambda t: t.replace("  encoder_length: 10", "  encoder_length: 1000")),
     ["encoder_length + decoder_length = 1010"]),
    ("params-ocean-draft-range-reversed", params_case(lambda t: t.replace("  draft_range_m: [0.2, 1.2]",
                                                                          "  draft_range_m: [1.2, 0.2]")),
     ["ocean.draft_range_m = [1.2, 0.2]: expected low <= high"]),
    ("params-lake-draft-zero", params_case(lambda t: t.replace("  draft_range_m: [0.02, 0.15]  #",
                                                               "  draft_range_m: [0.0, 0.15]  #")),
     ["draft_range_m must be [low, high] with 0 < low <= high, got [0.0, 0.15]"]),
    ("params-ocean-fetch-zero", params_case(lambda t: t.replace("  fetch_km: 1000.0", "  fetch_km: 0.0")),
     ["ocean.fetch_km = 0.0", "greater than 0"]),
    ("params-impossible-date", params_case(lambda t: t.replace('"2024-06-15T16:00:00Z"', '"2024-02-30T16:00:00Z"')),
     ["experiment.start_utc", "a real date"]),
    ("params-duplicate-key", params_case(lambda t: t.replace("  max_gap_s: 5.0", "  max_gap_s: 5.0\n  max_gap_s: 6.0")),
     ["duplicate key 'max_gap_s'"]),
    ("params-missing-section", params_case(drop_section), ["missing sections ['opendrift']"]),
    ("params-empty-file", params_case(lambda t: ""), ["empty"]),
    ("params-bool-for-number", params_case(lambda t: t.replace("  max_gap_s: 5.0", "  max_gap_s: true")),
     ["ingest.max_gap_s = True"]),
    ("params-inf", params_case(lambda t: t.replace("  max_gap_s: 5.0", "  max_gap_s: .inf")),
     ["ingest.max_gap_s = inf"]),
    ("params-string-for-int", params_case(lambda t: t.replace("  encoder_length: 10", '  encoder_length: "10"')),
     ["windows.encoder_length = '10'"]),
    # every user error one line (item 5)
    ("profile-bad-yaml", bad_profile, ["not valid YAML"]),
    # the forecast tool: fixes, options, forcing, outputs before any work (issue 27)
    ("forecast-fix-binary-garbage", forecast_case(fix=_fix_text(bytes(range(256)) * 8)), ["not a UTF-8 text CSV"]),
    ("forecast-fix-short-row", forecast_case(fix=_fix_text("time,lat,lon\n2024-06-15T12:00:00Z,59.95\n")),
     ["fix.csv:2: 2 column(s); expected time,lat,lon"]),
    ("forecast-fix-netcdf-latitude-95", forecast_case(fix=_fix_nc([59.9, 95.0], [4.3, 4.3], [0, 600])),
     ["fix 1: position 95.0", "not a latitude"]),
    ("forecast-fix-netcdf-decreasing", forecast_case(fix=_fix_nc([59.9, 59.95], [4.3, 4.3], [600, 0])),
     ["fix 1: fix times must increase"]),
    ("forecast-fix-netcdf-nan-last", forecast_case(fix=_fix_nc([59.9, np.nan], [4.3, np.nan], [0, 600])),
     ["fix 1: the fix has no position"]),
    ("forecast-fix-csv-decreasing", forecast_case(fix=_fix_text("time,lat,lon\n2024-06-15T12:10:00Z,59.9,4.3\n"
                                                               "2024-06-15T12:00:00Z,59.95,4.3\n")),
     ["fix.csv:3: fix times must increase"]),
    ("forecast-members-ten-million", forecast_case(extra=["--members", "10000000"]), ["--members 10000000"]),
    ("forecast-hours-1e9", forecast_case(extra=["--hours", "1e9"]), ["--hours 1000000000.0"]),
    ("forecast-more-memory-than-the-machine", forecast_case(extra=["--members", "100000", "--hours", "720",
                                                                   "--step-minutes", "1"]), ["GiB available"]),
    ("forecast-hours-nan", forecast_case(extra=["--hours", "nan"]), ["--hours nan"]),
    ("forecast-hours-inf", forecast_case(extra=["--hours", "inf"]), ["--hours inf"]),
    ("forecast-wind-error-negative", forecast_case(extra=["--wind-error", "-1"]), ["--wind-error -1.0"]),
    ("forecast-jibe-5-per-hour", forecast_case(extra=["--jibe-per-hour", "5"]), ["--jibe-per-hour 5.0"]),
    ("forecast-object-and-category", forecast_case(extra=["--object", "banana_boat"]), ["--object and --category"]),
    ("forecast-out-dir-under-a-file", forecast_case(out=_under_a_file), ["is a file"]),
    ("forecast-out-dir-in-sys", forecast_case(out=lambda tmp: Path("/sys/leeway-forecast-test")), ["cannot write"]),
    ("forecast-wind-4000-mps", forecast_case(forcing=_point_forcing(wind=(4000.0, 0.0))), ["expected at most 100 m/s"]),
    ("forecast-one-cell-grid-far-away", forecast_case(forcing=_one_cell_far), ["single-cell wind field", "km from"]),
    ("forecast-fix-on-land", forecast_case(fix=_fix_text("time,lat,lon\n2024-06-15T12:00:00Z,60.39,5.32\n")),
     ["is on land"]),
    # a duty officer's files (issue 39)
    ("forecast-fix-on-a-lake", forecast_case(fix=_fix_text("time,lat,lon\n2024-06-15T12:00:00Z,33.1130767,-96.9735092\n")),
     ["is on land", "counts lakes and other inland water as land", "--no-land"]),
    ("forecast-fix-two-trajectories", forecast_case(fix=_fix_nc_two_trajectories), ["holds 2 trajectories"]),
    ("forecast-fix-naive-time", forecast_case(fix=_fix_text("time,lat,lon\n2024-06-15T12:00:00,59.95,4.3\n")),
     ["must be UTC and end in 'Z', or carry its UTC offset"]),
    ("forecast-name-with-a-path", forecast_case(extra=["--name", "../escape"]), ["--name '../escape'", "no path separator"]),
    ("forecast-forcing-supplies-nothing", forecast_case(forcing=_sst_only), ["sst_only.nc: no wind variables"]),
    ("forecast-roms-without-angle", forecast_case(forcing=_roms_without_angle),
     ["roms.nc: ROMS u/v on staggered grids but no angle; expected"]),
    ("forecast-lat-lon-contradict-the-grid-mapping", forecast_case(forcing=_lambert_mapping_elsewhere),
     ["lambert.nc: the file's 2-D latitude/longitude and its lambert_conformal_conic grid_mapping disagree",
      "up to 399.7 km", "a cell is 2.50 km"]),
    ("forecast-grib-ensemble-members", forecast_case(forcing=_grib("members")),
     ["wind.grib2: u10/v10 come as 2 ensemble members", "grib_copy -w number=0"]),
    ("forecast-grib-without-10m-wind", forecast_case(forcing=_grib("temperature only")),
     ["wind.grib2: no wind variables: the GRIB messages hold 2t (heightAboveGround)"]),
    # coefficients predict (issue 27)
    ("coef-weights-garbage", coef_opt_case(garbage_weights=True), ["garbage.npz: not weights of lightweight_cnn"]),
    ("coef-unknown-model", coef_opt_case("--model", "resnet"), ["--model 'resnet'"]),
    ("coef-size-negative", coef_opt_case("--size", "-1"), ["--size -1.0"]),
    ("coef-angle-nan", coef_opt_case("--angle", "nan"), ["--angle nan"]),
    # params check = what the stages accept (issue 27)
    ("params-drifters-t_h-not-a-multiple", params_case(lambda t: t.replace("  t_h: [3600]", "  t_h: [5400]")),
     ["datasets.ocean.windows.t_h = [5400]", "whole number of datasets.ocean.source.sample_interval_s"]),
    ("params-lake-t_h-against-the-grid", params_case(lambda t: t.replace("  sample_interval_s: 1.0", "  sample_interval_s: 2.0")),
     ["windows.t_h = [1, 3, 5]", "ingest.sample_interval_s = 2 s"]),
    ("params-snap-tolerance-half-the-grid", params_case(lambda t: t.replace("  snap_tolerance_s: 600.0", "  snap_tolerance_s: 1800.0")),
     ["datasets.ocean.source.snap_tolerance_s = 1800 s"]),
    ("params-raw-dir-missing", params_case(lambda t: t.replace("  raw_dir: data/raw/ocean", "  raw_dir: /nonexistent/drifters")),
     ["datasets.ocean.source.raw_dir = '/nonexistent/drifters'", "no such file or folder"]),
    ("params-unknown-key-nearest", params_case(lambda t: t.replace("  max_gap_s: 7200.0", "  max_gap_h: 7200.0")),
     ["datasets.ocean.source.max_gap_h: unknown key", "did you mean datasets.ocean.source.max_gap_s?"]),
]


@pytest.fixture(scope="module", autouse=True)
def _lake_raw(lake):
    global LAKE_RAW
    LAKE_RAW = lake[0]


def _digest(folder: Path) -> dict[str, str]:
    return {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.rglob("*")) if f.is_file()}


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_clearly(case, tmp_path, capsys):
    name, setup, expected = case
    args, where = setup(tmp_path)
    (tmp_path / OUT).mkdir(exist_ok=True)
    before = _digest(tmp_path)
    try:
        rc = main(args)
    except SystemExit as exc:   # argparse
        rc = exc.code
    err = capsys.readouterr().err
    assert rc not in (0, None), f"{name}: accepted"
    assert "Traceback" not in err
    for text in expected:
        assert text in err, f"{name}: {text!r} not in {err!r}"
    if where:
        assert where in err, f"{name}: the message does not name {where}: {err!r}"
    assert len(err) < 1500, f"{name}: a {len(err)}-character message"
    assert _digest(tmp_path) == before, f"{name}: files were written or changed"


def test_a_short_track_is_accepted_with_a_warning_when_asked(tmp_path, caplog):
    from leeway.data.catalogue import load_catalogue
    from leeway.data.lake.ingest import ingest
    from leeway.params import load_params

    _raw(tmp_path)
    gps = track_stops_early(tmp_path)
    p = load_params(PARAMS)
    p = p.model_copy(update={"ingest": p.ingest.model_copy(update={"on_short_record": "warn"})})
    obs = ingest(tmp_path / "raw", load_catalogue(REPO / "data" / "objects.yaml"), p.site, p.instruments, p.ingest)
    assert (obs.rowSize.values < 130).all()
    assert any(gps in r.getMessage() and "cut to" in r.getMessage() for r in caplog.records)


def test_the_console_script_prints_no_traceback(tmp_path):
    """Three rows through the installed entry point (a fresh interpreter each)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    for k, (_, setup, expected) in enumerate([CASES[0], CASES[14], CASES[27]]):
        tmp = tmp_path / str(k)
        tmp.mkdir()
        args, _ = setup(tmp)
        proc = subprocess.run([sys.executable, "-m", "leeway.cli", *args], capture_output=True, text=True,
                              env=env, timeout=120)
        assert proc.returncode == 1 and "Traceback" not in proc.stderr
        assert expected[0] in proc.stderr
        assert len(proc.stderr.strip().splitlines()) <= 3
