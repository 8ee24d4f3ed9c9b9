"""The committed dvc.lock must describe the committed code and params.

Compares, stage by stage, the hashes the committed lock records for git-tracked dependencies
(code, params, data/objects.yaml) and the params it records against those in a lock `dvc repro`
has just written on this checkout. Data produced by earlier stages are not compared (they are
DVC's to judge). Usage: python .ci/check_lock.py COMMITTED_LOCK PRODUCED_LOCK
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml


def tracked_paths() -> set[str]:
    files = subprocess.run(["git", "ls-files"], check=True, capture_output=True, text=True).stdout.split()
    paths = set(files)
    for f in files:   # and every folder above a tracked file
        parts = f.split("/")
        paths.update("/".join(parts[:k]) for k in range(1, len(parts)))
    return paths


def compare(committed: dict, produced: dict, tracked: set[str]) -> list[str]:
    problems = []
    # a stage's output is DVC's to judge, even where git tracks a file inside its folder (.gitignore), and
    # so is a folder that holds outputs (data/lake/predictions holds every train stage's predictions/<model>):
    # its hash is the training's floating point, which differs in the last bits from one CPU to another
    outputs = {o["path"] for st in produced.values() for o in st.get("outs", [])}
    holds = lambda p: any(o == p or o.startswith(p.rstrip("/") + "/") or p.startswith(o.rstrip("/") + "/")
                          for o in outputs)
    tracked = {p for p in tracked if not holds(p)}
    for name, stage in produced.items():
        old = committed.get(name)
        if old is None:
            problems.append(f"dvc.lock: stage {name} is not in the committed lock")
            continue
        old_deps = {d["path"]: d.get("md5") for d in old.get("deps", [])}
        for d in stage.get("deps", []):
            if d["path"] in tracked and old_deps.get(d["path"]) != d.get("md5"):
                problems.append(f"dvc.lock: stage {name}: the committed lock has {d['path']} at "
                                f"{old_deps.get(d['path'])}, the committed code is {d.get('md5')}")
        if old.get("params") != stage.get("params"):
            problems.append(f"dvc.lock: stage {name}: the committed lock records other params than params.yaml")
    return problems


def main(argv: list[str]) -> int:
    committed, produced = (yaml.safe_load(Path(p).read_text())["stages"] for p in argv[:2])
    problems = compare(committed, produced, tracked_paths())
    for p in problems[:20]:
        print("FAIL:", p)
    print("lock check:", "FAILED (commit the dvc.lock of a run of this code)" if problems else "ok")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
