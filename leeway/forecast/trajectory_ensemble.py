"""A seeded leeway ensemble in JAX: every member a leeway object drifting with the current and its
own downwind and crosswind leeway, under forcing errors, all members advanced together.

Per member, as OpenDrift's Leeway (and the USCG SAROPS model it follows) draws them: the crosswind
side (right or left of downwind, even odds), a downwind perturbation ``r_dw ~ N(0, 1)`` (redrawn
while the downwind slope would turn negative) and a crosswind one ``r_cw ~ N(0, 1)``; with the
category's coefficients (:meth:`leeway.leeway_table.LeewayCategory.coefficients`: slope, offset and
their spreads)::

    DWL = (dw_slope + r_dw dw_slope_std) U10 + dw_offset + r_dw dw_offset_std        [m/s]
    CWL = (cw_slope + r_cw cw_slope_std) U10 + cw_offset + r_cw cw_offset_std        (side's coefficients)

(a table category: slope_std = std / 20 %, offset_std = std / 2 cm/s, as OpenDrift).
A member jibes (changes side) with probability ``jibe_per_hour`` per hour. The wind and current
each carry a forecast error per member: an Ornstein-Uhlenbeck process per component, zero at the
origin, of standard deviation ``wind_error_mps`` / ``current_error_mps`` and time scale
``error_time_s`` (the forecast's error grows with lead and decorrelates). Positions advance by
explicit Euler steps of ``dt_s`` on the sphere (R = 6371 km). With a status raster
(:mod:`leeway.forecast.land`) a member that reaches land strands at the coastline crossing of its step
and one that would leave the forcing domain stops at its last position inside; each member's status
(active, stranded, outside the domain) is returned with its positions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from leeway.data.readers.forcing import Field, Forcing
from leeway.geo import EARTH_RADIUS_M  # noqa: E402,F401  (re-exported)
from leeway.leeway_table import LeewayCategory


@dataclass(frozen=True)
class EnsembleSettings:
    members: int = 500
    dt_s: float = 600.0
    wind_error_mps: float = 1.0
    current_error_mps: float = 0.05
    error_time_s: float = 3 * 3600.0
    jibe_per_hour: float = 0.04          # OpenDrift's default
    seed: int = 0


class Ensemble(NamedTuple):
    lat: np.ndarray            # (n_steps + 1, M) degrees
    lon: np.ndarray            # (n_steps + 1, M) degrees east, continuous about the fix
    status: np.ndarray         # (n_steps + 1, M) uint8: leeway.forecast.land ACTIVE / STRANDED / OUTSIDE


def _axis_weights(grid, x, regular: bool = False):
    """Lower and upper neighbour indices and the weight of the upper one; a regular axis finds its
    cell by arithmetic (XLA's searchsorted is a loop of gathers on the CPU)."""
    import jax.numpy as jnp

    n = grid.shape[0]
    if n == 1:
        return jnp.zeros_like(x, dtype=jnp.int32), jnp.zeros_like(x, dtype=jnp.int32), jnp.zeros_like(x)
    if regular:
        i = jnp.clip(jnp.floor((x - grid[0]) / (grid[1] - grid[0])).astype(jnp.int32), 0, n - 2)
    else:
        i = jnp.clip(jnp.searchsorted(grid, x, side="right") - 1, 0, n - 2)
    w = jnp.clip((x - grid[i]) / (grid[i + 1] - grid[i]), 0.0, 1.0)
    return i, i + 1, w


def sample(field: dict, t, lat, lon, regular: tuple[bool, bool] = (False, False)):
    """Trilinear (time, lat, lon) interpolation of a field at ``t`` (scalar) and positions (M,):
    its components (u, v; or wind u, v and current u, v of a shared grid); ``regular``: whether the
    lat and lon axes are evenly spaced."""
    import jax
    import jax.numpy as jnp

    ti0, ti1, tw = _axis_weights(field["time"], jnp.asarray(t)[None])
    # the time slice first (one grid, both components), then 4 corner gathers of (u, v) pairs
    slab = (1 - tw[0]) * field["uv"][ti0[0]] + tw[0] * field["uv"][ti1[0]]          # (Y, X, 2)
    yi0, yi1, yw = _axis_weights(field["lat"], lat, regular[0])
    xi0, xi1, xw = _axis_weights(field["lon"], lon, regular[1])
    # the cell indices computed once (XLA fuses producers into gathers, per gathered element), one
    # flat index per corner row: ~1.3x less gather time here than an (i, j) pair
    nx = slab.shape[1]
    flat = slab.reshape(-1, slab.shape[2])
    idx = jax.lax.optimization_barrier(jnp.stack([yi0 * nx + xi0, yi0 * nx + xi1, yi1 * nx + xi0, yi1 * nx + xi1]))
    w = ((1 - yw) * (1 - xw), (1 - yw) * xw, yw * (1 - xw), yw * xw)
    out = sum(w[k][:, None] * jnp.take(flat, idx[k], axis=0, mode="clip") for k in range(4))   # (M, C)
    return tuple(out[:, c] for c in range(out.shape[1]))


def field_at(field: Field, t: np.ndarray, lat: float, lon: float) -> tuple[np.ndarray, np.ndarray]:
    """The field's east/north components at times ``t`` (POSIX s) and one position (bilinear in space,
    linear in time; numpy, for the few samples a forecast's set-up reads)."""
    def axis(grid, x):
        if len(grid) == 1:
            return 0, 0, 0.0
        i = int(np.clip(np.searchsorted(grid, x, side="right") - 1, 0, len(grid) - 2))
        return i, i + 1, float(np.clip((x - grid[i]) / (grid[i + 1] - grid[i]), 0, 1))

    y0, y1, wy = axis(field.lat, lat)
    x0, x1, wx = axis(field.lon, lon)
    out = []
    for a in (field.u, field.v):
        s = ((1 - wy) * (1 - wx) * a[:, y0, x0] + (1 - wy) * wx * a[:, y0, x1] + wy * (1 - wx) * a[:, y1, x0]
             + wy * wx * a[:, y1, x1])
        out.append(np.interp(t, field.time, s))
    return out[0], out[1]


def _same_grid(a: Field, b: Field) -> bool:
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in ((a.time, b.time), (a.lat, b.lat), (a.lon, b.lon)))


