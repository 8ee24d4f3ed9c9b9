"""Time integration of the finite-volume residual.

``scheme="implicit"`` (the default, :mod:`leeway.cfd.implicit`): BDF2 with Newton at the fixed
step ``dt`` (paper: 0.05 t*) for unsteady runs, pseudo-transient continuation with Newton for
steady ones, converged to a residual drop of ``tol``.

``scheme="explicit"`` (the reference): SSP-RK3 (Shu & Osher) inside ``lax.scan``.  Unsteady
runs use the global stable time step (recomputed every step from the state, never guessed);
steady runs (``steady=True``, for Re below vortex shedding) use local time stepping
and stop when the density residual has fallen by ``tol``.  The loop runs in jitted chunks of
``chunk`` steps; between chunks the host checks for NaN/Inf (a diverged run raises
:class:`DivergenceError`) and advances the progress bar.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from leeway.cfd.finite_volume import (
    FlowConditions,
    conservative,
    freestream,
    make_residual,
    mesh_arrays,
    primitive,
    spectral_dt,
)
from leeway.cfd.mesh import FVMesh
from leeway.errors import DivergenceError, Float64Error
from leeway.params import Cfd

_CFD = Cfd()


@dataclass(frozen=True)
class SolverSettings:
    # defaults are params.yaml's cfd section (leeway.cfd.case.solver_settings builds it from params)
    mach: float = _CFD.mach
    scheme: str = _CFD.scheme                 # implicit | explicit
    dt: float = _CFD.dt                       # implicit: time step in t*
    newton_tol: float = _CFD.newton_tol
    newton_max: int = _CFD.newton_max
    ptc_cfl0: float = _CFD.ptc_cfl0
    ptc_max_steps: int = _CFD.ptc_max_steps
    cfl: float = _CFD.cfl
    t_end: float = _CFD.t_end                 # unsteady: end time in t*
    t_avg_start: float = _CFD.t_avg_start     # unsteady: start of the averaging window in t*
    steady: bool = False
    max_iters: int = _CFD.steady_max_iters    # steady: iteration cap
    tol: float = _CFD.steady_tol              # steady: residual drop
    force_tol: float = _CFD.steady_force_tol  # steady: largest change of the block-averaged C_D, C_L
    block: int = 2000               # steady: iterations per averaging block
    chunk: int = 200
    float64: bool = _CFD.float64
    limiter_k: float = _CFD.limiter_k
    low_mach: bool = True
    perturbation: float = 0.3       # unsteady: initial transverse velocity bump in the wake


@dataclass
class History:
    t: np.ndarray
    cd: np.ndarray
    cl: np.ndarray
    residual: np.ndarray
    steps: int
    converged: bool
    wall_s: float
    state: np.ndarray = field(repr=False)
    newton: np.ndarray | None = None     # implicit: Newton iterations per step (steady: None)
    jacobians: int = 0                   # implicit: Jacobians formed and factorised
    stalled: int = 0                     # implicit: steps whose Newton update stalled near the tolerance
    limiter_frozen_at: int = -1          # implicit steady: pseudo-step the limiter was frozen at (-1: never)


def _stepper(residual, mesh, cond, cfl: float, local: bool):
    def step(carry, _):
        u, t = carry
        dt_cell = spectral_dt(u, mesh, cond, cfl)
        dt = dt_cell if local else jnp.min(dt_cell)
        r0, force = residual(u)
        u1 = u + dt * r0
        r1, _ = residual(u1)
        u2 = 0.75 * u + 0.25 * (u1 + dt * r1)
        r2, _ = residual(u2)
        u3 = u / 3.0 + 2.0 / 3.0 * (u2 + dt * r2)
        t_next = t + (1.0 if local else dt)
        return (u3, t_next), (t, force, jnp.sqrt(jnp.mean(r0[0] ** 2)))
    return step


def initial_state(fv: FVMesh, cond: FlowConditions, perturbation: float, dtype):
    u = freestream(fv.n_cells, cond, dtype)
    if perturbation:
        x, y = fv.centroid[:, 0], fv.centroid[:, 1]
        bump = perturbation * np.exp(-((x - 1.5) ** 2 + (y - 0.25) ** 2) / 0.5)
        w = primitive(u).at[2].add(jnp.asarray(bump, dtype))
        u = conservative(w)
    return u


def run(fv: FVMesh, reynolds: float, s: SolverSettings, progress=None, label: str = "case") -> History:
    """Integrate from the free stream; returns the force history (Cd, Cl per step)."""
    if s.float64 and not jax.config.jax_enable_x64:
        raise Float64Error(f"{label}: the solver settings ask for float64 (cfd.float64) but JAX runs in float32; "
                           "the entry point enables it: `with jax.enable_x64(True):` around the solve")
    dtype = jnp.float64 if s.float64 else jnp.float32
    cond = FlowConditions(reynolds, s.mach)
    mesh = mesh_arrays(fv, dtype)
    residual = make_residual(mesh, cond, s.limiter_k, s.low_mach)
    if s.scheme == "implicit":
        return _run_implicit(fv, mesh, cond, residual, s, dtype, progress, label)
    if s.scheme != "explicit":
        raise ValueError(f"{label}: unknown time scheme {s.scheme!r}; expected implicit or explicit")
    step = _stepper(residual, mesh, cond, s.cfl, local=s.steady)

    @jax.jit
    def chunk(u, t):
        (u, t), out = jax.lax.scan(step, (u, t), None, length=s.chunk)
        return u, t, out

    u = initial_state(fv, cond, 0.0 if s.steady else s.perturbation, dtype)
    t = jnp.asarray(0.0, dtype)
    ts, fs, rs = [], [], []
    steps, converged = 0, False
    t0 = time.perf_counter()
    target = s.max_iters if s.steady else s.t_end
    r_ref = None
    while True:
        u, t, (tt, ff, rr) = chunk(u, t)
        steps += s.chunk
        ff, rr = np.asarray(ff), np.asarray(rr)
        if not (np.isfinite(ff).all() and np.isfinite(rr).all() and bool(jnp.isfinite(u).all())):
            raise DivergenceError(f"{label}: the solution diverged (NaN/Inf) by step {steps}, "
                                  f"t/t* = {float(t):.2f}; reduce cfl or refine the mesh")
        rho_min = float(u[0].min())
        if rho_min <= 0:
            raise DivergenceError(f"{label}: negative density {rho_min:.3g} at step {steps}")
        ts.append(np.asarray(tt))
        fs.append(ff)
        rs.append(rr)
        done = float(t)
        if progress is not None:
            progress(min(done, target), target)
        if s.steady:
            r_ref = r_ref if r_ref is not None else float(rr[:10].max())
            # the forces of a steady solve can settle through a slowly decaying oscillation:
            # compare the means of the last two blocks of iterations, not two snapshots
            settled = False
            if steps >= 2 * s.block:
                f_all = np.concatenate(fs)
                m1 = f_all[-s.block:].mean(axis=0)
                m0 = f_all[-2 * s.block:-s.block].mean(axis=0)
                settled = 2.0 * float(np.abs(m1 - m0).max()) < s.force_tol
            if float(rr[-1]) < s.tol * r_ref or settled:
                converged = True
                break
            if steps >= s.max_iters:
                break
        elif done >= s.t_end:
            converged = True
            break
    f = np.concatenate(fs)
    return History(np.concatenate(ts), 2.0 * f[:, 0], 2.0 * f[:, 1], np.concatenate(rs), steps,
                   converged, time.perf_counter() - t0, np.asarray(u))


def _run_implicit(fv, mesh, cond, residual, s: SolverSettings, dtype, progress, label) -> History:
    from leeway.cfd.implicit import bdf2, ptc

    t0 = time.perf_counter()
    u0 = np.asarray(initial_state(fv, cond, 0.0 if s.steady else s.perturbation, dtype))
    if s.steady:
        rs, fs, converged, u, stats, frozen_at = ptc(residual, u0, fv, mesh, cond, cfl0=s.ptc_cfl0, tol=s.tol,
                                          force_tol=s.force_tol, max_iters=s.ptc_max_steps,
                                          progress=progress, label=label)
        if not converged:
            hist = ", ".join(f"{r / rs[0]:.1e}" for r in rs[:: max(1, len(rs) // 12)])
            raise DivergenceError(
                f"{label}: the steady solve did not converge in {s.ptc_max_steps} pseudo-steps (cfd.ptc_max_steps): "
                f"residual drop {rs[-1] / rs[0]:.2e} of {s.tol:g} required; history {hist}")
        return History(np.arange(len(rs), dtype=float), 2.0 * fs[:, 0], 2.0 * fs[:, 1], rs, len(rs) - 1,
                       True, time.perf_counter() - t0, u, None, stats.jacobians, 0, frozen_at)
    e_inf = cond.p_inf / (1.4 - 1.0) + 0.5
    ts, fs, its, u, stats, _ = bdf2(residual, u0, fv, np.array([1.0, 1.0, 1.0, e_inf]), s.dt, s.t_end,
                                    newton_tol=s.newton_tol, newton_max=s.newton_max, progress=progress,
                                    label=label)
    return History(ts, 2.0 * fs[:, 0], 2.0 * fs[:, 1], np.r_[0, its].astype(float), len(its), True,
                   time.perf_counter() - t0, u, its, stats.jacobians, stats.stalled)
