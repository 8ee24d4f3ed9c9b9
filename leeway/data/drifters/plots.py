"""Figures of the drifter datasets (backend-free matplotlib, as :mod:`leeway.plots`)."""

from __future__ import annotations

from leeway.plots import subplots


def plot_ocean_set(truth, tracks):
    """The synthetic tracks (true positions, km from release) and one track's true vs modelled forcing."""
    fig, axes = subplots(1, 3, figsize=(16, 4.8), gridspec_kw={"width_ratios": [1.1, 1, 1]})
    types = list(dict.fromkeys(str(t) for t in truth.object_type.values))
    labelled = set()
    for i in range(truth.sizes["track"]):
        j = types.index(str(truth.object_type.values[i]))
        axes[0].plot(truth.east_m.values[i] / 1e3, truth.north_m.values[i] / 1e3, lw=0.8, color=f"C{j}",
                     label=None if j in labelled else types[j])
        labelled.add(j)
    axes[0].plot(0, 0, "k.", ms=6)
    axes[0].set(xlabel="east of release (km)", ylabel="north of release (km)", aspect="equal",
                title="true tracks (each from its own release)")
    axes[0].legend(fontsize=7)
    tid, _, tr, fx = tracks[0]
    h = (tr["t"] - tr["t"][0]) / 3600
    hf = (fx["t"] - tr["t"][0]) / 3600
    for ax, key, name in ((axes[1], "wind", "10 m wind (m/s)"), (axes[2], "current", "surface current (m/s)")):
        for c, lab in ((0, "east"), (1, "north")):
            ax.plot(h, tr[key][:, c], lw=0.8, color=f"C{c}", label=f"truth, {lab}")
            ax.plot(hf, fx[key][:, c], lw=1.0, ls="--", color=f"C{c}", label=f"forcing model, {lab}")
        ax.set(xlabel="hours", ylabel=name, title=f"track {tid}: truth vs what the forecaster gets")
        ax.legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
