"""Cell-centred finite-volume discretisation of the 2-D compressible Navier-Stokes equations
(paper §II-B.1: du/dt + div(F(u) - F_v(u, grad u)) = 0), in JAX.

Non-dimensionalisation: free-stream density 1, velocity (1, 0), the body's characteristic
length 1, so t* = 1, p_inf = 1 / (gamma M^2) and mu = 1 / Re.

Space, second order: least-squares gradients of the primitive variables (rho, u, v, p),
limited by Venkatakrishnan's limiter, reconstruct both sides of every face; the convective
flux is Roe's approximate Riemann solver with Harten's entropy fix and Thornber's low-Mach
correction of the reconstructed velocity jump (plain Roe over-dissipates at M ~ 0.1); the
viscous flux uses the average of the two cell gradients corrected along the line joining
the cell centres (the usual "edge-normal" correction, which keeps the stencil compact).

Boundary conditions by ghost states (paper Fig. meshanddomain), see :func:`ghost_states`:
  inlet, lateral : velocity inlet u = 1, v = 0 (characteristic form)
  outlet         : fixed pressure p = p_inf (characteristic form)
  wall           : no-slip, adiabatic (mirrored velocity, zero normal heat flux)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from leeway.cfd.mesh import KIND, FVMesh

GAMMA = 1.4
PRANDTL = 0.72


@dataclass(frozen=True)
class FlowConditions:
    reynolds: float
    mach: float = 0.1

    @property
    def p_inf(self) -> float:
        return 1.0 / (GAMMA * self.mach ** 2)

    @property
    def mu(self) -> float:
        return 1.0 / self.reynolds


class MeshArrays(NamedTuple):
    """The mesh as device arrays (a pytree, so it can be closed over or passed to jit)."""

    area: jax.Array
    face_left: jax.Array
    face_right: jax.Array
    normal: jax.Array
    length: jax.Array
    d_lr: jax.Array         # (F, 2) vector from the left centre to the right centre/ghost
    cell_faces: jax.Array
    cell_sign: jax.Array
    cell_nbr: jax.Array
    lsq: jax.Array
    r_side: jax.Array       # (N, 3, 2) vector from the centre to each side's midpoint
    slot_left: jax.Array    # (F,) flat index cell*3+side
    slot_right: jax.Array   # (Fi,) for interior faces
    bkind: jax.Array        # (B,)
    wall: jax.Array         # (B,) bool
    h_cell: jax.Array       # (N,) cell size sqrt(area)


def mesh_arrays(m: FVMesh, dtype=jnp.float64, xp=jnp) -> MeshArrays:
    """Device arrays of the mesh (``xp=numpy`` for the reference numpy implementation)."""
    pos_ext = np.r_[m.centroid, m.ghost_pos]
    d_lr = pos_ext[m.face_right] - m.centroid[m.face_left]
    r_side = m.face_mid[m.cell_faces] - m.centroid[:, None, :]
    f = lambda a: xp.asarray(a, dtype=dtype)  # noqa: E731
    i = lambda a: xp.asarray(a, dtype=xp.int32 if xp is jnp else np.int64)  # noqa: E731
    return MeshArrays(
        f(m.area), i(m.face_left), i(m.face_right), f(m.face_normal), f(m.face_length), f(d_lr),
        i(m.cell_faces), f(m.cell_sign), i(m.cell_nbr), f(m.lsq), f(r_side),
        i(m.face_slot[:, 0]), i(m.face_slot[: m.n_interior, 1]), i(m.boundary_kind),
        xp.asarray(m.boundary_kind == KIND["wall"]), f(np.sqrt(m.area)))


# ---------------------------------------------------------------- state conversions

def primitive(u, xp=jnp):
    rho = u[:, 0]
    vx, vy = u[:, 1] / rho, u[:, 2] / rho
    p = (GAMMA - 1.0) * (u[:, 3] - 0.5 * rho * (vx * vx + vy * vy))
    return xp.stack([rho, vx, vy, p], axis=1)


def conservative(w, xp=jnp):
    rho, vx, vy, p = w[:, 0], w[:, 1], w[:, 2], w[:, 3]
    return xp.stack([rho, rho * vx, rho * vy, p / (GAMMA - 1.0) + 0.5 * rho * (vx * vx + vy * vy)], axis=1)


def freestream(n_cells: int, cond: FlowConditions, dtype=jnp.float64, xp=jnp):
    w = xp.tile(xp.asarray([[1.0, 1.0, 0.0, cond.p_inf]], dtype=dtype), (n_cells, 1))
    return conservative(w, xp)


def ghost_states(w_in, kind, normal, cond: FlowConditions, xp=jnp):
    """Ghost primitive states for boundary faces from the interior states ``w_in`` (B, 4).

    Far-field boundaries (inlet, lateral, outlet) impose the free stream (rho = 1, u = 1,
    v = 0, p = p_inf) through the Riemann invariants normal to the face: the invariant
    entering the domain comes from the free stream and the one leaving from the interior, so
    the velocity inlet and the pressure outlet are imposed without reflecting acoustic waves
    back into the domain (a plain Dirichlet ghost traps the start-up pulse at M ~ 0.1).
    The wall is no-slip (mirrored velocity) and adiabatic (zero normal heat flux, handled in
    the viscous flux).
    """
    rho, vx, vy, p = w_in[:, 0], w_in[:, 1], w_in[:, 2], w_in[:, 3]
    nx, ny = normal[:, 0], normal[:, 1]
    g1 = GAMMA - 1.0
    c_in = xp.sqrt(GAMMA * p / rho)
    c_inf = 1.0 / cond.mach
    un_in = vx * nx + vy * ny
    r_out = un_in + 2.0 * c_in / g1
    r_inc = nx - 2.0 * c_inf / g1            # free stream: u = (1, 0), so u.n = nx
    un_b = 0.5 * (r_out + r_inc)
    c_b = 0.25 * g1 * (r_out - r_inc)
    inflow = un_b < 0
    s_b = xp.where(inflow, cond.p_inf, p / rho ** GAMMA)
    ut_b = xp.where(inflow, -ny, -vx * ny + vy * nx)   # tangential velocity, t = (-ny, nx)
    rho_b = (c_b * c_b / (GAMMA * s_b)) ** (1.0 / g1)
    far = xp.stack([rho_b, un_b * nx - ut_b * ny, un_b * ny + ut_b * nx, rho_b * c_b * c_b / GAMMA], axis=1)
    wall = xp.stack([rho, -vx, -vy, p], axis=1)
    return xp.where((kind == KIND["wall"])[:, None], wall, far)


# ---------------------------------------------------------------- fluxes

def roe_flux(wl, wr, n, xp=jnp):
    """Roe flux with Harten's entropy fix through faces of unit normal ``n``."""
    nx, ny = n[:, 0], n[:, 1]
    rl, ul, vl, pl = wl[:, 0], wl[:, 1], wl[:, 2], wl[:, 3]
    rr, ur, vr, pr = wr[:, 0], wr[:, 1], wr[:, 2], wr[:, 3]
    unl, unr = ul * nx + vl * ny, ur * nx + vr * ny
    hl = GAMMA / (GAMMA - 1.0) * pl / rl + 0.5 * (ul * ul + vl * vl)
    hr = GAMMA / (GAMMA - 1.0) * pr / rr + 0.5 * (ur * ur + vr * vr)
    fl = xp.stack([rl * unl, rl * unl * ul + pl * nx, rl * unl * vl + pl * ny, rl * unl * hl], axis=1)
    fr = xp.stack([rr * unr, rr * unr * ur + pr * nx, rr * unr * vr + pr * ny, rr * unr * hr], axis=1)
    sl, sr = xp.sqrt(rl), xp.sqrt(rr)
    inv = 1.0 / (sl + sr)
    u = (sl * ul + sr * ur) * inv
    v = (sl * vl + sr * vr) * inv
    h = (sl * hl + sr * hr) * inv
    q2 = u * u + v * v
    c = xp.sqrt((GAMMA - 1.0) * (h - 0.5 * q2))
    rho = sl * sr
    un = u * nx + v * ny
    ut = -u * ny + v * nx
    dr, dp = rr - rl, pr - pl
    dun = unr - unl
    dut = (-ur * ny + vr * nx) - (-ul * ny + vl * nx)
    a1 = (dp - rho * c * dun) / (2 * c * c)
    a2 = dr - dp / (c * c)
    a3 = (dp + rho * c * dun) / (2 * c * c)
    a4 = rho * dut

    def fix(lam):
        delta = 0.1 * c
        al = xp.abs(lam)
        return xp.where(al < delta, 0.5 * (lam * lam / delta + delta), al)

    l1, l2, l3 = fix(un - c), xp.abs(un), fix(un + c)
    d0 = l1 * a1 + l2 * a2 + l3 * a3
    d1 = l1 * a1 * (u - c * nx) + l2 * a2 * u + l3 * a3 * (u + c * nx) - l2 * a4 * ny
    d2 = l1 * a1 * (v - c * ny) + l2 * a2 * v + l3 * a3 * (v + c * ny) + l2 * a4 * nx
    d3 = l1 * a1 * (h - un * c) + l2 * a2 * 0.5 * q2 + l3 * a3 * (h + un * c) + l2 * a4 * ut
    return 0.5 * (fl + fr) - 0.5 * xp.stack([d0, d1, d2, d3], axis=1)


