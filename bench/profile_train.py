"""Profile: where a drift model's training time goes, by XLA operation (``jax.profiler``).

For each model, one windows file is trained for a few epochs (fold-batched, the stage's trainer)
twice: the first call compiles; the second runs under ``jax.profiler.trace`` (host tracer level 3,
no Python tracer), whose Perfetto trace is read back and summed.  Prints, per model:

* wall time of the first call (compile + run), of a second (run: the difference is compiling),
  the epochs' share of it (the rest: building the five folds' models, batching set-up);
* the share of a third, profiled call in which XLA's worker threads execute compiled code (the
  rest is Python, dispatch and host transfers);
* XLA's executed operations summed by kind (``ynn_fusion``: the dots and their fused epilogues
  handed to YNNPACK; ``dot``: XLA's own; ``copy``/``transpose`` fusions: layout changes;
  elementwise fusions; ``while``: loop control), with their shares.

    python bench/profile_train.py [--windows data/lake/windows/forecast_th10.nc] [--epochs 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import re
import tempfile
import time

import xarray as xr
from train import BATCH  # bench/train.py's batch sizes (the default profile's)

from leeway.models.drift.data import load_fold_data
from leeway.models.drift.train import TrainConfig, train_folds


def op_kind(name: str) -> str:
    kind = re.sub(r"(\.\d+)+$", "", name)
    return re.sub(r"_\d+$", "", kind)


def read_trace(log_dir: str) -> dict:
    """Executed XLA operations summed by kind, and the time the worker threads ran thunks (ms)."""
    path = sorted(glob.glob(f"{log_dir}/**/*.trace.json.gz", recursive=True))[-1]
    with gzip.open(path) as f:
        trace = json.load(f)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    threads = {(e["pid"], e["tid"]): e["args"]["name"] for e in events
               if e.get("ph") == "M" and e.get("name") == "thread_name"}
    kinds: dict[str, float] = collections.defaultdict(float)
    busy: dict[str, float] = collections.defaultdict(float)
    for e in events:
        thread = threads.get((e.get("pid"), e.get("tid")), "")
        if e.get("ph") != "X" or not thread.startswith("tf_XLAEigen"):
            continue
        if e["name"].startswith("ThunkExecutor"):
            busy[thread] += e["dur"] / 1e3
        elif not e["name"].startswith(("end:", "SlinkyThreadPool")):
            kinds[op_kind(e["name"])] += e["dur"] / 1e3
    return {"ops_ms": dict(kinds), "worker_busy_ms": dict(busy)}


def main() -> None:
    import jax

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", default="data/lake/windows/forecast_th10.nc")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--models", default=",".join(BATCH))
    ap.add_argument("--json")
    a = ap.parse_args()
    data = load_fold_data(xr.load_dataset(a.windows), 0.1)
    opts = jax.profiler.ProfileOptions()
    opts.host_tracer_level, opts.python_tracer_level = 3, 0
    out = []
    for name in a.models.split(","):
        cfg = TrainConfig(batch_size=BATCH[name], max_epochs=a.epochs, patience=10 ** 6, steps_per_epoch=a.steps)
        t = time.perf_counter()
        train_folds(name, data, cfg)
        first = time.perf_counter() - t
        t = time.perf_counter()
        res = train_folds(name, data, cfg)
        second = time.perf_counter() - t
        with tempfile.TemporaryDirectory() as tmp:
            with jax.profiler.trace(tmp, create_perfetto_trace=True, profiler_options=opts):
                t = time.perf_counter()                 # (the trace's export at exit is not timed)
                train_folds(name, data, cfg)
                run = time.perf_counter() - t
            prof = read_trace(tmp)
        ops = prof["ops_ms"]
        total = sum(ops.values())
        busy = max(prof["worker_busy_ms"].values(), default=0.0) / 1e3
        print(f"\n{name}: {len(data.folds)} folds x {a.epochs} epochs x {a.steps} steps; first call {first:.1f} s, "
              f"second {second:.1f} s (so compiling ~{first - second:.1f} s; the epochs {res.seconds:.1f} s of it), "
              f"profiled {run:.1f} s: XLA's workers busy {busy:.1f} s ({busy / run:.0%})")
        for kind, ms in sorted(ops.items(), key=lambda kv: -kv[1])[:8]:
            print(f"  {kind:32s} {ms / 1e3:7.2f} s  {ms / total:6.1%}")
        out.append({"model": name, "first_call_s": first, "second_call_s": second, "epochs_s": res.seconds,
                    "profiled_run_s": run, "worker_busy_s": busy,
                    "ops_s": {k: v / 1e3 for k, v in ops.items()}})
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"windows": a.windows, "epochs": a.epochs, "steps_per_epoch": a.steps, "models": out}, f, indent=1)


if __name__ == "__main__":
    main()
