"""Figures of the CFD stages (geometries, cylinder validation, grid study, labels), written with
:mod:`leeway.plots`' backend-free matplotlib."""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.cfd.grid_study import richardson
from leeway.cfd.mesh import BOUNDARIES
from leeway.plots import subplots


def plot_cylinder_validation(runs: dict):
    """C_D and C_L histories of the validation cases."""
    fig, axes = subplots(len(runs), 1, figsize=(8, 2.2 * len(runs)), squeeze=False)
    for ax, (re, ds) in zip(axes[:, 0], runs.items()):
        ax.plot(ds.time, ds.cd, lw=0.8, label="C_D")
        ax.plot(ds.time, ds.cl, lw=0.8, label="C_L")
        st = float(ds.strouhal)
        shed = f"St {st:.3f}" if st > 0 else "steady (no shedding)"
        ax.set_title(f"cylinder Re = {re}: mean C_D {float(ds.cd_mean):.3f}, {shed}", fontsize=9)
        ax.set_xlabel("time t* = t U / D (-)" if st > 0 else "iteration (local time steps) (-)", fontsize=8)
        ax.set_ylabel("coefficient (-)", fontsize=8)
        lo = float(min(ds.cd.min(), ds.cl.min()))
        ax.set_ylim(max(lo, -2.0), min(float(ds.cd.max()), 4.0) + 0.2)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def plot_geometry_montage(geo: xr.Dataset, n_max: int = 40):
    """The CFD dataset's geometries as the CNN sees them (paper Fig. Geometries)."""
    n = min(n_max, geo.sizes["geometry"])
    cols = min(8, n)
    rows = int(np.ceil(n / cols))
    fig, axes = subplots(rows, cols, figsize=(1.5 * cols, 1.7 * rows), squeeze=False)
    ext = float(geo.x.max() - geo.x.min())
    for k, ax in enumerate(axes.ravel()):
        ax.axis("off")
        if k >= n:
            continue
        ax.imshow(geo.image.values[k], cmap="gray_r", extent=(-ext / 2, ext / 2, -ext / 2, ext / 2))
        ax.set_title(f"{geo.family.values[k]}\n{float(geo.angle_deg.values[k]):.0f} deg", fontsize=6)
    fig.suptitle(f"geometries (first {n} of {geo.sizes['geometry']}), {ext:.2g} L_ref across; flow left to right",
                 fontsize=9)
    fig.tight_layout()
    return fig


def plot_mesh_domain(fv, spec):
    """The computational domain, its boundary conditions and the mesh near the body
    (paper Fig. meshanddomain)."""
    from matplotlib.collections import LineCollection


    t = np.c_[-fv.face_normal[:, 1], fv.face_normal[:, 0]] * (0.5 * fv.face_length)[:, None]
    seg = np.stack([fv.face_mid - t, fv.face_mid + t], axis=1)
    n_int = fv.n_interior
    bc = {"inlet": "velocity inlet u = 1, v = 0 (characteristic)", "lateral": "far field u = 1, v = 0 (characteristic)",
          "outlet": "pressure outlet p = p_inf (characteristic)", "wall": "no-slip adiabatic wall"}
    colours = {"inlet": "tab:blue", "lateral": "tab:green", "outlet": "tab:red", "wall": "k"}
    fig, axes = subplots(1, 2, figsize=(13, 5.2), gridspec_kw={"width_ratios": [1.35, 1]})
    for ax, zoom in zip(axes, (False, True)):
        ax.add_collection(LineCollection(seg[:n_int], lw=0.15 if not zoom else 0.3, color="0.55"))
        for k, name in enumerate(BOUNDARIES):
            sel = np.flatnonzero(fv.boundary_kind == k) + n_int
            ax.add_collection(LineCollection(seg[sel], lw=2.5 if not zoom else 1.5, color=colours[name],
                                             label=f"{name}: {bc[name]}"))
        if zoom:
            ax.set(xlim=(-1.5, 4.0), ylim=(-2.0, 2.0), title="mesh near the body")
        else:
            ax.set(xlim=(-spec.upstream - 1, spec.downstream + 1), ylim=(-spec.lateral - 1, spec.lateral + 1),
                   title=f"domain: {spec.upstream:g} c upstream, {spec.downstream:g} c downstream, "
                         f"{spec.lateral:g} c each side; {fv.n_cells} cells")
            ax.legend(fontsize=7, loc="lower left")
        ax.set_aspect("equal")
        ax.set(xlabel="x / c (-)", ylabel="y / c (-)")
    fig.tight_layout()
    return fig