def low_mach_correction(wl, wr, xp=jnp):
    """Thornber et al. (2008): scale the reconstructed velocity jump by z = min(1, M_local)."""
    cl = xp.sqrt(GAMMA * wl[:, 3] / wl[:, 0])
    cr = xp.sqrt(GAMMA * wr[:, 3] / wr[:, 0])
    ml = xp.hypot(wl[:, 1], wl[:, 2]) / cl
    mr = xp.hypot(wr[:, 1], wr[:, 2]) / cr
    z = xp.minimum(1.0, xp.maximum(ml, mr))[:, None]
    vl, vr = wl[:, 1:3], wr[:, 1:3]
    mean, half = 0.5 * (vl + vr), 0.5 * (vl - vr)
    cat = xp.concatenate
    return (cat([wl[:, :1], mean + z * half, wl[:, 3:]], axis=1),
            cat([wr[:, :1], mean - z * half, wr[:, 3:]], axis=1))


def viscous_flux(w_face, grad_face, n, mu, is_wall, xp=jnp):
    """Viscous momentum and energy flux (Newtonian stress, Fourier heat conduction)."""
    rho, vx, vy, p = w_face[:, 0], w_face[:, 1], w_face[:, 2], w_face[:, 3]
    g = grad_face  # (F, 2, 4): d/dx, d/dy of (rho, u, v, p)
    ux, uy, vx_, vy_ = g[:, 0, 1], g[:, 1, 1], g[:, 0, 2], g[:, 1, 2]
    div = ux + vy_
    txx = mu * (2.0 * ux - 2.0 / 3.0 * div)
    tyy = mu * (2.0 * vy_ - 2.0 / 3.0 * div)
    txy = mu * (uy + vx_)
    nx, ny = n[:, 0], n[:, 1]
    tnx = txx * nx + txy * ny
    tny = txy * nx + tyy * ny
    # q = -k grad T with c_p T = gamma/(gamma-1) p/rho and k = mu c_p / Pr
    dtx = (g[:, 0, 3] - p / rho * g[:, 0, 0]) / rho
    dty = (g[:, 1, 3] - p / rho * g[:, 1, 0]) / rho
    kq = mu * GAMMA / (PRANDTL * (GAMMA - 1.0))
    qn = -kq * (dtx * nx + dty * ny)
    qn = xp.where(is_wall, 0.0, qn)
    zero = xp.zeros_like(rho)
    return xp.stack([zero, tnx, tny, vx * tnx + vy * tny - qn], axis=1)


