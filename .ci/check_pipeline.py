"""CI checks after `dvc repro`: every stage's outputs exist, a second repro does nothing,
and a change to one stage's params invalidates that stage and its dependents only."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import yaml


def dvc(*args: str) -> str:
    return subprocess.run(["dvc", *args], check=True, capture_output=True, text=True).stdout


def outputs(stage: dict) -> list[str]:
    outs = []
    for key in ("outs", "metrics", "plots"):
        for item in stage.get(key, []):
            outs.append(next(iter(item)) if isinstance(item, dict) else item)
    return outs


def main() -> int:
    problems = []
    lock = yaml.safe_load(Path("dvc.lock").read_text())["stages"]
    for name, stage in lock.items():
        for out in stage.get("outs", []):
            if not Path(out["path"]).exists():
                problems.append(f"stage {name}: output {out['path']} missing")
    spec = yaml.safe_load(Path("dvc.yaml").read_text())["stages"]
    missing_in_lock = [s for s in spec if s not in lock and not any(k.startswith(s + "@") for k in lock)]
    problems += [f"stage {s} never ran (not in dvc.lock)" for s in missing_in_lock]

    second = dvc("repro")
    if "Data and pipelines are up to date" not in second:
        problems.append("a second `dvc repro` did work:\n" + second)

    # changing an ingest param must invalidate ingest, never simulate_experiment
    params = Path("params.yaml")
    original = params.read_text()
    try:
        params.write_text(original.replace("  max_gap_s: 5.0", "  max_gap_s: 6.0"))
        status = json.loads(dvc("status", "--json") or "{}")
    finally:
        params.write_text(original)
    if "ingest" not in status or "simulate_experiment" in status:
        problems.append(f"changing ingest.max_gap_s changed stages {sorted(status)}; expected ingest "
                        "(and its dependents) but not simulate_experiment")
    # changing the encoder length must invalidate the windows (and later) stages only
    try:
        params.write_text(original.replace("  encoder_length: 10", "  encoder_length: 12"))
        status = json.loads(dvc("status", "--json") or "{}")
    finally:
        params.write_text(original)
    upstream = {"simulate_experiment", "ingest", "geometries", "cfd_validate", "cfd_label",
                "coefficients", "forces", "embed"}
    windows = [s for s in status if s.startswith("windows")]
    if not windows or upstream & set(status):
        problems.append(f"changing windows.encoder_length changed stages {sorted(status)}; expected the "
                        "windows stages (and later) only")

    # every number of the reports is there and finite
    import math
    for path in sorted(Path("reports").glob("*.json")):
        def walk(node, where):
            if isinstance(node, dict):
                for k, v in node.items():
                    walk(v, f"{where}.{k}")
            elif isinstance(node, float) and not math.isfinite(node):
                problems.append(f"{where} is {node}")
        walk(json.loads(path.read_text()), path.name)
    for path in sorted(Path("reports").glob("*.md")):
        text = path.read_text()
        for bad in ("nan", "inf"):
            if f"| {bad} " in text.lower() or f" {bad} |" in text.lower():
                problems.append(f"{path}: a table cell is {bad}")
    checks = json.loads(Path("reports/cfd_validation.json").read_text()).get("checks", {})
    for name, ok in checks.items():
        print(f"cfd validation {name}: {'pass' if ok else 'FAIL (see reports/cfd_validation.md)'}")

    for p in problems:
        print("FAIL:", p)
    print("pipeline checks:", "FAILED" if problems else "ok")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