def plot_cdcl_histories(cases: dict):
    """Instantaneous C_D and C_L of the circular cylinder and an elliptical cylinder at several angles
    (paper Fig. CdCl); ``cases``: title -> case dataset."""
    fig, axes = subplots(len(cases), 1, figsize=(8, 2.0 * len(cases)), squeeze=False, sharex=True)
    for ax, (title, ds) in zip(axes[:, 0], cases.items()):
        ax.plot(ds.time, ds.cd, lw=0.9, label="C_D")
        ax.plot(ds.time, ds.cl, lw=0.9, label="C_L")
        st = float(ds.strouhal)
        ax.set_title(f"{title}: mean C_D {float(ds.cd_mean):.3f}, mean C_L {float(ds.cl_mean):+.3f}"
                     + (f", St {st:.3f}" if st > 0 else ""), fontsize=9)
        ax.set_ylabel("coefficient (-)", fontsize=8)
        hi = float(max(ds.cd.isel(time=slice(len(ds.time) // 5, None)).max(), 0.5))
        lo = float(min(ds.cl.isel(time=slice(len(ds.time) // 5, None)).min(), -0.5))
        ax.set_ylim(lo - 0.2, hi + 0.3)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time t/t* (-)", fontsize=8)
    fig.tight_layout()
    return fig


def plot_grid_study(runs: dict, v, literature: dict):
    """Grid study: each quantity against the relative cell size h / h_finest, with the Richardson
    extrapolation (h = 0) and the published band."""

    panels = [(re, q) for re in v.grid_reynolds for q in ("cd_mean", "strouhal")
              if q in literature.get(re, {}) and (q == "cd_mean" or (re, 0) in runs and float(runs[(re, 0)].strouhal) > 0)]
    fig, axes = subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for ax, (re, q) in zip(axes[0], panels):
        levels = [k for k in range(v.grid_levels) if (re, k) in runs]
        h = np.array([v.grid_ratio ** (v.grid_levels - 1 - k) for k in levels])
        vals = [float(runs[(re, k)][q]) for k in levels]
        ax.plot(h, vals, "o-", label="ours")
        if len(vals) >= 3:
            rr = richardson(vals, v.grid_ratio)
            ax.plot([0.0], [rr.extrapolated], "k*", ms=10, label=f"Richardson (p = {rr.order:.2f})")
        lo, hi, _ = literature[re][q]
        ax.axhspan(lo, hi, color="tab:green", alpha=0.25, label="literature")
        ax.set(xlabel="cell size h / h_finest (-)", ylabel=f"{'mean C_D' if q == 'cd_mean' else 'Strouhal'} (-)",
               title=f"cylinder Re {re:g}: {'drag' if q == 'cd_mean' else 'shedding frequency'}")
        ax.set_xlim(left=-0.1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_labels(labels: xr.Dataset):
    """Time-averaged C_D and C_L of the CFD dataset by family and orientation."""
    fig, axes = subplots(1, 2, figsize=(11, 4))
    fams = sorted(set(map(str, labels.family.values)))
    for fam in fams:
        sel = labels.family.values == fam
        axes[0].scatter(labels.angle_deg.values[sel], labels.cd_mean.values[sel], label=fam, s=18)
        axes[1].scatter(labels.angle_deg.values[sel], labels.cl_mean.values[sel], label=fam, s=18)
    axes[0].set(xlabel="angle to the flow (deg)", ylabel="mean C_D (-)", title="CFD labels: drag")
    axes[1].set(xlabel="angle to the flow (deg)", ylabel="mean C_L (-)", title="CFD labels: lift")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