# ---------------------------------------------------------------- residual

def venkatakrishnan(delta2, dmax, dmin, eps2, xp=jnp):
    """Venkatakrishnan's limiter value for one side (all arrays broadcast)."""
    d1 = xp.where(delta2 > 0, dmax, dmin)
    num = (d1 * d1 + eps2) * delta2 + 2.0 * delta2 * delta2 * d1
    den = d1 * d1 + 2.0 * delta2 * delta2 + d1 * delta2 + eps2
    phi = num / (den * xp.where(xp.abs(delta2) < 1e-300, 1.0, delta2))
    return xp.where(xp.abs(delta2) < 1e-12, 1.0, phi)


def make_residual(mesh: MeshArrays, cond: FlowConditions, limiter_k: float = 5.0,
                  low_mach: bool = True, second_order: bool = True, xp=jnp):
    """Return ``residual(U) -> (dU/dt, wall force (Fx, Fy))`` for the mesh and conditions.

    ``xp`` is the array module: ``jax.numpy`` (jit-able; faces are gathered back to cells
    through the cell-to-face table) or ``numpy`` (the reference implementation of the
    benchmark; faces are scattered to cells with ``np.bincount``).
    """
    n_int = mesh.slot_right.shape[0]
    n_cells = mesh.area.shape[0]
    bnormal = mesh.normal[n_int:]
    bcell = mesh.face_left[n_int:]
    is_wall_face = xp.concatenate([xp.zeros(n_int, bool), mesh.wall])
    eps2 = (limiter_k * mesh.h_cell) ** 3
    dist = xp.sqrt(xp.sum(mesh.d_lr ** 2, axis=1))
    t_lr = mesh.d_lr / dist[:, None]

    def accumulate(flux):
        if xp is jnp:
            return -xp.sum(flux[mesh.cell_faces] * mesh.cell_sign[:, :, None], axis=1)
        out = np.empty((n_cells, 4), dtype=flux.dtype)
        for v in range(4):
            out[:, v] = (np.bincount(mesh.face_right[:n_int], flux[:n_int, v], minlength=n_cells)
                         - np.bincount(mesh.face_left, flux[:, v], minlength=n_cells))
        return out

    def face_flux(u):
        """Net (convective - viscous) flux times length through every face (F, 4)."""
        w = primitive(u, xp)
        wg = ghost_states(w[bcell], mesh.bkind, bnormal, cond, xp)
        wext = xp.concatenate([w, wg], axis=0)
        dw = wext[mesh.cell_nbr] - w[:, None, :]                     # (N, 3, 4)
        grad = xp.einsum("nkd,nkv->ndv", mesh.lsq, dw)               # (N, 2, 4)
        delta2 = xp.einsum("nkd,ndv->nkv", mesh.r_side, grad)        # (N, 3, 4)
        if second_order:
            dmax = xp.maximum(dw.max(axis=1), 0.0)[:, None, :]
            dmin = xp.minimum(dw.min(axis=1), 0.0)[:, None, :]
            phi = venkatakrishnan(delta2, dmax, dmin, eps2[:, None, None], xp).min(axis=1)  # (N, 4)
            w_side = (w[:, None, :] + phi[:, None, :] * delta2).reshape(-1, 4)
        else:
            w_side = xp.repeat(w, 3, axis=0)
        wl = w_side[mesh.slot_left]
        wr_int = w_side[mesh.slot_right]
        wr_bnd = ghost_states(wl[n_int:], mesh.bkind, bnormal, cond, xp)
        wr = xp.concatenate([wr_int, wr_bnd], axis=0)
        if low_mach:
            wl, wr = low_mach_correction(wl, wr, xp)
        f_inv = roe_flux(wl, wr, mesh.normal, xp)
        # viscous: averaged gradient, corrected along the centre-to-centre direction
        g_l = grad[mesh.face_left]
        g_r = xp.concatenate([grad[mesh.face_right[:n_int]], grad[bcell]], axis=0)
        g_avg = 0.5 * (g_l + g_r)
        jump = (wext[mesh.face_right] - w[mesh.face_left]) / dist[:, None]
        g_face = g_avg + t_lr[:, :, None] * (jump - xp.einsum("fd,fdv->fv", t_lr, g_avg))[:, None, :]
        w_face = 0.5 * (w[mesh.face_left] + wext[mesh.face_right])
        f_vis = viscous_flux(w_face, g_face, mesh.normal, cond.mu, is_wall_face, xp)
        return (f_inv - f_vis) * mesh.length[:, None]

    def residual(u):
        flux = face_flux(u)
        rhs = accumulate(flux) / mesh.area[:, None]
        # the momentum flux into the wall is the force of the fluid on the body
        force = xp.sum(xp.where(mesh.wall[:, None], flux[n_int:, 1:3], 0.0), axis=0)
        return rhs, force

    residual.face_flux = face_flux
    return residual


def spectral_dt(u, mesh: MeshArrays, cond: FlowConditions, cfl: float):
    """Local stable time step per cell: CFL * A / (Lambda_c + 4 Lambda_v) (Blazek, 2015)."""
    w = primitive(u)
    c = jnp.sqrt(GAMMA * w[:, 3] / w[:, 0])
    n = mesh.normal[mesh.cell_faces]                  # (N, 3, 2)
    ln = mesh.length[mesh.cell_faces]                 # (N, 3)
    un = jnp.abs(w[:, None, 1] * n[..., 0] + w[:, None, 2] * n[..., 1])
    lam_c = jnp.sum((un + c[:, None]) * ln, axis=1)
    lam_v = max(4.0 / 3.0, GAMMA / PRANDTL) * cond.mu / w[:, 0] * jnp.sum(ln * ln, axis=1) / mesh.area
    return cfl * mesh.area / (lam_c + 4.0 * lam_v)
