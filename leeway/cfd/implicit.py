"""Implicit time integration of the finite-volume residual: BDF2 with Newton, and pseudo-transient
continuation (switched evolution relaxation) with Newton for steady flows.

The Jacobian dR/dU of the *full* second-order residual (reconstruction, limiter, Roe flux,
viscous flux, boundary ghosts) comes from JAX: the residual of a cell depends on the cells within
two faces of it, so columns whose cells are more than four faces apart never share a row and one
forward-mode JVP probes all of them at once (Curtis-Powell-Reid compression; a greedy distance-4
colouring of the cell graph gives ~20 colours on these triangle meshes, so ~80 JVPs per Jacobian).
The JVPs run batched inside one jitted call that also gathers the compressed columns into the
values of a fixed CSR pattern (unknowns cell-major, 4x4 blocks), so the host only hands the values
to SuperLU.

Unsteady (BDF2, the first step BDF1):
    G(U) = (3 U - 4 U^n + U^{n-1}) / (2 dt) - R(U) = 0
solved by Newton's method with the factorised iteration matrix 3/(2 dt) I - dR/dU kept across
iterations and steps while it still contracts (a chord iteration): a new Jacobian is formed and
factorised only when an iteration fails to reduce the update by ``contraction`` or a step has not
converged in ``newton_max`` iterations.

Steady (pseudo-transient continuation): each pseudo-step solves
    (V / dtau - dR/dU) dU = R(U),   dtau = CFL_k * local stable step,
    CFL_k = min(cfl_max, cfl_0 * (r_0 / r_k)^ser_exponent)       (SER, Mulder & van Leer 1985)
with a fresh Jacobian, so the iteration becomes Newton's method (quadratic convergence) as the
residual falls.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from leeway.cfd.finite_volume import FlowConditions, freestream, spectral_dt
from leeway.cfd.mesh import KIND, FVMesh
from leeway.errors import DivergenceError


def cell_graph(fv: FVMesh) -> sp.csr_matrix:
    """Cell adjacency with the diagonal, (N, N), pattern only."""
    n = fv.n_cells
    rows = np.repeat(np.arange(n), 3)
    cols = fv.cell_nbr.ravel()
    keep = cols < n   # ghosts (boundary faces) are functions of their cell, not unknowns
    a = sp.csr_matrix((np.ones(int(keep.sum())), (rows[keep], cols[keep])), shape=(n, n))
    a = (a + sp.identity(n, format="csr")).tocsr()
    a.data[:] = 1.0
    return a


def greedy_colouring(conflict: sp.csr_matrix) -> np.ndarray:
    """Smallest-free-colour greedy colouring of a symmetric conflict graph, in cell order."""
    n = conflict.shape[0]
    colour = np.full(n, -1, dtype=np.int64)
    indptr, indices = conflict.indptr, conflict.indices
    for i in range(n):
        used = colour[indices[indptr[i]:indptr[i + 1]]]
        used = used[used >= 0]
        taken = np.zeros(used.size + 1, dtype=bool)
        taken[used[used <= used.size]] = True
        colour[i] = int(np.argmin(taken))
    return colour


@dataclass
class JacobianPattern:
    """The CSR pattern of dR/dU (unknown cell*4 + variable) and how to fill it from JVPs."""

    n_cells: int
    colour: np.ndarray      # (N,) colour of every cell
    n_colours: int
    indptr: np.ndarray      # CSR of the (4N, 4N) matrix
    indices: np.ndarray
    seed: np.ndarray        # (nnz,) which compressed JVP holds the entry
    out_var: np.ndarray     # (nnz,) row variable
    out_cell: np.ndarray    # (nnz,) row cell
    diag: np.ndarray        # (4N,) position of each diagonal entry in the values


def jacobian_pattern(fv: FVMesh) -> JacobianPattern:
    n = fv.n_cells
    a = cell_graph(fv)
    dep = (a @ a).tocsr()                      # residual of row cell i depends on cells within 2 faces
    dep.data[:] = 1.0
    dep.sort_indices()
    colour = greedy_colouring((dep.T @ dep).tocsr())
    n_col = int(colour.max()) + 1
    coo = dep.tocoo()
    order = np.lexsort((coo.col, coo.row))
    ri, cj = coo.row[order].astype(np.int64), coo.col[order].astype(np.int64)
    # block (i, j) -> 16 entries (vr, vc); CSR order: row i*4+vr, then column j*4+vc
    counts = np.bincount(ri, minlength=n)                 # blocks per row cell
    start = np.r_[0, np.cumsum(counts)]
    blocks_of = [np.arange(start[i], start[i + 1]) for i in range(n)]
    entries_cell, entries_var, entries_col, entries_seed = [], [], [], []
    indptr = np.zeros(4 * n + 1, dtype=np.int64)
    for i in range(n):
        b = blocks_of[i]
        j = cj[b]
        for vr in range(4):
            cols = (j[:, None] * 4 + np.arange(4)[None, :]).ravel()
            seeds = (np.arange(4)[None, :] * n_col + colour[j][:, None]).ravel()
            entries_col.append(cols)
            entries_seed.append(seeds)
            entries_var.append(np.full(cols.size, vr))
            entries_cell.append(np.full(cols.size, i))
            indptr[i * 4 + vr + 1] = cols.size
    indptr = np.cumsum(indptr)
    indices = np.concatenate(entries_col)
    rows = np.repeat(np.arange(4 * n), np.diff(indptr))
    diag = np.flatnonzero(indices == rows)
    assert diag.size == 4 * n
    return JacobianPattern(n, colour, n_col, indptr, indices.astype(np.int32), np.concatenate(entries_seed),
                           np.concatenate(entries_var), np.concatenate(entries_cell), diag)


def make_iteration_matrix(rhs, pat: JacobianPattern, batch: int = 16):
    """Return jitted ``values(u, d)``: the CSR values of diag(d) - dR/dU at ``u`` (d: (4, N))."""
    n_col = pat.n_colours
    colour = jnp.asarray(pat.colour)
    seed_ix, var_ix, cell_ix = (jnp.asarray(a) for a in (pat.seed, pat.out_var, pat.out_cell))
    diag = jnp.asarray(pat.diag)
    var = jnp.arange(4)[:, None]

    @jax.jit
    def values(u, d):
        def probe(s):
            tangent = ((var == s // n_col) & (colour[None, :] == s % n_col)).astype(u.dtype)
            return jax.jvp(rhs, (u,), (tangent,))[1]
        compressed = jax.lax.map(probe, jnp.arange(4 * n_col), batch_size=batch)   # (S, 4, N)
        v = -compressed[seed_ix, var_ix, cell_ix]
        return v.at[diag].add(d.T.reshape(-1))
    return values


# ---------------------------------------------------------------- one compilation per mesh size
# Compiling the coloured-JVP Jacobian is ~10 s of XLA per mesh (a steady label case solves in
# ~12 s more): with the mesh's arrays as constants, every geometry compiles it anew.  Instead the
# mesh is padded to bucketed sizes and passed as an argument, so that the cases of a sweep whose
# meshes fall in the same buckets share one compilation (per worker process).  Padded cells and
# faces are inert: zero face lengths, zero gradient weights, no faces of their own.
# The cell count is rounded up to a multiple of CELL_QUANTUM and everything else follows from it
# (a triangle has <= 3 neighbours, so < 1.5 interior faces per cell and <= 10 cells within two
# faces: <= 160 Jacobian entries per cell), except the boundary faces and the colours, which
# vary little: the label sweep's meshes (3.9k-4.3k cells) fall in two buckets.
CELL_QUANTUM, BOUNDARY_QUANTUM, COLOUR_QUANTUM = 1024, 256, 8


def _up(n: int, q: int, extra: int = 0) -> int:
    return q * -(-(n + extra) // q)


def pad_mesh(mesh, n_cells: int, n_interior: int, n_boundary: int):
    """``mesh`` (:class:`MeshArrays`) with ``n_cells`` cells, ``n_interior`` interior and
    ``n_boundary`` boundary faces; the residual of the real cells is unchanged."""
    from leeway.cfd.finite_volume import MeshArrays

    m = {k: np.asarray(v) for k, v in mesh._asdict().items()}
    n, fi = m["area"].shape[0], m["slot_right"].shape[0]
    b = m["face_left"].shape[0] - fi
    assert n_cells > n and n_interior > fi and n_boundary >= b
    pc = n                                               # a padded cell: the padded faces' owner

    def cells_or_ghosts(a):                              # ghost n + k -> n_cells + k
        return np.where(a >= n, a - n + n_cells, a)

    def faces(a):                                        # boundary face fi + k -> n_interior + k
        return np.where(a >= fi, a - fi + n_interior, a)

    def slots(a):                                        # side * n + cell -> side * n_cells + cell
        return (a // n) * n_cells + a % n

    def per_face(a, fill_int, fill_bnd=None):
        fill_bnd = fill_int if fill_bnd is None else fill_bnd
        return np.concatenate([a[:fi], np.full(n_interior - fi, fill_int, a.dtype), a[fi:],
                               np.full(n_boundary - b, fill_bnd, a.dtype)])

    def per_cell(a, fill):                               # (N,) or (3, N)
        pad = np.full(a.shape[:-1] + (n_cells - n,), fill, a.dtype)
        return np.concatenate([a, pad], axis=-1)

    ghost_pad = n_cells + np.arange(b, n_boundary)
    face_right = np.concatenate([m["face_right"][:fi], np.full(n_interior - fi, pc, np.int32),
                                 cells_or_ghosts(m["face_right"][fi:]), ghost_pad.astype(np.int32)])
    pad_cells = np.arange(n, n_cells, dtype=np.int32)
    out = dict(
        area=per_cell(m["area"], 1.0), face_left=per_face(m["face_left"], pc), face_right=face_right,
        nx=per_face(m["nx"], 1.0), ny=per_face(m["ny"], 0.0), length=per_face(m["length"], 0.0),
        tx=per_face(m["tx"], 1.0), ty=per_face(m["ty"], 0.0), dist=per_face(m["dist"], 1.0),
        cell_faces=per_cell(faces(m["cell_faces"]), fi), cell_sign=per_cell(m["cell_sign"], 0.0),
        cell_nbr=np.concatenate([cells_or_ghosts(m["cell_nbr"]), np.broadcast_to(pad_cells, (3, n_cells - n))],
                                axis=1),
        lsq_x=per_cell(m["lsq_x"], 0.0), lsq_y=per_cell(m["lsq_y"], 0.0),
        rx=per_cell(m["rx"], 0.0), ry=per_cell(m["ry"], 0.0),
        slot_left=per_face(slots(m["slot_left"]), pc), slot_right=np.concatenate(
            [slots(m["slot_right"]), np.full(n_interior - fi, pc, np.int32)]),
        bkind=np.concatenate([m["bkind"], np.full(n_boundary - b, KIND["outlet"], m["bkind"].dtype)]),
        wall=np.concatenate([m["wall"], np.zeros(n_boundary - b, bool)]), h_cell=per_cell(m["h_cell"], 1.0))
    return MeshArrays(**{k: jnp.asarray(np.ascontiguousarray(v)) for k, v in out.items()})


@functools.partial(jax.jit, static_argnames=("n_col", "limiter_k", "low_mach", "second_order", "batch"))
def _padded_values(u, phi, mesh, reynolds, mach, colour, seed_ix, var_ix, cell_ix, *, n_col, limiter_k,
                   low_mach, second_order, batch):
    from leeway.cfd.finite_volume import make_residual

    res = make_residual(mesh, FlowConditions(reynolds, mach), limiter_k, low_mach, second_order)
    var = jnp.arange(4)[:, None]

    def probe(s):
        tangent = ((var == s // n_col) & (colour[None, :] == s % n_col)).astype(u.dtype)
        return jax.jvp(lambda x: res(x, phi)[0], (u,), (tangent,))[1]
    compressed = jax.lax.map(probe, jnp.arange(4 * n_col), batch_size=batch)   # (S, 4, N)
    return -compressed[seed_ix, var_ix, cell_ix]


def iteration_matrix(residual, pat: JacobianPattern, phi=None, batch: int = 16):
    """``values(u, d)`` as :func:`make_iteration_matrix` for ``residual(u, phi)[0]``, on the mesh
    padded to bucketed sizes: one XLA compilation serves every mesh in the same buckets."""
    mesh, cond, limiter_k, low_mach, second_order = residual.spec
    n, fi = mesh.area.shape[0], mesh.slot_right.shape[0]
    b = mesh.face_left.shape[0] - fi
    n_p = _up(n, CELL_QUANTUM, 1)
    fi_p, b_p, nnz_p = 3 * n_p // 2, _up(b, BOUNDARY_QUANTUM), 160 * n_p
    n_col = _up(pat.n_colours, COLOUR_QUANTUM)
    padded = pad_mesh(mesh, n_p, fi_p, b_p)
    nnz = pat.seed.size
    fill = lambda a: jnp.asarray(np.concatenate([a, np.zeros(nnz_p - nnz, a.dtype)]).astype(np.int32))
    seed = (pat.seed // pat.n_colours) * n_col + pat.seed % pat.n_colours
    idx = (fill(seed), fill(pat.out_var), fill(pat.out_cell))
    colour = jnp.asarray(np.r_[pat.colour, np.full(n_p - n, -1)].astype(np.int32))
    free = np.asarray(freestream(1, cond, mesh.area.dtype, np))[:, 0]
    pad_u = np.broadcast_to(free[:, None], (4, n_p - n))
    phi_p = None if phi is None else jnp.asarray(np.concatenate([np.asarray(phi), np.ones((4, n_p - n))], axis=1))
    re, mach = jnp.asarray(cond.reynolds, mesh.area.dtype), jnp.asarray(cond.mach, mesh.area.dtype)
    diag = pat.diag

    def values(u, d):
        u_p = jnp.asarray(np.concatenate([np.asarray(u), pad_u], axis=1))
        v = np.array(_padded_values(u_p, phi_p, padded, re, mach, colour, *idx, n_col=n_col, limiter_k=limiter_k,
                                    low_mach=low_mach, second_order=second_order, batch=batch)[:nnz])
        v[diag] += np.asarray(d).T.reshape(-1)
        return v
    return values


PIVOT_THRESHOLD = 0.0
# The iteration matrix is factorised in float32: half the memory traffic of the triangular solves that
# dominate a Newton iteration, while the nonlinear residual stays float64, so the converged state is
# float64-accurate (measured on the cylinder at Re 100: C_D identical to 8 digits, 11 % faster).
LU_DTYPE = np.float32
STALL_FACTOR = 30.0


def factorise(pat: JacobianPattern, vals) -> spla.SuperLU:
    m = sp.csr_matrix((np.asarray(vals, dtype=LU_DTYPE), pat.indices, pat.indptr), shape=(4 * pat.n_cells,) * 2)
    # structurally symmetric: minimum degree on A + A^T with diagonal pivots (a third of the fill and
    # a quarter of the time of the default COLAMD with partial pivoting on these matrices)
    return spla.splu(m.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=PIVOT_THRESHOLD,
                     options={"SymmetricMode": True})


def solve(lu: spla.SuperLU, b: np.ndarray) -> np.ndarray:
    return lu.solve(b.astype(LU_DTYPE)).astype(np.float64)


def _to_vec(x) -> np.ndarray:        # (4, N) -> cell-major (4N,)
    return np.asarray(x).T.reshape(-1)


def _from_vec(v: np.ndarray, n: int) -> np.ndarray:
    return v.reshape(n, 4).T


@dataclass
class ImplicitStats:
    jacobians: int = 0
    newton_iterations: int = 0
    jacobian_s: float = 0.0
    factor_s: float = 0.0
    solve_s: float = 0.0
    residual_s: float = 0.0
    stalled: int = 0          # steps whose Newton update stalled within STALL_FACTOR of the tolerance


def bdf2(residual, u0, fv: FVMesh, scale: np.ndarray, dt: float, t_end: float, *, newton_tol: float = 1e-6,
         newton_max: int = 20, contraction: float = 0.3, progress=None, label: str = "case",
         chunk_time: float = 1.0):
    """Integrate ``dU/dt = R(U)`` from ``u0`` to ``t_end`` by BDF2 at the fixed step ``dt``.

    ``residual(u) -> (R, wall force)``; ``scale`` (4,) is the size of each conservative variable,
    the Newton update is converged when ``max |dU / scale| < newton_tol``.  Returns the times, the
    wall forces at them, the Newton iterations per step, the final state and :class:`ImplicitStats`.
    """
    n = fv.n_cells
    pat = jacobian_pattern(fv)
    values = iteration_matrix(residual, pat)
    res_force = jax.jit(residual)
    inv_scale = np.tile(1.0 / np.asarray(scale, dtype=float), n)
    stats = ImplicitStats()
    n_steps = max(1, int(round(t_end / dt)))
    u_prev = None
    u = np.asarray(u0)
    lu, lu_a0 = None, None
    ts, fs, its = [0.0], [np.asarray(res_force(jnp.asarray(u))[1])], []
    t0 = time.perf_counter()

    def refresh(state, a0):
        nonlocal lu, lu_a0
        tj = time.perf_counter()
        vals = values(jnp.asarray(state), jnp.full((4, n), a0, dtype=state.dtype))
        tf = time.perf_counter()
        lu, lu_a0 = factorise(pat, vals), a0
        stats.jacobian_s += tf - tj
        stats.factor_s += time.perf_counter() - tf
        stats.jacobians += 1

    for step in range(1, n_steps + 1):
        if u_prev is None:   # BDF1 start
            a0, rest = 1.0 / dt, -u / dt
        else:
            a0, rest = 1.5 / dt, (-2.0 * u + 0.5 * u_prev) / dt
        if lu is None or lu_a0 != a0:
            refresh(u, a0)
        x = u.copy()
        last, converged, k, fresh = np.inf, False, 0, False
        while k < newton_max:
            tr = time.perf_counter()
            r, force = res_force(jnp.asarray(x))
            g = a0 * x + rest - np.asarray(r)
            stats.residual_s += time.perf_counter() - tr
            ts_ = time.perf_counter()
            dx = solve(lu, -_to_vec(g))
            stats.solve_s += time.perf_counter() - ts_
            size = float(np.max(np.abs(dx * inv_scale)))
            if not np.isfinite(size):
                raise DivergenceError(f"{label}: the Newton iteration diverged (NaN/Inf) at step {step}, "
                                      f"t/t* = {step * dt:.3f}; reduce cfd.dt or refine the mesh")
            if size > contraction * last and not fresh:   # the old matrix no longer contracts: renew it
                refresh(x, a0)
                fresh, last = True, np.inf
                continue
            x = x + _from_vec(dx, n)
            k += 1
            stats.newton_iterations += 1
            if size < newton_tol:
                converged = True
                break
            last, fresh = size, False
        if not converged and size < STALL_FACTOR * newton_tol:
            # the update stalls just above the tolerance where the limiter switches between
            # iterations (a non-differentiable point): the step is kept and counted
            stats.stalled += 1
            converged = True
        if not converged:
            raise DivergenceError(f"{label}: Newton did not converge in {newton_max} iterations at step "
                                  f"{step} (t/t* = {step * dt:.3f}, last update {size:.3g} > {newton_tol:g}); "
                                  "reduce cfd.dt")
        if float(x[0].min()) <= 0:
            raise DivergenceError(f"{label}: negative density {float(x[0].min()):.3g} at step {step}")
        u_prev, u = u, x
        its.append(k)
        ts.append(step * dt)
        fs.append(np.asarray(force))   # at the last Newton iterate but one: within newton_tol of the step's
        if progress is not None and (step % max(1, int(round(chunk_time / dt))) == 0 or step == n_steps):
            progress(step * dt, n_steps * dt)
    return np.asarray(ts), np.asarray(fs), np.asarray(its), u, stats, time.perf_counter() - t0


def ptc(residual, u0, fv: FVMesh, mesh, cond: FlowConditions, *, cfl0: float = 10.0, cfl_max: float = 1e10,
        ser_exponent: float = 1.0, tol: float = 1e-8, force_tol: float = 1e-6, max_iters: int = 150,
        freeze_below: float = 1e-4, stall_steps: int = 4, progress=None, label: str = "case"):
    """Steady state by pseudo-transient continuation with Newton (SER CFL growth).

    Converged when the RMS density residual has fallen by ``tol`` *and* C_D, C_L changed by less
    than ``force_tol`` over the last pseudo-step.  Venkatakrishnan's limiter is piecewise smooth:
    where it switches between iterations Newton can stall (seen at a residual drop of ~1e-7 on
    coarse meshes).  When the drop is already below ``freeze_below`` and has not halved in
    ``stall_steps`` pseudo-steps, the limiter is frozen at its current value (the usual practice of
    implicit solvers) and Newton goes on with a smooth residual; the returned ``frozen_at`` says at
    which pseudo-step (-1: never).  Returns (residual history, force history, converged, final
    state, stats, frozen_at)."""
    n = fv.n_cells
    pat = jacobian_pattern(fv)
    local_dt = jax.jit(lambda u: spectral_dt(u, mesh, cond, 1.0))
    limiter = jax.jit(residual.limiter)
    stats = ImplicitStats()

    def compile_for(phi):
        return iteration_matrix(residual, pat, phi), jax.jit(lambda u: residual(u, phi))

    values, res_force = compile_for(None)
    u = np.asarray(u0)
    rs, fs = [], []
    r0, converged, frozen_at = None, False, -1
    for it in range(max_iters):
        r, force = res_force(jnp.asarray(u))
        r = np.asarray(r)
        rn = float(np.sqrt(np.mean(r[0] ** 2)))
        if not np.isfinite(rn):
            raise DivergenceError(f"{label}: the steady solve diverged (NaN/Inf) at pseudo-step {it}")
        r0 = rn if r0 is None else r0
        rs.append(rn)
        fs.append(np.asarray(force))
        if progress is not None:
            progress(min(it, max_iters), max_iters)
        if it > 0 and rn <= tol * r0 and 2.0 * float(np.abs(fs[-1] - fs[-2]).max()) < force_tol:
            converged = True
            break
        if (frozen_at < 0 and it >= stall_steps and rn < freeze_below * r0
                and rn > 0.5 * rs[-1 - stall_steps]):
            frozen_at = it
            phi = limiter(jnp.asarray(u))
            values, res_force = compile_for(phi)
            r, _ = res_force(jnp.asarray(u))
            r = np.asarray(r)
        cfl = min(cfl_max, cfl0 * (r0 / max(rn, 1e-300)) ** ser_exponent)
        d = 1.0 / (cfl * np.asarray(local_dt(jnp.asarray(u))))
        tj = time.perf_counter()
        vals = values(jnp.asarray(u), jnp.asarray(np.broadcast_to(d, (4, n)), dtype=u.dtype))
        tf = time.perf_counter()
        lu = factorise(pat, vals)
        stats.factor_s += time.perf_counter() - tf
        stats.jacobian_s += tf - tj
        stats.jacobians += 1
        ts_ = time.perf_counter()
        du = solve(lu, _to_vec(r))
        stats.solve_s += time.perf_counter() - ts_
        stats.newton_iterations += 1
        u = u + _from_vec(du, n)
        if float(u[0].min()) <= 0:
            raise DivergenceError(f"{label}: negative density {float(u[0].min()):.3g} at pseudo-step {it} "
                                  f"(CFL {cfl:.3g}); lower cfd.ptc_cfl0")
    return np.asarray(rs), np.asarray(fs), converged, u, stats, frozen_at
