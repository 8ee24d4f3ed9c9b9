"""Benchmark: the default profile end to end, split by stage, and the fixed costs around the stages.

Prints, from this checkout:

* the latest wall time of every stage of ``dvc.yaml`` (``logs/stage_times.json``, written by each
  stage when it finishes; run ``dvc repro`` first) and each stage's share of their sum;
* the start-up cost of a stage process: a bare ``python -c pass`` and the imports of a stage that
  uses JAX (JAX, Flax, xarray and the package), measured in the same run, and their ratio;
* a no-op ``dvc repro`` (everything up to date: DVC hashes the dependencies and runs nothing),
  against ``dvc --version`` (DVC's own start-up) in the same run.

    python bench/pipeline.py [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAGE_IMPORTS = {            # what each kind of stage process imports before it does any work
    "bare python": "pass",
    "drift training (train@*)": "import jax, flax.nnx, optax, xarray; import leeway.models.drift.run, leeway.models.drift.train",
    "CFD (cfd_label, cfd_validate)": "import jax, xarray, scipy.sparse.linalg, gmsh; import leeway.cfd.sweep, "
                                     "leeway.cfd.implicit",
    "evaluate": "import xarray, matplotlib; import leeway.evaluation.run",
}


def pipeline_keys() -> set[str]:
    """The stage-time keys of the stages in dvc.lock: ``python stages/<name>.py ARGS`` -> ``<name> ARGS``."""
    import yaml

    keys = set()
    for st in yaml.safe_load((ROOT / "dvc.lock").read_text())["stages"].values():
        words = " ".join(st["cmd"].split()).split(" ")
        if len(words) >= 2 and words[0] == "python" and words[1].startswith("stages/"):
            keys.add(" ".join([Path(words[1]).stem, *words[2:]]))
    return keys


def best_of(cmd: list[str], repeat: int, cwd: Path = ROOT) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, cwd=cwd, check=True, capture_output=True, text=True)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json")
    a = ap.parse_args()

    out: dict = {"stages": [], "startup_s": {}, "dvc": {}}
    times_file = ROOT / "logs" / "stage_times.json"
    if times_file.is_file():
        latest = json.loads(times_file.read_text())
        keys = pipeline_keys()
        pipeline = {k: v for k, v in latest.items() if k in keys}
        total = sum(float(v["seconds"]) for v in pipeline.values())
        print(f"{'stage':<70} {'wall s':>8} {'share':>6}")
        for k, v in sorted(pipeline.items(), key=lambda kv: -float(kv[1]["seconds"])):
            sec = float(v["seconds"])
            out["stages"].append({"stage": k, "seconds": sec, "share": sec / total})
            print(f"{k[:70]:<70} {sec:>8.1f} {sec / total:>6.1%}")
        print(f"{'sum':<70} {total:>8.1f}")
        out["stages_total_s"] = total
    else:
        print(f"{times_file} is missing: run `dvc repro` first")

    print(f"\nstart-up of a stage process (best of {a.repeat}):")
    bare = None
    for name, code in STAGE_IMPORTS.items():
        sec = best_of([sys.executable, "-c", code], a.repeat)
        bare = sec if bare is None else bare
        out["startup_s"][name] = sec
        print(f"  {name:<32} {sec:6.2f} s  ({sec / bare:5.1f}x bare python)")

    dvc = shutil.which("dvc") or str(Path(sys.executable).with_name("dvc"))
    version = best_of([dvc, "--version"], a.repeat)
    noop = best_of([dvc, "repro"], a.repeat)
    status = subprocess.run([dvc, "status"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    out["dvc"] = {"version_s": version, "noop_repro_s": noop, "up_to_date": "up to date" in status}
    print(f"\ndvc --version {version:.2f} s; no-op dvc repro {noop:.2f} s ({noop / version:.1f}x DVC's start-up)"
          + ("" if out["dvc"]["up_to_date"] else "  [the pipeline was not up to date: the figure includes work]"))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
