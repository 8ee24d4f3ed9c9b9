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

    for p in problems:
        print("FAIL:", p)
    print("pipeline checks:", "FAILED" if problems else "ok")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
