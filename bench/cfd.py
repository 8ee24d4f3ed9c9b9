"""Benchmarks of the CFD solver.

1. The finite-volume residual: for circular-cylinder meshes of about 2k, 10k and 50k cells,
   residual evaluations per second of the jitted JAX residual and of plain vectorised numpy (which
   scatters face fluxes to cells with np.bincount), the ratio, and nanoseconds per cell per
   Runge-Kutta stage of the jitted SSP-RK3 time loop (lax.scan).
2. Time integration (``--integration``): CPU seconds per convective time t* of the implicit
   solver (BDF2 + Newton at dt = cfd.dt) and of the explicit one (SSP-RK3 at the acoustic CFL) on
   the validation mesh at Mach 0.1 and 0.2, Re 100, both started from the same developed shedding
   state and run over the same window, with the mean C_D and the C_L period of each so that the
   ratio is between runs that agree (C_D, and the largest C_L difference over the window relative
   to the C_L amplitude, which a phase or frequency error would grow).

3. Paper-profile cost (``--paper-cost``): one label case at the paper profile's settings
   (profiles/paper.yaml merged into params.yaml: its mesh, Mach, Re = cfd_label.reynolds x c,
   implicit BDF2), integrated for ``--window`` t* after a ``--spinup``; the CPU seconds per t*
   extrapolated to the profile's t_end give the cost per geometry and for ``geometries.n`` of them
   on this machine (one worker per core) and on a Dask cluster of ``--cluster-cores``.

Run: python bench/cfd.py [--json FILE] [--float32] [--sizes 2k 10k 50k] [--integration]
     [--window 6] [--machs 0.1 0.2] [--paper-cost --cluster-cores 64]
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
    ap.add_argument("--integration", action="store_true", help="only the implicit vs explicit benchmark")
    ap.add_argument("--window", type=float, default=6.0, help="t* integrated by both solvers")
    ap.add_argument("--spinup", type=float, default=40.0, help="t* of implicit spin-up to developed shedding")
    ap.add_argument("--machs", nargs="+", type=float, default=[0.1, 0.2])
    ap.add_argument("--paper-cost", action="store_true", help="only the paper-profile cost per geometry")
    ap.add_argument("--cluster-cores", type=int, default=64)
    args = ap.parse_args()
    if args.integration:
        return integration(args)
    if args.paper_cost:
        return paper_cost(args)

    import jax
    import jax.numpy as jnp

    f64 = not args.float32
    jax.config.update("jax_enable_x64", f64)
    from leeway.cfd.finite_volume import FlowConditions
    from leeway.cfd.geometry import Shape
    from leeway.cfd.mesh import MeshSpec, generate_mesh, read_mesh

    dtype = jnp.float64 if f64 else jnp.float32
    cond = FlowConditions(100.0, 0.2)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes:
            hw, hn, hk, hf = MESHES[size]
            msh = generate_mesh(Shape("circle"), Path(tmp) / f"{size}.msh",
                                MeshSpec(h_wall=hw, h_near=hn, h_wake=hk, h_far=hf))
            for order in ("gmsh", "rcm"):
                rows.append(residual_row(read_mesh(msh, renumber=order == "rcm"), size, order, cond,
                                         dtype, f64))
                print(f"  {size} ({order} order): {rows[-1]['cells']} cells done", file=sys.stderr, flush=True)

    prec = "float64" if f64 else "float32"
    print(f"\nFinite-volume residual, {prec}, {os.cpu_count()} CPU cores, jax {jax.__version__}")
    print(f"{'mesh':>5} {'order':>5} {'cells':>7} {'jax res/s':>10} {'numpy res/s':>12} {'ratio':>7} "
          f"{'ns/cell/RK stage':>17} {'rcm/gmsh':>9}")
    for r in rows:
        base = next(b for b in rows if b["mesh"] == r["mesh"] and b["order"] == "gmsh")
        r["jax_speedup_vs_gmsh_order"] = r["jax_residuals_per_s"] / base["jax_residuals_per_s"]
        print(f"{r['mesh']:>5} {r['order']:>5} {r['cells']:>7} {r['jax_residuals_per_s']:>10.1f} "
              f"{r['numpy_residuals_per_s']:>12.1f} {r['speedup_vs_numpy']:>6.1f}x "
              f"{r['ns_per_cell_per_rk_stage']:>17.0f} {r['jax_speedup_vs_gmsh_order']:>8.2f}x")
    if args.json:
        args.json.write_text(json.dumps({"precision": prec, "cpu_count": os.cpu_count(),
                                         "jax_version": jax.__version__, "rows": rows}, indent=2) + "\n")
    return 0


def residual_row(fv, size, order, cond, dtype, f64) -> dict:
    """Residual evaluations per second (jitted scan; numpy), and ns per cell per SSP-RK3 stage."""
    import jax
    import jax.numpy as jnp

    from leeway.cfd.finite_volume import make_residual, mesh_arrays
    from leeway.cfd.solver import _stepper, initial_state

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
    return {"mesh": size, "order": order, "cells": n, "jax_residuals_per_s": 1 / t_jax,
            "numpy_residuals_per_s": 1 / t_np, "speedup_vs_numpy": t_np / t_jax,
            "ns_per_cell_per_rk_stage": ns_stage, "numpy_ns_per_cell_per_residual": t_np / n * 1e9}


def _period(t, cl) -> float:
    """Mean period of C_L from its upward zero crossings (about its mean), linearly interpolated."""
    c = cl - cl.mean()
    i = np.flatnonzero((c[:-1] < 0) & (c[1:] >= 0))
    tc = t[i] - c[i] * (t[i + 1] - t[i]) / (c[i + 1] - c[i])
    return float(np.diff(tc).mean()) if tc.size >= 2 else float("nan")


def integration(args) -> int:
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    from leeway.cfd.case import mesh_spec
    from leeway.cfd.finite_volume import FlowConditions, make_residual, mesh_arrays, spectral_dt
    from leeway.cfd.geometry import Shape
    from leeway.cfd.implicit import bdf2
    from leeway.cfd.mesh import generate_mesh, read_mesh
    from leeway.cfd.solver import _stepper, initial_state
    from leeway.params import load_params

    p = load_params()
    v = p.cfd_validate
    spec = mesh_spec(p.cfd.model_copy(update={"mesh": p.cfd.mesh.model_copy(
        update={"h_wall": v.h_wall, "h_near": v.h_near, "h_wake": v.h_wake})}))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        fv = read_mesh(generate_mesh(Shape("circle"), Path(tmp) / "validation.msh", spec))
    for mach in args.machs:
        cond = FlowConditions(100.0, mach)
        ma = mesh_arrays(fv)
        res = make_residual(ma, cond, p.cfd.limiter_k)
        scale = np.array([1.0, 1.0, 1.0, cond.p_inf / 0.4 + 0.5])
        u0 = np.asarray(initial_state(fv, cond, 0.3, jnp.float64))
        print(f"  Mach {mach}: implicit spin-up to t* = {args.spinup:g} ...", file=sys.stderr, flush=True)
        *_, u_dev, _, _ = bdf2(res, u0, fv, scale, p.cfd.dt, args.spinup, newton_tol=p.cfd.newton_tol)
        # implicit over the window, and over 1 t* from the same state: each call compiles the Jacobian
        # for the mesh and forms its first factorisation (one-off costs of a run); the difference of
        # the two is the marginal cost per t*, the figure that decides a 1000 t* run
        c0 = time.process_time()
        bdf2(res, u_dev, fv, scale, p.cfd.dt, 1.0, newton_tol=p.cfd.newton_tol)
        cpu_one = time.process_time() - c0
        c0 = time.process_time()
        ts, fs, its, _, st, _ = bdf2(res, u_dev, fv, scale, p.cfd.dt, args.window, newton_tol=p.cfd.newton_tol)
        cpu_whole = time.process_time() - c0
        cpu_imp = (cpu_whole - cpu_one) * args.window / (args.window - 1.0)
        # explicit over the same window from the same state, global stable step, jitted chunks
        step = _stepper(res, ma, cond, p.cfd.cfl, local=False)

        @jax.jit
        def chunk(u, t):
            (u, t), out = jax.lax.scan(step, (u, t), None, length=200)
            return u, t, out

        u, t = jnp.asarray(u_dev), jnp.asarray(0.0)
        chunk(u, t)[0].block_until_ready()       # compile outside the timing, in the explicit solver's favour
        dt_ex = float(jnp.min(spectral_dt(u, ma, cond, p.cfd.cfl)))
        c0 = time.process_time()
        te, fe = [], []
        while float(t) < args.window:
            u, t, (tt, ff, _) = chunk(u, t)
            te.append(np.asarray(tt))
            fe.append(np.asarray(ff))
        cpu_exp = time.process_time() - c0
        te, fe = np.concatenate(te), 2.0 * np.concatenate(fe)
        keep = te <= args.window
        te, fe = te[keep], fe[keep]
        fi = 2.0 * fs
        row = {"mach": mach, "cells": fv.n_cells, "window_t_star": args.window, "dt_implicit": p.cfd.dt,
               "dt_explicit": dt_ex, "cpu_s_per_t_star_implicit": cpu_imp / args.window,
               "cpu_s_per_t_star_explicit": cpu_exp / args.window, "ratio": cpu_exp / cpu_imp,
               "newton_per_step": float(its.mean()), "jacobians": st.jacobians,
               "cd_mean_implicit": float(fi[:, 0].mean()), "cd_mean_explicit": float(fe[:, 0].mean()),
               "cl_period_implicit": _period(ts, fi[:, 1]), "cl_period_explicit": _period(te, fe[:, 1]),
               "cpu_s_implicit_one_off": cpu_whole - cpu_imp,
               "cl_max_diff_over_amplitude": float(np.abs(fi[:, 1] - np.interp(ts, te, fe[:, 1])).max()
                                                   / (0.5 * np.ptp(fe[:, 1])))}
        row["cd_mean_diff_pct"] = 100 * (row["cd_mean_implicit"] / row["cd_mean_explicit"] - 1)
        row["period_diff_pct"] = 100 * (row["cl_period_implicit"] / row["cl_period_explicit"] - 1)
        rows.append(row)
    print(f"\nTime integration, cylinder Re 100, validation mesh ({fv.n_cells} cells), {args.window:g} t* from "
          f"the same developed state, {os.cpu_count()} CPU cores, jax {jax.__version__}")
    print(f"{'Mach':>5} {'dt expl':>9} {'dt impl':>8} {'CPU s/t* expl':>14} {'CPU s/t* impl':>14} {'ratio':>7} "
          f"{'Newton/step':>11} {'C_D diff':>9} {'max dC_L/amp':>12} {'impl one-off':>12}")
    for r in rows:
        print(f"{r['mach']:>5} {r['dt_explicit']:>9.2e} {r['dt_implicit']:>8.3f} {r['cpu_s_per_t_star_explicit']:>14.2f} "
              f"{r['cpu_s_per_t_star_implicit']:>14.2f} {r['ratio']:>6.1f}x {r['newton_per_step']:>11.2f} "
              f"{r['cd_mean_diff_pct']:>+8.2f}% {100 * r['cl_max_diff_over_amplitude']:>11.2f}% "
              f"{r['cpu_s_implicit_one_off']:>10.1f} s")
    print("CPU s/t* impl: marginal (a run over the window minus one over 1 t*, so without the one-off "
          "compilation and first factorisation, shown apart); explicit compiled before timing. CPU seconds "
          "count both cores' threads.")
    if args.json:
        args.json.write_text(json.dumps({"benchmark": "time integration", "cpu_count": os.cpu_count(),
                                         "jax_version": jax.__version__, "rows": rows}, indent=2) + "\n")
    return 0


def paper_cost(args) -> int:
    import jax
    import jax.numpy as jnp
    import yaml

    jax.config.update("jax_enable_x64", True)
    from leeway.cfd.case import mesh_spec
    from leeway.cfd.finite_volume import FlowConditions, make_residual, mesh_arrays
    from leeway.cfd.geometry import Shape
    from leeway.cfd.implicit import bdf2
    from leeway.cfd.mesh import generate_mesh, read_mesh
    from leeway.cfd.solver import initial_state
    from leeway.params import Params
    from leeway.profiles import apply_profile

    root = Path(__file__).resolve().parents[1]
    merged = apply_profile(yaml.safe_load((root / "params.yaml").read_text()),
                           yaml.safe_load((root / "profiles/paper.yaml").read_text()), "paper")
    p = Params.model_validate(merged)
    shape = Shape("ellipse", 1.0, 30.0, 0.5)          # a typical label geometry, c = 1
    re = p.cfd_label.reynolds * shape.size
    with tempfile.TemporaryDirectory() as tmp:
        fv = read_mesh(generate_mesh(shape, Path(tmp) / "paper.msh", mesh_spec(p.cfd)))
    cond = FlowConditions(re, p.cfd.mach)
    res = make_residual(mesh_arrays(fv), cond, p.cfd.limiter_k)
    scale = np.array([1.0, 1.0, 1.0, cond.p_inf / 0.4 + 0.5])
    u0 = np.asarray(initial_state(fv, cond, 0.3, jnp.float64))
    c0 = time.process_time()
    *_, u, _, _ = bdf2(res, u0, fv, scale, p.cfd.dt, args.spinup, newton_tol=p.cfd.newton_tol)
    c_spin = time.process_time() - c0
    c0 = time.process_time()     # marginal cost: a run over the window minus one over 1 t* (compile apart)
    bdf2(res, u, fv, scale, p.cfd.dt, 1.0, newton_tol=p.cfd.newton_tol)
    c_one = time.process_time() - c0
    c0 = time.process_time()
    *_, st, _ = bdf2(res, u, fv, scale, p.cfd.dt, args.window, newton_tol=p.cfd.newton_tol)
    per_t = (time.process_time() - c0 - c_one) / (args.window - 1.0)
    per_geo = c_spin + per_t * (p.cfd.t_end - args.spinup)
    n = p.geometries.n
    cores = os.cpu_count() or 1
    row = {"cells": fv.n_cells, "mach": p.cfd.mach, "reynolds": re, "dt": p.cfd.dt, "t_end": p.cfd.t_end,
           "cpu_s_per_t_star": per_t, "spinup_cpu_s": c_spin, "cpu_h_per_geometry": per_geo / 3600,
           "geometries": n, "hours_this_machine": n * per_geo / 3600 / cores,
           "hours_on_cluster": n * per_geo / 3600 / args.cluster_cores, "cluster_cores": args.cluster_cores,
           "jacobians_in_window": st.jacobians}
    print(f"\nPaper-profile label case: {shape.family} at {shape.angle_deg:g} deg, Re {re:g}, Mach {p.cfd.mach}, "
          f"{fv.n_cells} cells, BDF2 dt = {p.cfd.dt} t*")
    print(f"  {per_t:.2f} CPU s per t* (measured over {args.window:g} t* after {args.spinup:g} t* of spin-up)")
    print(f"  {row['cpu_h_per_geometry']:.2f} CPU h per geometry to t/t* = {p.cfd.t_end:g}")
    print(f"  {n} geometries: {row['hours_this_machine']:.1f} h on this machine ({cores} cores), "
          f"{row['hours_on_cluster']:.1f} h on a {args.cluster_cores}-core Dask cluster")
    if args.json:
        args.json.write_text(json.dumps({"benchmark": "paper-profile cost", "rows": [row]}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