def _regular(axis: np.ndarray) -> bool:
    d = np.diff(np.asarray(axis, float))
    # 1e-4 of a cell: float32 coordinates pass; an index off by one that near a node costs < 1e-4 of a cell
    return bool(len(d) and np.all(np.abs(d - d.mean()) <= 1e-4 * max(abs(d.mean()), 1e-300)))


def _device(field: Field, t0: float) -> dict:
    import jax.numpy as jnp

    return {"time": jnp.asarray(field.time - t0), "lat": jnp.asarray(field.lat), "lon": jnp.asarray(field.lon),
            "uv": jnp.asarray(np.stack([field.u, field.v], axis=-1))}


def leeway_ensemble(forcing: Forcing, cat: LeewayCategory, lat0: float, lon0: float, t0: float, n_steps: int,
                    s: EnsembleSettings, chunks: int | None = None, progress: bool = True, grid=None) -> Ensemble:
    """Positions (n_steps + 1, M) in degrees, members in columns, at t0 + k dt_s, and statuses.

    ``grid``: a :class:`leeway.forecast.land.StatusGrid` (land and domain), or None (open sea, no
    edges). The steps run as ``chunks`` equal jitted scans (default: 20 with a progress bar between
    them when the ensemble is large, else one; the random stream is carried through, so the result
    does not depend on ``chunks``)."""
    import jax.numpy as jnp

    from leeway.progress import Progress

    dt = float(s.dt_s)
    phi = float(np.exp(-dt / s.error_time_s)) if s.error_time_s > 0 else 0.0
    p_jibe = float(1 - np.exp(np.log(1 - s.jibe_per_hour) * dt / 3600.0)) if s.jibe_per_hour < 1 else 1.0
    coef = jnp.asarray(cat.coefficients())
    if grid is None:
        codes, g0, inv, box = np.zeros((1, 1), np.uint8), (lat0, lon0), (0.0, 0.0), (-90.0, 90.0, -1e9, 1e9)
    else:
        codes, g0, inv = grid.codes, (float(grid.lat[0]), float(grid.lon[0])), tuple(1.0 / x for x in grid.spacing)
        box = tuple(float(np.clip(b, -1e9, 1e9)) for b in grid.box)
    const = jnp.asarray([dt, phi, np.sqrt(1 - phi ** 2), s.wind_error_mps, s.current_error_mps, p_jibe, lat0, lon0,
                         g0[0] - lat0, g0[1] - lon0, *inv, box[0] - lat0, box[1] - lat0, box[2] - lon0, box[3] - lon0])
    noisy = bool(s.wind_error_mps > 0 or s.current_error_mps > 0)
    wind, cur = _device(forcing.wind, t0), _device(forcing.current, t0)
    shared = _same_grid(forcing.wind, forcing.current)
    if shared:           # one file or grid for both: one set of weights and gathers of 4 components
        wind = {**wind, "uv": jnp.concatenate([wind["uv"], cur["uv"]], axis=-1)}
        cur = {k: v[:1] for k, v in cur.items()}
    n_steps, m = int(n_steps), int(s.members)
    regular = tuple(_regular(a) for f in (forcing.wind, forcing.current) for a in (f.lat, f.lon))
    show = progress and n_steps * m >= 10 ** 6
    chunks = max(1, min(int(chunks) if chunks else (20 if show else 1), n_steps))
    size = -(-n_steps // chunks)
    carry, draws = _jit("init")(coef, s.seed, m=m)
    land = jnp.asarray(codes)
    n = n_steps + 1
    # one float64 pass per output (the offsets come back in float32: millimetres about the fix)
    la, lo, st = np.empty((chunks * size + 1, m)), np.empty((chunks * size + 1, m)), np.zeros((chunks * size + 1, m), np.uint8)
    la[0], lo[0] = 0.0, 0.0
    with Progress(chunks * size * m, "leeway ensemble", unit="particle-step", enabled=show) as bar:
        for c in range(chunks):
            carry, (a, b, k) = _jit("steps")(wind, cur, coef, const, land, carry, draws, jnp.asarray(c * size), n=size,
                                             m=m, noisy=noisy, regular=regular, edges=grid is not None, shared=shared)
            rows = slice(1 + c * size, 1 + (c + 1) * size)
            la[rows], lo[rows], st[rows] = a, b, k
            bar.update(size * m)
    la += lat0
    lo += lon0
    return Ensemble(la[:n], lo[:n], st[:n])


def _init_impl(coef, seed, m: int):
    """Each member's crosswind side and leeway perturbations, and the state before the first step."""
    import jax
    import jax.numpy as jnp

    dw = coef[0]
    key = jax.random.PRNGKey(seed)
    k_side, k_dw, k_cw, k_run = jax.random.split(key, 4)
    right = jax.random.bernoulli(k_side, 0.5, (m,))
    lower = jnp.where(dw[2] > 0, -dw[0] / jnp.maximum(dw[2], 1e-12), -jnp.inf)
    r_dw = jax.random.truncated_normal(k_dw, lower, jnp.inf, (m,))
    r_cw = jax.random.normal(k_cw, (m,))
    zeros, start = jnp.zeros((2, m)), jnp.zeros(m)
    return (start, start, right, zeros, zeros, jnp.zeros(m, jnp.uint8), k_run), (r_dw, r_cw)


def _code(land, dlat, dlon, g):
    """Status codes of the raster ``land`` at offsets from the fix (nearest cell; off the raster or the
    gridded fields' exact lat/lon box: outside)."""
    import jax.numpy as jnp

    i = jnp.rint((dlat - g[0]) * g[2]).astype(jnp.int32)
    j = jnp.rint((dlon - g[1]) * g[3]).astype(jnp.int32)
    ok = (i >= 0) & (i < land.shape[0]) & (j >= 0) & (j < land.shape[1])
    ok &= (dlat >= g[4]) & (dlat <= g[5]) & (dlon >= g[6]) & (dlon <= g[7])
    return jnp.where(ok, land[jnp.clip(i, 0, land.shape[0] - 1), jnp.clip(j, 0, land.shape[1] - 1)], 2)


def _crossing(land, a, b, g, iterations: int = 10):
    """The first point on land along the steps a -> b ((dlat, dlon) pairs; a in water, b on land):
    bisection to 1/1024 of the step, the land side (OpenDrift's coastline crossing)."""
    import jax
    import jax.numpy as jnp

    def body(_, lohi):
        lo, hi = lohi
        mid = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]))
        wet = _code(land, *mid, g) != 1
        return (tuple(jnp.where(wet, x, y) for x, y in zip(mid, lo)), tuple(jnp.where(wet, y, x) for x, y in zip(mid, hi)))

    return jax.lax.fori_loop(0, iterations, body, (a, b))[1]


