"""Benchmark of the finite-volume residual: the jitted JAX solver vs plain vectorised numpy.

For circular-cylinder meshes of about 2k, 10k and 50k cells it prints residual evaluations per
second for both implementations of the same residual (numpy scatters face fluxes to cells with
np.bincount), the ratio, and nanoseconds per cell per Runge-Kutta stage of the jitted SSP-RK3
time loop (lax.scan).  Run: python bench/cfd.py [--json FILE] [--float32] [--sizes 2k 10k 50k]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

MESHES = {  # target size -> (h_wall, h_near, h_wake, h_far)
    "2k": (0.10, 0.25, 0.45, 2.0),
    "10k": (0.035, 0.09, 0.16, 1.2),
    "50k": (0.014, 0.035, 0.065, 0.6),
}


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--float32", action="store_true")
    ap.add_argument("--sizes", nargs="+", default=list(MESHES), choices=list(MESHES))
    args = ap.parse_args()

    import jax
    import jax.numpy as jnp

    f64 = not args.float32
    jax.config.update("jax_enable_x64", f64)
    from leeway.cfd.finite_volume import FlowConditions, make_residual, mesh_arrays
    from leeway.cfd.geometry import Shape
    from leeway.cfd.mesh import MeshSpec, generate_mesh, read_mesh
    from leeway.cfd.solver import _stepper, initial_state

    dtype = jnp.float64 if f64 else jnp.float32
    cond = FlowConditions(100.0, 0.2)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes:
            hw, hn, hk, hf = MESHES[size]
            fv = read_mesh(generate_mesh(Shape("circle"), Path(tmp) / f"{size}.msh",
                                         MeshSpec(h_wall=hw, h_near=hn, h_wake=hk, h_far=hf)))
            n = fv.n_cells
            u0 = initial_state(fv, cond, 0.3, dtype)
            # JAX: residual evaluations inside one jitted scan (no per-call dispatch)
            ma = mesh_arrays(fv, dtype)
            res = make_residual(ma, cond)
            k = max(10, int(2e6 / n))

            @jax.jit
            def many(u):
                def body(u, _):
                    r, _f = res(u)
                    return u + 1e-9 * r, None
                return jax.lax.scan(body, u, None, length=k)[0]

            many(u0).block_until_ready()
            t_jax = best_of(lambda: many(u0).block_until_ready(), 3) / k
            # the full time loop: SSP-RK3 steps in a jitted scan
            steps = max(5, int(6e5 / n))
            step = _stepper(res, ma, cond, 0.8, local=False)

            @jax.jit
            def loop(u):
                return jax.lax.scan(step, (u, jnp.asarray(0.0, dtype)), None, length=steps)[0][0]

            loop(u0).block_until_ready()
            t_loop = best_of(lambda: loop(u0).block_until_ready(), 3)
            ns_stage = t_loop / (steps * 3 * n) * 1e9
            # numpy: the same residual, vectorised, bincount scatters
            np_dtype = np.float64 if f64 else np.float32
            man = mesh_arrays(fv, np_dtype, np)
            resn = make_residual(man, cond, xp=np)
            un = np.asarray(u0, dtype=np_dtype)
            kn = max(3, int(2e5 / n))
            resn(un)
            t_np = best_of(lambda: [resn(un) for _ in range(kn)], 3) / kn
            rows.append({"mesh": size, "cells": n, "jax_residuals_per_s": 1 / t_jax,
                         "numpy_residuals_per_s": 1 / t_np, "speedup_vs_numpy": t_np / t_jax,
                         "ns_per_cell_per_rk_stage": ns_stage,
                         "numpy_ns_per_cell_per_residual": t_np / n * 1e9})
            print(f"  {size}: {n} cells done", file=sys.stderr, flush=True)

    prec = "float64" if f64 else "float32"
    print(f"\nFinite-volume residual, {prec}, {os.cpu_count()} CPU cores, jax {jax.__version__}")
    print(f"{'mesh':>5} {'cells':>7} {'jax res/s':>10} {'numpy res/s':>12} {'ratio':>7} {'ns/cell/RK stage':>17}")
    for r in rows:
        print(f"{r['mesh']:>5} {r['cells']:>7} {r['jax_residuals_per_s']:>10.1f} {r['numpy_residuals_per_s']:>12.1f} "
              f"{r['speedup_vs_numpy']:>6.1f}x {r['ns_per_cell_per_rk_stage']:>17.0f}")
    if args.json:
        args.json.write_text(json.dumps({"precision": prec, "cpu_count": os.cpu_count(),
                                         "jax_version": jax.__version__, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
