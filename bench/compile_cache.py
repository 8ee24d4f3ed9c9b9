"""Benchmark: one drift-model stage run twice on an empty JAX persistent compilation cache (the
stage harness's ``.jax_cache/``): the second run loads the compiled XLA programs instead of
compiling them.  Prints both wall times and their ratio (same machine, same run), and checks the
two runs wrote the same predictions.  Needs the drifter windows (``dvc repro windows@ocean``).

    python bench/compile_cache.py [--model sts_lstm]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="sts_lstm")
    ap.add_argument("--out", type=Path, default=ROOT / "reports/bench/compile_cache.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "LEEWAY_JAX_CACHE": str(Path(tmp) / "cache")}
        walls, files = [], []
        for run in ("cold", "warm"):
            out = Path(tmp) / run
            code = ("import sys; from pathlib import Path; from leeway.models.drift.run import train_model; "
                    "from leeway.params import load_params; o = Path(sys.argv[2]); "
                    "train_model(load_params(), sys.argv[1], Path('data/ocean/windows'), o / 'm', o / 'p', o, 'ocean')")
            cmd = [sys.executable, "-c", code, args.model, str(out)]
            t = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True)
            walls.append(time.perf_counter() - t)
            files.append(sorted((out / "p" / args.model).glob("*.nc")))
            print(f"{run}: {walls[-1]:.1f} s (train@ocean-{args.model})", flush=True)
        import xarray as xr
        same = all(xr.open_dataset(a).prediction.equals(xr.open_dataset(b).prediction) for a, b in zip(*files))
        size = sum(f.stat().st_size for f in (Path(tmp) / "cache").rglob("*") if f.is_file()) / 2 ** 20
    res = {"model": args.model, "cold_s": round(walls[0], 2), "warm_s": round(walls[1], 2),
           "ratio": round(walls[0] / walls[1], 2), "same_predictions": same, "cache_mib": round(size, 1)}
    print(f"cold/warm = {res['ratio']:.2f}x; identical predictions: {same}; cache {size:.1f} MiB")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