def _steps_impl(wind, cur, coef, const, land, carry, draws, k0, n: int, m: int, noisy: bool = True,
                regular: tuple = (False, False, False, False), edges: bool = False, shared: bool = False):
    """``n`` steps from ``carry`` (step indices k0 ...); ``noisy=False``: no forcing errors, none drawn;
    ``edges``: stop members at land and the domain's edges (``land``: the status raster)."""
    import jax
    import jax.numpy as jnp

    dw = coef[0]
    r_dw, r_cw = draws
    dt, phi, kick, wind_sigma, cur_sigma, p_jibe, lat0, lon0 = (const[i] for i in range(8))
    g = const[8:16]                 # raster origin (offset from the fix), 1 / spacing, the exact lat/lon box

    # every step's random numbers at once, from keys folded from the step index (so a step's draws
    # do not depend on how the steps are chunked)
    key = carry[-1]
    ks = k0 + jnp.arange(n)
    step_keys = jax.vmap(lambda k: jax.random.split(jax.random.fold_in(key, k), 3))(ks)       # (n, 3, key)
    u_jibe = jax.vmap(lambda kk: jax.random.uniform(kk, (m,)))(step_keys[:, 0])
    if noisy:
        n_wind = jax.vmap(lambda kk: jax.random.normal(kk, (2, m)))(step_keys[:, 1])
        n_cur = jax.vmap(lambda kk: jax.random.normal(kk, (2, m)))(step_keys[:, 2])
    else:
        n_wind = n_cur = jnp.zeros((n, 1, 1))

    def step(carry, xs):
        # offsets from the fix in degrees: small numbers, so float32 keeps millimetres
        dlat, dlon, right, ew, ec, status, key = carry
        k, uj, nw, nc = xs
        lat, lon = lat0 + dlat, lon0 + dlon
        t = k * dt
        if shared:
            ue, vn, ce, cn = sample(wind, t, lat, lon, regular[:2])
        else:
            ue, vn = sample(wind, t, lat, lon, regular[:2])
            ce, cn = sample(cur, t, lat, lon, regular[2:])
        ue, vn = ue + ew[0], vn + ew[1]
        speed = jnp.hypot(ue, vn)
        dwl = (dw[0] + r_dw * dw[2]) * speed + dw[1] + r_dw * dw[3]
        side = jnp.where(right[:, None], coef[1][None], coef[2][None])          # (m, 4)
        cwl = (side[:, 0] + r_cw * side[:, 2]) * speed + side[:, 1] + r_cw * side[:, 3]
        sin_d = jnp.where(speed > 0, ue / jnp.maximum(speed, 1e-12), 0.0)     # downwind unit vector
        cos_d = jnp.where(speed > 0, vn / jnp.maximum(speed, 1e-12), 0.0)
        de = (dwl * sin_d - cwl * cos_d + ce + ec[0]) * dt
        dn = (dwl * cos_d + cwl * sin_d + cn + ec[1]) * dt
        nlat = dlat + jnp.rad2deg(dn / EARTH_RADIUS_M)
        nlon = dlon + jnp.rad2deg(de / (EARTH_RADIUS_M * jnp.cos(jnp.deg2rad(lat))))
        if edges:
            code = _code(land, nlat, nlon, g)
            active = status == 0
            hit = active & (code != 0)
            strand = hit & (code == 1)
            # the coastline crossing, computed only on steps where some member strands
            clat, clon = jax.lax.cond(jnp.any(strand), lambda: _crossing(land, (dlat, dlon), (nlat, nlon), g),
                                      lambda: (nlat, nlon))
            move = active & ~hit
            nlat = jnp.where(move, nlat, jnp.where(strand, clat, dlat))
            nlon = jnp.where(move, nlon, jnp.where(strand, clon, dlon))
            status = jnp.where(hit, code, status).astype(jnp.uint8)
        dlat, dlon = nlat, nlon
        if noisy:
            ew = phi * ew + kick * wind_sigma * nw
            ec = phi * ec + kick * cur_sigma * nc
        right = jnp.where(uj < p_jibe, ~right, right)
        return (dlat, dlon, right, ew, ec, status, key), (dlat, dlon, status)

    return jax.lax.scan(step, carry, (ks, u_jibe, n_wind, n_cur))


_JIT = {}


def _jit(name: str):
    """The jitted ensemble functions (compiled once per forcing grid shape, member and step count)."""
    import jax

    if name not in _JIT:
        _JIT["init"] = jax.jit(_init_impl, static_argnames=("m",))
        _JIT["steps"] = jax.jit(_steps_impl, static_argnames=("n", "m", "noisy", "regular", "edges", "shared"))
    return _JIT[name]
