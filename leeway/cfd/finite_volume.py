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

Layout: states are structure-of-arrays, ``(4, n)`` = (variable, cell or face), so every
operation runs along long contiguous vectors (a ``(n, 4)`` layout ran 2-3x slower on CPU).
Every function takes the array module ``xp`` (``jax.numpy`` by default, ``numpy`` for the
benchmark's reference implementation).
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
SWITCH_WIDTH = 0.01   # u_inf: width of the far field's inflow/outflow blend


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
    """The mesh as arrays, side-major: ``(3, N)`` tables hold side k of every cell."""

    area: jax.Array         # (N,)
    face_left: jax.Array    # (F,)
    face_right: jax.Array   # (F,) cell or ghost (n_cells + boundary face number)
    nx: jax.Array           # (F,) unit normal, left -> right
    ny: jax.Array
    length: jax.Array       # (F,)
    tx: jax.Array           # (F,) unit vector left centre -> right centre / ghost
    ty: jax.Array
    dist: jax.Array         # (F,) distance between them
    cell_faces: jax.Array   # (3, N)
    cell_sign: jax.Array    # (3, N) +1 if the cell is the face's left cell
    cell_nbr: jax.Array     # (3, N) neighbour cell or ghost
    lsq_x: jax.Array        # (3, N) least-squares gradient weights
    lsq_y: jax.Array
    rx: jax.Array           # (3, N) centre -> side midpoint
    ry: jax.Array
    slot_left: jax.Array    # (F,) flat index side*N + cell of the face's left side
    slot_right: jax.Array   # (Fi,) the same for the right side of interior faces
    bkind: jax.Array        # (B,)
    wall: jax.Array         # (B,) bool
    h_cell: jax.Array       # (N,) sqrt(area)


def mesh_arrays(m: FVMesh, dtype=jnp.float64, xp=jnp) -> MeshArrays:
    """Arrays of the mesh (``xp=numpy`` for the reference numpy implementation)."""
    n = m.n_cells
    pos_ext = np.r_[m.centroid, m.ghost_pos]
    d_lr = pos_ext[m.face_right] - m.centroid[m.face_left]
    dist = np.hypot(d_lr[:, 0], d_lr[:, 1])
    r_side = m.face_mid[m.cell_faces] - m.centroid[:, None, :]   # (N, 3, 2)

    def side_major(slot):  # cell*3 + side  ->  side*N + cell
        return (slot % 3) * n + slot // 3

    f = lambda a: xp.asarray(np.ascontiguousarray(a), dtype=dtype)
    i = lambda a: xp.asarray(np.ascontiguousarray(a), dtype=np.int32)
    return MeshArrays(
        f(m.area), i(m.face_left), i(m.face_right), f(m.face_normal[:, 0]), f(m.face_normal[:, 1]),
        f(m.face_length), f(d_lr[:, 0] / dist), f(d_lr[:, 1] / dist), f(dist),
        i(m.cell_faces.T), f(m.cell_sign.T), i(m.cell_nbr.T), f(m.lsq[:, :, 0].T), f(m.lsq[:, :, 1].T),
        f(r_side[:, :, 0].T), f(r_side[:, :, 1].T),
        i(side_major(m.face_slot[:, 0])), i(side_major(m.face_slot[: m.n_interior, 1])),
        i(m.boundary_kind), xp.asarray(m.boundary_kind == KIND["wall"]), f(np.sqrt(m.area)))


# ---------------------------------------------------------------- state conversions

def primitive(u, xp=jnp):
    """(rho, rho u, rho v, E) -> (rho, u, v, p), arrays (4, n)."""
    rho = u[0]
    vx, vy = u[1] / rho, u[2] / rho
    p = (GAMMA - 1.0) * (u[3] - 0.5 * rho * (vx * vx + vy * vy))
    return xp.stack([rho, vx, vy, p])


def conservative(w, xp=jnp):
    rho, vx, vy, p = w[0], w[1], w[2], w[3]
    return xp.stack([rho, rho * vx, rho * vy, p / (GAMMA - 1.0) + 0.5 * rho * (vx * vx + vy * vy)])


def freestream(n_cells: int, cond: FlowConditions, dtype=jnp.float64, xp=jnp):
    one = xp.ones(n_cells, dtype=dtype)
    return conservative(xp.stack([one, one, 0.0 * one, cond.p_inf * one]), xp)


def ghost_states(w_in, kind, nx, ny, cond: FlowConditions, xp=jnp):
    """Ghost primitive states (4, B) for boundary faces from the interior states ``w_in``.

    Far-field boundaries (inlet, lateral, outlet) impose the free stream (rho = 1, u = 1,
    v = 0, p = p_inf) through the Riemann invariants normal to the face: the invariant
    entering the domain comes from the free stream and the one leaving from the interior, so
    the velocity inlet and the pressure outlet are imposed without reflecting acoustic waves
    back into the domain (a plain Dirichlet ghost traps the start-up pulse at M ~ 0.1).
    The wall is no-slip (mirrored velocity) and adiabatic (zero normal heat flux, handled in
    the viscous flux).
    """
    rho, vx, vy, p = w_in[0], w_in[1], w_in[2], w_in[3]
    g1 = GAMMA - 1.0
    c_in = xp.sqrt(GAMMA * p / rho)
    c_inf = 1.0 / cond.mach
    r_out = vx * nx + vy * ny + 2.0 * c_in / g1
    r_inc = nx - 2.0 * c_inf / g1            # free stream: u = (1, 0), so u.n = nx
    un_b = 0.5 * (r_out + r_inc)
    c_b = 0.25 * g1 * (r_out - r_inc)
    # inflow (un_b < 0) takes entropy and tangential velocity from the free stream, outflow from the
    # interior; blended over |un_b| < SWITCH_WIDTH u_inf so that the state is smooth where the flow is
    # tangent to the boundary (the lateral edges): a hard switch there flip-flops between Newton
    # iterations and stalls a steady solve at a residual drop of ~1e-7
    inflow = 0.5 * (1.0 - xp.tanh(un_b / SWITCH_WIDTH))
    s_b = inflow * cond.p_inf + (1.0 - inflow) * (p / rho ** GAMMA)
    ut_b = inflow * (-ny) + (1.0 - inflow) * (-vx * ny + vy * nx)   # tangential velocity, t = (-ny, nx)
    rho_b = (c_b * c_b / (GAMMA * s_b)) ** (1.0 / g1)
    wall = kind == KIND["wall"]
    return xp.stack([xp.where(wall, rho, rho_b),
                     xp.where(wall, -vx, un_b * nx - ut_b * ny),
                     xp.where(wall, -vy, un_b * ny + ut_b * nx),
                     xp.where(wall, p, rho_b * c_b * c_b / GAMMA)])


# ---------------------------------------------------------------- fluxes

def roe_flux(wl, wr, nx, ny, xp=jnp):
    """Roe flux (4, F) with Harten's entropy fix through faces of unit normal (nx, ny)."""
    rl, ul, vl, pl = wl[0], wl[1], wl[2], wl[3]
    rr, ur, vr, pr = wr[0], wr[1], wr[2], wr[3]
    unl, unr = ul * nx + vl * ny, ur * nx + vr * ny
    hl = GAMMA / (GAMMA - 1.0) * pl / rl + 0.5 * (ul * ul + vl * vl)
    hr = GAMMA / (GAMMA - 1.0) * pr / rr + 0.5 * (ur * ur + vr * vr)
    sl, sr = xp.sqrt(rl), xp.sqrt(rr)
    inv = 1.0 / (sl + sr)
    u = (sl * ul + sr * ur) * inv
    v = (sl * vl + sr * vr) * inv
    h = (sl * hl + sr * hr) * inv
    q2 = u * u + v * v
    c2 = (GAMMA - 1.0) * (h - 0.5 * q2)
    c = xp.sqrt(c2)
    rho = sl * sr
    un = u * nx + v * ny
    ut = -u * ny + v * nx
    dp = pr - pl
    dun = unr - unl
    a1 = (dp - rho * c * dun) / (2 * c2)
    a2 = (rr - rl) - dp / c2
    a3 = (dp + rho * c * dun) / (2 * c2)
    a4 = rho * ((-ur * ny + vr * nx) - (-ul * ny + vl * nx))

    delta = 0.1 * c

    def fix(lam):
        al = xp.abs(lam)
        return xp.where(al < delta, 0.5 * (lam * lam / delta + delta), al)

    l1, l2, l3 = fix(un - c), xp.abs(un), fix(un + c)
    b1, b2, b3, b4 = l1 * a1, l2 * a2, l3 * a3, l2 * a4
    mass_l, mass_r = rl * unl, rr * unr
    return xp.stack([
        0.5 * (mass_l + mass_r) - 0.5 * (b1 + b2 + b3),
        0.5 * (mass_l * ul + mass_r * ur + (pl + pr) * nx)
        - 0.5 * (b1 * (u - c * nx) + b2 * u + b3 * (u + c * nx) - b4 * ny),
        0.5 * (mass_l * vl + mass_r * vr + (pl + pr) * ny)
        - 0.5 * (b1 * (v - c * ny) + b2 * v + b3 * (v + c * ny) + b4 * nx),
        0.5 * (mass_l * hl + mass_r * hr)
        - 0.5 * (b1 * (h - un * c) + b2 * 0.5 * q2 + b3 * (h + un * c) + b4 * ut),
    ])


def low_mach_correction(wl, wr, xp=jnp):
    """Thornber et al. (2008): scale the reconstructed velocity jump by z = min(1, M_local)."""
    ml = xp.sqrt((wl[1] * wl[1] + wl[2] * wl[2]) * wl[0] / (GAMMA * wl[3]))
    mr = xp.sqrt((wr[1] * wr[1] + wr[2] * wr[2]) * wr[0] / (GAMMA * wr[3]))
    z = xp.minimum(1.0, xp.maximum(ml, mr))
    mu_, mv = 0.5 * (wl[1] + wr[1]), 0.5 * (wl[2] + wr[2])
    hu, hv = 0.5 * z * (wl[1] - wr[1]), 0.5 * z * (wl[2] - wr[2])
    return (xp.stack([wl[0], mu_ + hu, mv + hv, wl[3]]),
            xp.stack([wr[0], mu_ - hu, mv - hv, wr[3]]))


def viscous_flux(w_face, gx, gy, nx, ny, mu, is_wall, xp=jnp):
    """Viscous momentum and energy flux (4, F); ``gx``, ``gy``: face gradients of (rho, u, v, p)."""
    rho, vx, vy, p = w_face[0], w_face[1], w_face[2], w_face[3]
    ux, uy, vx_, vy_ = gx[1], gy[1], gx[2], gy[2]
    div = ux + vy_
    txx = mu * (2.0 * ux - 2.0 / 3.0 * div)
    tyy = mu * (2.0 * vy_ - 2.0 / 3.0 * div)
    txy = mu * (uy + vx_)
    tnx = txx * nx + txy * ny
    tny = txy * nx + tyy * ny
    # q = -k grad T with c_p T = gamma/(gamma-1) p/rho and k = mu c_p / Pr
    dtx = (gx[3] - p / rho * gx[0]) / rho
    dty = (gy[3] - p / rho * gy[0]) / rho
    kq = mu * GAMMA / (PRANDTL * (GAMMA - 1.0))
    qn = xp.where(is_wall, 0.0, -kq * (dtx * nx + dty * ny))
    return xp.stack([0.0 * rho, tnx, tny, vx * tnx + vy * tny - qn])


def venkatakrishnan(delta2, dmax, dmin, eps2, xp=jnp):
    """Venkatakrishnan's limiter value for one side (all arrays broadcast)."""
    d1 = xp.where(delta2 > 0, dmax, dmin)
    d1sq, d2sq = d1 * d1, delta2 * delta2
    num = d1sq + eps2 + 2.0 * delta2 * d1
    den = d1sq + 2.0 * d2sq + d1 * delta2 + eps2
    return num / den


# ---------------------------------------------------------------- residual

def make_residual(mesh: MeshArrays, cond: FlowConditions, limiter_k: float = 5.0,
                  low_mach: bool = True, second_order: bool = True, xp=jnp):
    """Return ``residual(U, phi=None) -> (dU/dt, wall force (Fx, Fy))``; ``U`` is (4, N).

    ``xp`` is the array module: ``jax.numpy`` (jit-able; faces are gathered back to cells
    through the cell-to-face table) or ``numpy`` (the reference implementation of the
    benchmark; faces are scattered to cells with ``np.bincount``).
    ``residual.face_flux(U)`` gives the net flux times length through every face (4, F).
    """
    n_int = mesh.slot_right.shape[0]
    n_cells = mesh.area.shape[0]
    bnx, bny = mesh.nx[n_int:], mesh.ny[n_int:]
    bcell = mesh.face_left[n_int:]
    is_wall_face = xp.concatenate([xp.zeros(n_int, bool), mesh.wall])
    eps2 = (limiter_k * mesh.h_cell) ** 3

    def accumulate(flux):
        if xp is jnp:  # three 1-D gathers: XLA's CPU gather with a (3, N) index is ~10x slower
            return -sum(flux[:, mesh.cell_faces[k]] * mesh.cell_sign[k] for k in range(3))
        out = np.empty((4, n_cells), dtype=flux.dtype)
        for v in range(4):
            out[v] = (np.bincount(mesh.face_right[:n_int], flux[v, :n_int], minlength=n_cells)
                      - np.bincount(mesh.face_left, flux[v], minlength=n_cells))
        return out

    def gradients(u):
        w = primitive(u, xp)
        wg = ghost_states(w[:, bcell], mesh.bkind, bnx, bny, cond, xp)
        wext = xp.concatenate([w, wg], axis=1)
        dw = [wext[:, mesh.cell_nbr[k]] - w for k in range(3)]          # 3 x (4, N)
        gx = sum(mesh.lsq_x[k] * dw[k] for k in range(3))
        gy = sum(mesh.lsq_y[k] * dw[k] for k in range(3))
        delta2 = [mesh.rx[k] * gx + mesh.ry[k] * gy for k in range(3)]
        return w, wext, dw, gx, gy, delta2

    def limiter_of(dw, delta2):
        dmax = xp.maximum(xp.maximum(xp.maximum(dw[0], dw[1]), dw[2]), 0.0)
        dmin = xp.minimum(xp.minimum(xp.minimum(dw[0], dw[1]), dw[2]), 0.0)
        return xp.minimum(xp.minimum(
            venkatakrishnan(delta2[0], dmax, dmin, eps2, xp),
            venkatakrishnan(delta2[1], dmax, dmin, eps2, xp)),
            venkatakrishnan(delta2[2], dmax, dmin, eps2, xp))

    def limiter(u):
        """Venkatakrishnan's limiter value (4, N) of every cell at ``u``."""
        _, _, dw, _, _, delta2 = gradients(u)
        return limiter_of(dw, delta2)

    def face_flux(u, phi=None):
        """``phi``: a frozen limiter (4, N) in place of the one of ``u`` (a steady Newton solve
        freezes it when the limiter's switching stalls the convergence)."""
        w, wext, dw, gx, gy, delta2 = gradients(u)
        if second_order:
            phi = limiter_of(dw, delta2) if phi is None else phi
            w_side = xp.concatenate([w + phi * d for d in delta2], axis=1)   # (4, 3N)
        else:
            w_side = xp.concatenate([w, w, w], axis=1)
        wl = w_side[:, mesh.slot_left]
        wr = xp.concatenate([w_side[:, mesh.slot_right],
                             ghost_states(wl[:, n_int:], mesh.bkind, bnx, bny, cond, xp)], axis=1)
        if low_mach:
            wl, wr = low_mach_correction(wl, wr, xp)
        f_inv = roe_flux(wl, wr, mesh.nx, mesh.ny, xp)
        # viscous: averaged gradient, corrected along the centre-to-centre direction
        right_cell = xp.concatenate([mesh.face_right[:n_int], bcell])
        gxf = 0.5 * (gx[:, mesh.face_left] + gx[:, right_cell])
        gyf = 0.5 * (gy[:, mesh.face_left] + gy[:, right_cell])
        w_r, w_l = wext[:, mesh.face_right], w[:, mesh.face_left]
        corr = (w_r - w_l) / mesh.dist - (mesh.tx * gxf + mesh.ty * gyf)
        gxf = gxf + mesh.tx * corr
        gyf = gyf + mesh.ty * corr
        f_vis = viscous_flux(0.5 * (w_l + w_r), gxf, gyf, mesh.nx, mesh.ny, cond.mu, is_wall_face, xp)
        return (f_inv - f_vis) * mesh.length

    def residual(u, phi=None):
        flux = face_flux(u, phi)
        rhs = accumulate(flux) / mesh.area
        # the momentum flux into the wall is the force of the fluid on the body
        wall_flux = xp.where(mesh.wall, flux[1:3, n_int:], 0.0)
        return rhs, wall_flux.sum(axis=1)

    residual.face_flux = face_flux
    residual.limiter = limiter
    residual.spec = (mesh, cond, limiter_k, low_mach, second_order)   # to rebuild it on a padded mesh
    return residual


def spectral_dt(u, mesh: MeshArrays, cond: FlowConditions, cfl: float, xp=jnp):
    """Local stable time step per cell: CFL * A / (Lambda_c + 4 Lambda_v) (Blazek, 2015)."""
    w = primitive(u, xp)
    c = xp.sqrt(GAMMA * w[3] / w[0])
    lam_c = 0.0
    l2 = 0.0
    for k in range(3):
        f = mesh.cell_faces[k]
        ln = mesh.length[f]
        lam_c = lam_c + (xp.abs(w[1] * mesh.nx[f] + w[2] * mesh.ny[f]) + c) * ln
        l2 = l2 + ln * ln
    lam_v = max(4.0 / 3.0, GAMMA / PRANDTL) * cond.mu / w[0] * l2 / mesh.area
    return cfl * mesh.area / (lam_c + 4.0 * lam_v)
