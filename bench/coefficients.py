"""Benchmark: training throughput of the coefficient CNNs (stage coefficients) on this machine.

Trains each variant for a few epochs on random 128x128 images (the pipeline's shape and batch
size) with the trainer the stage uses (`leeway.models.coefficients.train.train`: XLA's convolution
compiled without YNNPACK fusions, a one-pass pooling gradient, steps dispatched back to back,
training metrics from the steps' own predictions) and, in the same run, with the reference
trainer (`fast=False`, the trainer of the day issue 17 was filed: Flax's convolution and pooling
at XLA's default options, a jitted step per batch with a host round trip, a separate evaluation
pass of the training and validation images), and prints images per second of each and
their ratio, the achieved GFLOP/s (forward + backward ~ 3x the forward FLOPs, counted by XLA's
cost analysis of the jitted forward pass) and the rate of a dense float32 matmul measured in the
same run (what this CPU does at best).

    python bench/coefficients.py [--images 36] [--epochs 5] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np


def matmul_gflops(n: int = 1024, reps: int = 10) -> float:
    import jax
    import jax.numpy as jnp

    a = jnp.asarray(np.random.default_rng(0).normal(size=(n, n)), jnp.float32)
    f = jax.jit(lambda x: x @ x)
    f(a).block_until_ready()
    t = time.perf_counter()
    for _ in range(reps):
        f(a).block_until_ready()
    return 2 * n ** 3 * reps / (time.perf_counter() - t) / 1e9


def forward_flops(model, x) -> float:
    import jax
    from flax import nnx

    graphdef, state = nnx.split(model)
    fn = jax.jit(lambda s, x: nnx.merge(graphdef, s)(x))
    cost = fn.lower(state, x).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    return float(cost.get("flops", 0.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--images", type=int, default=36, help="training images (the default profile's 40 minus validation)")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()

    import jax.numpy as jnp

    from leeway.models.coefficients import VARIANTS
    from leeway.models.coefficients.cnn import build
    from leeway.models.coefficients.train import TrainConfig, train

    rng = np.random.default_rng(1)
    x = (rng.random((a.images, 128, 128, 1)) > 0.7).astype(np.float32)
    y = rng.normal(size=(a.images, 2)).astype(np.float32)
    cfg = TrainConfig(max_epochs=a.epochs, patience=a.epochs + 1)
    peak = matmul_gflops()
    rows = []
    print(f"dense f32 matmul: {peak:.1f} GFLOP/s")
    print(f"{'variant':>18} {'trainer':>9} {'images/s':>9} {'s/epoch':>8} {'GFLOP/s':>8} {'of matmul':>9} {'speed-up':>8}")
    for variant in VARIANTS:
        flops = forward_flops(build(variant, 0, 128), jnp.asarray(x[:1])) * 3      # forward + backward
        base = None
        for fast in (False, True):
            train(variant, x, y, TrainConfig(max_epochs=1, patience=2), np.arange(len(x)), np.arange(len(x)),
                  fast=fast)                                                           # compile
            t = time.perf_counter()
            train(variant, x, y, cfg, np.arange(len(x)), np.arange(len(x)), fast=fast)
            sec = time.perf_counter() - t
            ips = a.images * a.epochs / sec
            base = ips if base is None else base
            gf = flops * ips / 1e9
            rows.append({"variant": variant, "trainer": "fast" if fast else "reference", "images_per_s": ips,
                         "seconds_per_epoch": sec / a.epochs, "gflop_per_image_fwd_bwd": flops / 1e9,
                         "gflops": gf, "fraction_of_matmul": gf / peak, "speedup": ips / base})
            print(f"{variant:>18} {'fast' if fast else 'reference':>9} {ips:>9.1f} {sec / a.epochs:>8.2f} "
                  f"{gf:>8.2f} {gf / peak:>9.1%} {ips / base:>7.2f}x")
    if a.json:
        Path(a.json).write_text(json.dumps({"machine": platform.processor() or platform.machine(), "images": a.images,
                                            "epochs": a.epochs, "matmul_gflops": peak, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
