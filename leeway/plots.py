"""Figures of pipeline results, written atomically as PNG.

Figures are built with matplotlib's object API (``matplotlib.figure.Figure``), which needs no
backend and no pyplot state: importing this module leaves matplotlib's global backend alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from leeway.io import atomic_path


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})


def subplots(nrows: int = 1, ncols: int = 1, figsize=None, **kw):
    """``pyplot.subplots`` without pyplot: a backend-free Figure and its axes."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def plot_observations(obs: xr.Dataset, max_tracks: int = 12):
    """Tracks of an observations dataset (the contract: CF trajectories) in their frames, and the
    10 m wind and current along the first one."""
    fig, axes = subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.1, 1]})
    ax = axes[0]
    edges = np.concatenate([[0], np.cumsum(obs.rowSize.values)])
    rows = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
    for i, r in enumerate(rows[:max_tracks]):
        e, n = obs.east_m.values[r], obs.north_m.values[r]
        ax.plot(e, n, lw=1.2, label=str(obs.trajectory_id.values[i]))
        ax.plot(e[0], n[0], "k.", ms=5)
    more = f" (first {max_tracks} of {len(rows)})" if len(rows) > max_tracks else ""
    ax.set(xlabel="east (m)", ylabel="north (m)", title=f"observed tracks{more} (dots: first fix)", aspect="equal")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax2 = axes[1]
    r = rows[0]
    t = (obs.time.values[r] - obs.time.values[r][0]) / np.timedelta64(1, "s") \
        if np.issubdtype(obs.time.dtype, np.datetime64) else obs.time.values[r] - obs.time.values[r][0]
    ax2.plot(t, obs.wind_east_mps.values[r], lw=0.6, label="wind 10 m east")
    ax2.plot(t, obs.wind_north_mps.values[r], lw=0.6, label="wind 10 m north")
    ax2.plot(t, 10 * obs.current_east_mps.values[r], lw=1.2, label="current east x10")
    ax2.plot(t, 10 * obs.current_north_mps.values[r], lw=1.2, label="current north x10")
    ax2.set(xlabel=f"time since the first sample of {obs.trajectory_id.values[0]} (s)", ylabel="velocity (m/s)",
            title="forcing")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_cnn_curves(results: dict):
    """Training and validation MSE/MAE per epoch of every CNN variant (paper Fig. CNN_Loss)."""
    fig, axes = subplots(1, 2, figsize=(11, 4))
    for i, (name, res) in enumerate(results.items()):
        col = f"C{i}"
        for ax, metric in zip(axes, ("mse", "mae")):
            ax.plot(res.history[f"train_{metric}"], color=col, lw=0.9, label=f"{name} train")
            ax.plot(res.history[f"val_{metric}"], color=col, lw=0.9, ls="--", label=f"{name} val")
    for ax, metric in zip(axes, ("MSE", "MAE")):
        ax.set(xlabel="epoch (-)", ylabel=f"{metric} of C_D, C_L (-)", yscale="log",
               title=f"CNN training and validation {metric}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return fig


def plot_cnn_scatter(results: dict):
    """True vs predicted validation C_D and C_L (paper Figs. Val-CNN, Val-AttCNN)."""
    fig, axes = subplots(len(results), 2, figsize=(8, 3.6 * len(results)), squeeze=False)
    for row, (name, res) in zip(axes, results.items()):
        for ax, j, lab in zip(row, (0, 1), ("C_D", "C_L")):
            t, pr = res.val_true[:, j], res.val_pred[:, j]
            ax.scatter(t, pr, s=18)
            lo, hi = float(min(t.min(), pr.min())), float(max(t.max(), pr.max()))
            ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
            ax.set(xlabel=f"true {lab} (-)", ylabel=f"predicted {lab} (-)", title=f"{name}: validation {lab}")
            ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_object_coefficients(ds: xr.Dataset, names: list[str]):
    """The objects' silhouettes as the CNN saw them, with their predicted C_D and C_L."""
    n = ds.sizes["object"]
    fig, axes = subplots(1, n, figsize=(2.6 * n, 3.0))
    for ax, i in zip(np.atleast_1d(axes), range(n)):
        ax.imshow(ds.image.values[i], cmap="gray")
        ax.set_title(f"{names[i]}\nC_D {float(ds.cd[i]):.3f}  C_L {float(ds.cl[i]):+.3f}", fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    return fig


def plot_training_curves(curves_csv: str, label: str):
    """Training and validation MSE (standardised units) per epoch, one panel per protocol;
    one colour per t_h, the mean over the five folds."""
    import io

    import pandas as pd

    df = pd.read_csv(io.StringIO(curves_csv))
    protocols = list(dict.fromkeys(df.protocol))
    fig, axes = subplots(1, len(protocols), figsize=(5.5 * len(protocols), 4), squeeze=False)
    for ax, pr in zip(axes[0], protocols):
        for i, (th, g) in enumerate(df[df.protocol == pr].groupby("t_h_s")):
            m = g.groupby("epoch")[["train_loss", "val_loss"]].mean()
            ax.plot(m.index, m.train_loss, color=f"C{i}", lw=1, label=f"t_h = {th} s train")
            ax.plot(m.index, m.val_loss, color=f"C{i}", lw=1, ls="--", label=f"t_h = {th} s validation")
        ax.set(xlabel="epoch (-)", ylabel="MSE, standardised (-)", yscale="log", title=f"{label}: {pr} protocol")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return fig


def plot_curve_fit_coefficients(coefs: dict, terms: list[str]):
    """Fitted curve-fit coefficients per fold, t_h and protocol (east filled, north open markers)."""
    protocols = list(dict.fromkeys(pr for pr, _ in coefs))
    fig, axes = subplots(len(protocols), len(terms), figsize=(3.6 * len(terms), 3 * len(protocols)),
                             squeeze=False)
    for r, pr in enumerate(protocols):
        ths = sorted(th for p_, th in coefs if p_ == pr)
        for c, term in enumerate(terms):
            ax = axes[r, c]
            for i, th in enumerate(ths):
                co = coefs[(pr, th)]                       # (fold, term, xy)
                x = np.arange(co.shape[0]) + 0.15 * (i - len(ths) / 2)
                ax.plot(x, co[:, c, 0], "o", color=f"C{i}", ms=4, label=f"t_h = {th} s")
                ax.plot(x, co[:, c, 1], "o", mfc="none", color=f"C{i}", ms=4)
            ax.set(title=f"{pr}: c ({term})", xlabel="fold: held-out object (-)",
                   ylabel="coefficient (east filled, north open)")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6)
    fig.tight_layout()
    return fig


def plot_lead_time(panels: dict, t_h: float):
    """RMSE vs lead time with bootstrap intervals, one panel per (protocol, forcing mode): every
    learned model (solid) and every baseline (dashed, black/grey).

    ``panels[(protocol, mode)] = [Score, ...]`` (:class:`leeway.evaluation.drift.Score`)."""
    keys = list(panels)
    protocols = list(dict.fromkeys(k[0] for k in keys))
    modes = list(dict.fromkeys(k[1] for k in keys))
    fig, axes = subplots(len(protocols), len(modes), figsize=(5.2 * len(modes), 3.8 * len(protocols)),
                             squeeze=False, sharey=True)
    for r, pr in enumerate(protocols):
        for c, mode in enumerate(modes):
            ax = axes[r, c]
            n_base = 0
            for i, s in enumerate(panels[(pr, mode)]):
                if s.kind == "baseline":
                    style = dict(color=("k", "0.4", "tab:olive", "0.65")[n_base % 4],
                                 ls=("--", ":", "-.", (0, (5, 1)))[n_base % 4], lw=1.6)
                    n_base += 1
                else:
                    style = dict(color=f"C{i}", lw=1.2)
                ax.plot(s.lead_s, s.rmse, marker="o", ms=2.5, label=s.label, **style)
                ax.fill_between(s.lead_s, s.lo, s.hi, color=style["color"], alpha=0.12, lw=0)
            ax.set(xlabel="lead time after the last fix (s)", ylabel="RMSE (m)", yscale="log",
                   title=f"{pr} protocol, {mode} forcing, t_h = {t_h:g} s")
            ax.grid(alpha=0.3, which="both")
    handles, lbls = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, lbls, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig


def plot_trajectories(tracks: dict, t_h: float, labels: dict[str, str], names: dict[str, str], lead_s: float):
    """Per held-out object: the observed test track and each model's forecast positions
    ``lead_s`` after every origin (paper Figs. 12-16).

    ``tracks[object] = {"truth": (N, 2), model: (N, 2), ...}`` (east, north in m)."""
    n = len(tracks)
    cols = min(n, 3)                                        # laid out for a page: at most three across
    rows = -(-n // cols)
    fig, axes = subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows + 0.6), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, (oid, tr) in zip(axes.flat, tracks.items()):
        ax.plot(tr["truth"][:, 0], tr["truth"][:, 1], "k-", lw=2, label="observed (GPS)")
        for i, (model, xy) in enumerate((m, v) for m, v in tr.items() if m != "truth"):
            ax.plot(xy[:, 0], xy[:, 1], "-", color=f"C{i}", lw=1, label=labels.get(model, model))
        ax.set(xlabel="east (m)", ylabel="north (m)", title=names.get(oid, oid))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    handles, lbls = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, lbls, loc="lower center", ncol=min(len(lbls), 5), fontsize=8, frameon=False)
    fig.suptitle(f"Held-out test halves, t_h = {t_h:g} s: forecasts {lead_s:g} s ahead of each origin")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def plot_model_inputs(tracks: list, names: list[str], max_tracks: int = 8):
    """The models' numeric inputs against time (the paper's figure of the inputs): 10 m wind and
    current along the first track, and the magnitudes of Table I's air and water drag and lift
    per track (``tracks``: :class:`leeway.data.windows.Track`; ``names`` per object)."""
    fig, axes = subplots(4, 1, figsize=(10, 9.5), sharex=True)
    w = tracks[0]
    t0 = w.t - w.t[0]
    axes[0].plot(t0, w.x[:, 0], lw=0.7, label="east")
    axes[0].plot(t0, w.x[:, 1], lw=0.7, label="north")
    axes[0].set(ylabel="10 m wind (m/s)", title="forcing, and the Table I forces it exerts on each object")
    axes[1].plot(t0, w.x[:, 2], lw=1.0, label="east")
    axes[1].plot(t0, w.x[:, 3], lw=1.0, label="north")
    axes[1].set(ylabel="current (m/s)")
    for i, tr in enumerate(tracks[:max_tracks]):
        t = tr.t - tr.t[0]
        air = np.hypot(tr.x[:, 4] + tr.x[:, 8], tr.x[:, 5] + tr.x[:, 9])
        water = np.hypot(tr.x[:, 6] + tr.x[:, 10], tr.x[:, 7] + tr.x[:, 11])
        axes[2].plot(t, air, lw=0.7, color=f"C{i}", label=names[tr.obj])
        axes[3].plot(t, water, lw=0.7, color=f"C{i}", label=names[tr.obj])
    for ax in axes[2:]:   # the causal velocity of the first samples rests on 1-2 fixes: clip its spikes
        top = max(float(np.percentile(np.concatenate([ln.get_ydata() for ln in ax.get_lines()]), 99.5)), 1e-6)
        ax.set_ylim(0, 1.15 * top)
    axes[2].set(ylabel="|air drag + lift| (N)")
    axes[3].set(ylabel="|water drag + lift| (N)", xlabel="time since the track's first sample (s); force axes clipped "
                "at the 99.5th percentile (the first samples' velocity rests on 1-2 fixes)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[1].legend(fontsize=7, loc="upper right")
    axes[2].legend(fontsize=7, loc="upper right", ncol=3)
    fig.tight_layout()
    return fig


def plot_calibration(ds: xr.Dataset):
    """Coverage of the 50/90 % areas against lead, per forcing mode: one line per t_h and ensemble."""
    modes = list(ds.mode.values)
    fig, axes = subplots(1, len(modes), figsize=(5.5 * len(modes), 4.2), squeeze=False, sharey=True)
    colours = dict(zip(ds.t_h.values, ["C0", "C1", "C2", "C3", "C4", "C5"]))
    for ax, mode in zip(axes[0], modes):
        for q in ds.level.values:
            ax.axhline(q, color="0.6", lw=0.8, ls=":")
        for th in ds.t_h.values:
            lead = ds.lead_s.sel(t_h=th).values
            for ens, ls in zip(ds.ensemble.values, ("-", "--")):
                for q, mk in zip(ds.level.values, ("o", "s")):
                    ax.plot(lead, ds.coverage.sel(t_h=th, mode=mode, ensemble=ens, level=q), ls=ls, marker=mk, ms=3,
                            color=colours[th], label=f"{ens}, t_h {th} s" if q == ds.level.values[-1] else None)
        ax.set(xscale="log", xlabel="lead time (s)", title=f"forcing: {mode}", ylim=(0, 1))
    axes[0, 0].set_ylabel("fraction of true positions inside (-)")
    axes[0, -1].legend(fontsize=7, ncol=2, title="solid: fit, dashed: table; o 50 %, s 90 %", title_fontsize=7)
    fig.suptitle("Search-area calibration on the lake hold-out (dotted: nominal 50 % and 90 %)")
    return fig
