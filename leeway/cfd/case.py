"""One CFD case: mesh a shape, solve, and summarise the forces as a self-describing dataset."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.cfd.forces import summarise
from leeway.cfd.geometry import CHARACTERISTIC_LENGTH, Shape
from leeway.cfd.mesh import MeshSpec, generate_mesh, read_mesh
from leeway.cfd.solver import SolverSettings, run
from leeway.params import Cfd


def mesh_spec(cfg: Cfd) -> MeshSpec:
    return MeshSpec(**cfg.mesh.model_dump())


def solver_settings(cfg: Cfd, reynolds: float) -> SolverSettings:
    steady = reynolds < cfg.steady_below_re
    return SolverSettings(mach=cfg.mach, scheme=cfg.scheme, dt=cfg.dt, newton_tol=cfg.newton_tol,
                          newton_max=cfg.newton_max, ptc_cfl0=cfg.ptc_cfl0, ptc_max_steps=cfg.ptc_max_steps,
                          cfl=cfg.cfl, t_end=cfg.t_end, t_avg_start=cfg.t_avg_start,
                          steady=steady, max_iters=cfg.steady_max_iters, tol=cfg.steady_tol,
                          force_tol=cfg.steady_force_tol,
                          float64=cfg.float64, limiter_k=cfg.limiter_k,
                          chunk=500)


def solve_case(shape: Shape, reynolds: float, cfg: Cfd, mesh_path: str | Path | None = None,
               progress=None) -> xr.Dataset:
    """Solve the flow past ``shape`` at ``reynolds`` (based on its characteristic length).

    Returns the C_D/C_L history and, as scalars, ``cd_mean``, ``cd_std``, ``cl_mean``,
    ``cl_std``, ``cl_amplitude``, ``strouhal``, ``converged`` and ``run_time_s``.  A steady
    case (Re < ``cfd.steady_below_re``) reports its converged coefficients (std 0, St 0).
    """
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        if mesh_path is None:
            mesh_path = generate_mesh(shape, Path(tmp) / "case.msh", mesh_spec(cfg))
        fv = read_mesh(mesh_path)
    s = solver_settings(cfg, reynolds)
    label = f"{shape.family} (size {shape.size:.3g}, angle {shape.angle_deg:.1f} deg) at Re {reynolds:.4g}"
    h = run(fv, reynolds, s, progress=progress, label=label)
    if s.steady and s.scheme == "implicit":   # converged to steady_tol: the final coefficients
        summary = dict(cd_mean=float(h.cd[-1]), cd_std=0.0, cl_mean=float(h.cl[-1]), cl_std=0.0,
                       cl_amplitude=0.0, strouhal=0.0)
        window = (float(h.t[-1]), float(h.t[-1]))
        time_name = "pseudo-step (pseudo-transient continuation with Newton)"
    elif s.steady:  # explicit: the mean (and remaining scatter) over the last block of iterations
        tail = min(len(h.cd), s.block)
        cd_t, cl_t = h.cd[-tail:], h.cl[-tail:]
        summary = dict(cd_mean=float(cd_t.mean()), cd_std=float(cd_t.std()), cl_mean=float(cl_t.mean()),
                       cl_std=float(cl_t.std()), cl_amplitude=0.0, strouhal=0.0)
        window = (float(h.t[-tail]), float(h.t[-1]))
        time_name = "pseudo-time iteration (local time stepping)"
    else:
        sm = summarise(h.t, h.cd, h.cl, s.t_avg_start, s.t_end)
        summary = dict(cd_mean=sm.cd_mean, cd_std=sm.cd_std, cl_mean=sm.cl_mean, cl_std=sm.cl_std,
                       cl_amplitude=sm.cl_amplitude, strouhal=sm.strouhal)
        window = sm.window
        time_name = "time t/t* (t* = c / u_inf)"
    stride = max(1, len(h.t) // 4000)  # keep the stored history to a few thousand samples
    scalar_doc = {
        "cd_mean": "time-averaged drag coefficient", "cd_std": "std of the drag coefficient",
        "cl_mean": "time-averaged lift coefficient", "cl_std": "std of the lift coefficient",
        "cl_amplitude": "half the peak-to-peak lift coefficient",
        "strouhal": "Strouhal number f c / u_inf of the lift (0: no oscillation)",
    }
    ds = xr.Dataset(
        {
            "cd": ("time", h.cd[::stride], {"units": "1", "long_name": "instantaneous drag coefficient"}),
            "cl": ("time", h.cl[::stride], {"units": "1", "long_name": "instantaneous lift coefficient"}),
            **{k: ((), v, {"units": "1", "long_name": scalar_doc[k]}) for k, v in summary.items()},
            "converged": ((), np.int8(h.converged),
                          {"units": "1", "long_name": "1 if the run reached t_end / the residual tolerance"}),
            "run_time_s": ((), time.perf_counter() - t0, {"units": "s", "long_name": "wall-clock time of the case"}),
            "n_cells": ((), np.int32(fv.n_cells), {"units": "1", "long_name": "number of mesh cells"}),
            "steps": ((), np.int32(h.steps), {"units": "1", "long_name": "time steps taken"}),
            "limiter_frozen_at": ((), np.int32(h.limiter_frozen_at),
                                  {"units": "1", "long_name": "pseudo-step at which the limiter was frozen (-1: never)"}),
            "jacobians": ((), np.int32(h.jacobians),
                          {"units": "1", "long_name": "Jacobians formed and factorised (implicit; 0: explicit)"}),
            "residual_drop": ((), float(h.residual[-1] / h.residual[0]) if s.steady else np.nan,
                              {"units": "1", "long_name": "final / initial RMS density residual (steady)",
                               "allow_nan": 1}),
        },
        coords={"time": ("time", h.t[::stride], {"units": "1", "long_name": time_name})},
        attrs={**{f"shape_{k}": v for k, v in shape.as_dict().items()}, "scheme": s.scheme,
               "characteristic_length": CHARACTERISTIC_LENGTH[shape.family],
               "reynolds": reynolds, "mach": s.mach, "steady": int(s.steady),
               "averaging_window": f"{window[0]:.6g} to {window[1]:.6g}"},
    )
    return ds
