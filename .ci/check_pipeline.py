"""CI checks after `dvc repro`: every stage's outputs exist, a second repro does nothing, a
README-only commit cuts off after a forced re-run of ingest, the committed dvc.lock describes the
committed code, and a change to one stage's params invalidates that stage and its dependents only."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml


def dvc(*args: str) -> str:
    return subprocess.run(["dvc", *args], check=True, capture_output=True, text=True).stdout


def outputs(stage: dict) -> list[str]:
    outs = []
    for key in ("outs", "metrics", "plots"):
        for item in stage.get(key, []):
            outs.append(next(iter(item)) if isinstance(item, dict) else item)
    return outs


def git(*args: str) -> str:
    return subprocess.run(["git", *args], check=True, capture_output=True, text=True).stdout


def main() -> int:
    problems = []
    committed_lock = yaml.safe_load(git("show", "HEAD:dvc.lock"))["stages"]
    lock = yaml.safe_load(Path("dvc.lock").read_text())["stages"]
    pipeline = set(dvc("stage", "list", "--name-only").split())
    problems += [f"dvc.lock: stage {s} is not in dvc.yaml (a stale entry)" for s in lock if s not in pipeline]
    for name, stage in lock.items():
        if name not in pipeline:
            continue
        for out in stage.get("outs", []):
            if not Path(out["path"]).exists():
                problems.append(f"stage {name}: output {out['path']} missing")
    spec = yaml.safe_load(Path("dvc.yaml").read_text())["stages"]
    missing_in_lock = [s for s in spec if s not in lock and not any(k.startswith(s + "@") for k in lock)]
    problems += [f"stage {s} never ran (not in dvc.lock)" for s in missing_in_lock]

    second = dvc("repro")
    if "Data and pipelines are up to date" not in second:
        problems.append("a second `dvc repro` did work:\n" + second)

    # the committed dvc.lock records the hashes of the committed code and params
    sys.path.insert(0, str(Path(__file__).parent))
    from check_lock import compare, tracked_paths
    problems += compare(committed_lock, lock, tracked_paths())

    # DVC early cut-off: after a commit that touches only the README, a forced re-run of ingest
    # writes the same bytes (artifacts embed no git revision), so nothing downstream is stale
    readme = Path("README.md")
    text = readme.read_text()
    readme.write_text(text + "\n")
    git("-c", "user.name=ci", "-c", "user.email=ci@localhost", "commit", "-q", "-m", "ci: README only", "README.md")
    try:
        dvc("repro", "-f", "-s", "ingest@lake")
        status = json.loads(dvc("status", "--json") or "{}")
        if status:
            problems.append(f"early cut-off: after a README-only commit and a forced `dvc repro -f -s ingest@lake`, "
                            f"stages {sorted(status)} are stale (an artifact's bytes depend on the commit?)")
    finally:
        # HEAD and the index back; the working tree (this run's dvc.lock and reports) untouched
        git("reset", "-q", "HEAD~1")
        readme.write_text(text)

    # changing a param re-runs check_params (the root: params.yaml valid) and the stages that read
    # the key; check_params writes the same bytes, so it invalidates nothing else: left out below
    def changed() -> dict:
        status = json.loads(dvc("status", "--json") or "{}")
        if "check_params" not in status:
            problems.append(f"a params change did not make check_params stale: {sorted(status)}")
        status.pop("check_params", None)
        return status

    # a misspelt key is refused by the root stage before DVC removes any other stage's outputs
    params = Path("params.yaml")
    original = params.read_text()
    raw_ocean = sorted(p.name for p in Path("data/raw/ocean").iterdir())
    try:
        params.write_text(original.replace("\n      kind: trajectories\n", "\n      kind: trajectories\n      grid_phse: 0.5\n", 1))
        if params.read_text() == original:
            problems.append("check_pipeline: could not place a misspelt key under datasets.ocean.source")
        bad = subprocess.run(["dvc", "repro", "ingest@ocean"], capture_output=True, text=True)
        if bad.returncode == 0 or "grid_phse" not in bad.stdout + bad.stderr:
            problems.append("a misspelt key under datasets.ocean.source was not refused by name:\n"
                            + (bad.stdout + bad.stderr)[-1500:])
        if sorted(p.name for p in Path("data/raw/ocean").iterdir()) != raw_ocean:
            problems.append("a misspelt params key cost data/raw/ocean its files")
    finally:
        params.write_text(original)
    dvc("repro", "check_params")            # its output back, the same bytes: nothing else stale
    status = json.loads(dvc("status", "--json") or "{}")
    if status:
        problems.append(f"after the refused key and a good params file again, stages {sorted(status)} are stale")

    # changing an ingest param must invalidate ingest, never simulate_experiment
    try:
        params.write_text(original.replace("  max_gap_s: 5.0", "  max_gap_s: 6.0"))
        status = changed()
    finally:
        params.write_text(original)
    if "ingest@lake" not in status or "simulate_experiment" in status:
        problems.append(f"changing ingest.max_gap_s changed stages {sorted(status)}; expected ingest@lake "
                        "(and its dependents) but not simulate_experiment")
    # changing the encoder length must invalidate the windows (and later) stages only
    try:
        params.write_text(original.replace("      encoder_length: 10", "      encoder_length: 12"))
        status = changed()
    finally:
        params.write_text(original)
    # (ingest@lake declares the window lengths for its trajectory twin: it re-runs to the same bytes, cut off there)
    upstream = {"simulate_experiment", "geometries", "cfd_validate", "cfd_label", "coefficients"}
    if "windows@lake" not in status or upstream & set(status) or any(s.endswith("ocean") for s in status):
        problems.append(f"changing datasets.lake.windows.encoder_length changed stages {sorted(status)}; expected "
                        "the lake's windows stage (and later) only")

    # one model's params invalidate that model's train stage only (evaluate follows once its
    # predictions change; `dvc status` lists the stages whose own deps changed)
    try:
        params.write_text(original.replace("  rnn: {learning_rate: 0.001,", "  rnn: {learning_rate: 0.002,"))
        status = changed()
    finally:
        params.write_text(original)
    if sorted(status) != ["train@lake-rnn", "train@ocean-rnn"]:
        problems.append(f"changing train.rnn.learning_rate changed stages {sorted(status)}; expected "
                        "train@lake-rnn and train@ocean-rnn only")
    # one dataset's param: its stages only, never another dataset's
    try:
        params.write_text(original.replace("      wind_fraction: 0.03", "      wind_fraction: 0.035"))
        status = changed()
    finally:
        params.write_text(original)
    if sorted(status) != ["baselines@ocean", "evaluate@ocean"]:
        problems.append(f"changing datasets.ocean.baselines.wind_fraction changed stages {sorted(status)}; expected "
                        "baselines@ocean and evaluate@ocean only")

    try:
        params.write_text(original.replace("\n  members: 100\n", "\n  members: 120\n"))
        status = changed()
    finally:
        params.write_text(original)
    if sorted(status) != ["calibrate"]:
        problems.append(f"changing calibration.members changed stages {sorted(status)}; expected calibrate only")

    # predictions for every model and baseline x t_h x protocol (split studies included) x fold x mode
    import xarray as xr

    from leeway.data.windows import FORCING_MODES
    from leeway.models.baselines import BASELINES, EXTERNAL_BASELINES
    from leeway.params import load_params
    pv = load_params()
    lake = pv.dataset("lake")
    from leeway.params import NEW_OBJECT
    main = {(t, q) for q in lake.folds.protocols for t in lake.windows.t_h}
    # OpenDrift: the main windows sets and the new-object variant
    external_sets = main | {(t, NEW_OBJECT) for t in lake.t_hs(NEW_OBJECT) if lake.folds.new_object}
    for m in list(pv.train.common.models) + list(BASELINES) + list(EXTERNAL_BASELINES):
        for th, pr in lake.combos():
            if (m in EXTERNAL_BASELINES and (th, pr) not in external_sets) or not lake.trains(m, pr):
                continue
            f = Path(f"data/lake/{'baselines' if m in BASELINES or m in EXTERNAL_BASELINES else 'predictions'}/{m}/"
                     f"{pr}_th{th}.nc")
            if not f.exists():
                problems.append(f"{f} missing")
                continue
            with xr.open_dataset(f) as ds:
                folds = set(ds.fold_index.values.tolist())
                if folds != set(range(ds.sizes["fold"])):
                    problems.append(f"{f}: predictions for folds {sorted(folds)} only")
                if list(ds.mode.values) != list(FORCING_MODES):
                    problems.append(f"{f}: forcing modes {list(ds.mode.values)}, expected {list(FORCING_MODES)}")
    with open("reports/lake/drift_metrics.csv") as f:
        seen = {(r["protocol"], r["mode"], r["model"]) for r in csv.DictReader(f)}
    for m in list(pv.train.common.models) + list(BASELINES) + list(EXTERNAL_BASELINES):
        for th, pr in lake.combos():
            if (m in EXTERNAL_BASELINES and (th, pr) not in external_sets) or not lake.trains(m, pr):
                continue
            for mode in FORCING_MODES:
                if (pr, mode, m) not in seen:
                    problems.append(f"reports/lake/drift_metrics.csv: no rows for {m}, {pr}, {mode} forcing")

    # the lake campaign's forecast folds never train or validate on a session they test on
    if lake.folds.rule == "leave_sessions_out":
        for th, pr in lake.combos():
            if not pr.startswith("forecast"):
                continue
            with xr.open_dataset(f"data/lake/windows/{pr}_th{th}.nc") as w:
                ses, role = w.window_session.values, w.role.values
            for k in range(role.shape[0]):
                on = {c: set(ses[role[k] == c].tolist()) for c in (1, 2, 3)}
                if not all(on.values()) or on[1] & on[2] or on[1] & on[3] or on[2] & on[3]:
                    problems.append(f"data/lake/windows/{pr}_th{th}.nc fold {k}: sessions train {sorted(on[1])}, "
                                    f"test {sorted(on[2])}, validation {sorted(on[3])} (expected disjoint, none empty)")
        if lake.folds.new_object and "## A new object" not in Path("reports/lake/headline.md").read_text():
            problems.append("reports/lake/headline.md: no new-object section (datasets.lake.folds.new_object is on)")

    # the ridge correction (a baseline of the correction form): the lake's forecast protocol and its
    # new-object variant, and each object's own law + recent error (the main protocols)
    from leeway.models.ridge import RIDGE
    for th, pr, m in [(th, "forecast", RIDGE) for th in lake.windows.t_h] + \
            [(th, NEW_OBJECT, RIDGE) for th in lake.t_hs(NEW_OBJECT) if lake.folds.new_object] + \
            [(th, pr, "recent_error_own") for th, pr in sorted(main)]:
        f = Path(f"data/lake/baselines/{m}/{pr}_th{th}.nc")
        if not f.exists():
            problems.append(f"{f} missing")
        for mode in FORCING_MODES:
            if (pr, mode, m) not in seen:
                problems.append(f"reports/lake/drift_metrics.csv: no rows for {m}, {pr}, {mode} forcing")

    # the drifter set: every model (and its text ablation) and baseline x t_h x fold x mode
    from leeway.models.baseline_run import baseline_names
    from leeway.models.drift import MODELS
    ocean = pv.dataset("ocean")
    drifter_baselines = baseline_names(pv, "ocean")
    for m in list(pv.train.common.models) + drifter_baselines:
        for th, pr in ocean.combos():
            if pr == "forecast_notext" and (m not in MODELS or not MODELS[m].text):
                continue
            if pr.endswith("_notext") and m in drifter_baselines:
                continue
            f = Path(f"data/ocean/{'baselines' if m in drifter_baselines else 'predictions'}/{m}/{pr}_th{th}.nc")
            if not f.exists():
                problems.append(f"{f} missing")
                continue
            with xr.open_dataset(f) as ds:
                if set(ds.fold_index.values.tolist()) != set(range(ds.sizes["fold"])):
                    problems.append(f"{f}: predictions for some folds only")
                if not np.isfinite(ds.prediction.values).all():
                    problems.append(f"{f}: non-finite predictions")
    with open("reports/ocean/lead_time.csv") as f:
        rows = list(csv.DictReader(f))
    seen = {(r["mode"], r["forecaster"]) for r in rows}
    for m in list(pv.train.common.models) + drifter_baselines:
        for mode in FORCING_MODES:
            if (mode, m) not in seen:
                problems.append(f"reports/ocean/lead_time.csv: no rows for {m}, {mode} forcing")
    for n, row in enumerate(rows, 2):
        sep, lo, hi = (float(row[k]) for k in ("sep_km", "sep_lo_km", "sep_hi_km"))
        if not (math.isfinite(sep) and 0 <= float(row["skill"]) <= 1 and lo - 1e-6 <= sep <= hi + 1e-6):
            problems.append(f"reports/ocean/lead_time.csv:{n}: {row}")

    # every number of the reports is there and finite
    for path in sorted(Path("reports").glob("*.json")) + sorted(Path("reports").glob("*/*.json")):
        def walk(node, where):
            if isinstance(node, dict):
                for k, v in node.items():
                    walk(v, f"{where}.{k}")
            elif isinstance(node, float) and not math.isfinite(node):
                problems.append(f"{where} is {node}")
        walk(json.loads(path.read_text()), path.name)
    for path in sorted(Path("reports").glob("*.md")) + sorted(Path("reports").glob("*/*.md")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if not line.startswith("|") or set(line) <= set("|-: "):
                continue
            cells = [c.strip().strip("*_").lower() for c in line.strip().strip("|").split("|")]
            bad = [c for c in cells if c in ("nan", "inf", "-inf", "n/a") or "nan" == c]
            if bad or (path.name == "table_iv.md" and "" in cells[1:]):
                problems.append(f"{path}:{n}: missing or non-finite table cell: {line}")
    with open("reports/lake/drift_metrics.csv") as f:
        for n, row in enumerate(csv.DictReader(f), 2):
            for k in ("rmse_m", "mae_m"):
                if not math.isfinite(float(row[k] or "nan")):
                    problems.append(f"reports/lake/drift_metrics.csv:{n}: {k} = {row[k]!r}")
    # the search-area calibration: every t_h, ensemble, mode, level and lead scored, coverage in [0, 1]
    from leeway.evaluation.calibration import ENSEMBLES, LEVELS
    with open("reports/calibration.csv") as f:
        rows = list(csv.DictReader(f))
    want = len(lake.windows.t_h) * len(ENSEMBLES) * len(FORCING_MODES) * len(LEVELS) * lake.windows.decoder_length
    if len(rows) != want:
        problems.append(f"reports/calibration.csv: {len(rows)} rows, expected {want}")
    for n, row in enumerate(rows, 2):
        if not (0 <= float(row["coverage"]) <= 1 and int(row["count"]) > 0 and math.isfinite(float(row["area_m2"]))):
            problems.append(f"reports/calibration.csv:{n}: {row}")
    # the forecast tool's learned models reproduce the pipeline's own test forecasts (one process each)
    for m in [m for m in ("rnn", "sts_lstm") if m in pv.train.common.models] + ["ensemble"]:
        run = subprocess.run([sys.executable, str(Path(__file__).parent / "check_learned.py"), m],
                             capture_output=True, text=True)
        print(run.stdout.strip() or run.stderr[-500:])
        if run.returncode:
            problems.append(f"leeway forecast --model {m} does not reproduce the pipeline's test forecast")
    checks = json.loads(Path("reports/cfd_validation.json").read_text()).get("checks", {})
    for name, ok in checks.items():
        print(f"cfd validation {name}: {'pass' if ok else 'FAIL (see reports/cfd_validation.md)'}")

    for p in problems[:20]:
        print("FAIL:", p)
    if len(problems) > 20:
        print(f"FAIL: ... and {len(problems) - 20} more")
    print("pipeline checks:", "FAILED" if problems else "ok")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
