"""The forecast chart a planner acts on (``forecast.png``): land and coastline (GSHHG through
roaring-landmask), a grid in degrees and minutes, a scale bar in km and nautical miles, north up,
the members' tracks and end positions by status, the median track with its times, the 50 % and 90 %
search areas at the end labelled in km2 and NM2, the datum (the median of the members afloat at the end,
or the afloat member nearest it where the median is on land)
and the last fix in degrees and decimal minutes, dated UTC time labels that do not pile up, and the legend
below the chart, off the data. Sized for A4 (7.5 in wide)."""

from __future__ import annotations

import numpy as np

from leeway.utc import format_utc

KM_PER_DEG = 111.195
NM_KM = 1.852
STEPS_DEG = (1 / 60, 2 / 60, 5 / 60, 10 / 60, 15 / 60, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0)


def deg_min(value: float, pos: str, neg: str) -> str:
    hemi = pos if value >= 0 else neg
    a = abs(value) + 1e-9
    d = int(a)
    m = (a - d) * 60
    return f"{d}°{m:02.0f}'{hemi}" if round(m) < 60 else f"{d + 1}°00'{hemi}"


def deg_dmin(value: float, pos: str, neg: str) -> str:
    """Degrees and decimal minutes, as a position is read out on the radio: 59°57.00'N."""
    hemi = pos if value >= 0 else neg
    a = round(abs(value) * 60, 2)
    d, m = divmod(a, 60)
    return f"{int(d)}°{m:05.2f}'{hemi}"


def pct(share: float) -> str:
    """A share as a planner reads it: 18%, or 0.2% (one member of 500 is not 0%)."""
    return f"{share:.0%}" if share >= 0.01 or share == 0 else f"{share:.1%}"


def when(posix: float) -> str:
    """A dated UTC label: 15 Jun 14:00Z."""
    from datetime import UTC, datetime

    return datetime.fromtimestamp(round(float(posix)), UTC).strftime("%d %b %H:%MZ")


def datum(res, land: bool = True) -> tuple[float, float, int, bool]:
    """(lat, lon, members, moved) of the end's datum: the median position of the members still
    afloat (active), or of all of them when none is. Members afloat around an island or in a bay
    can have their median on land: then (with ``land``, the forecast's coastline) the datum is the
    afloat member nearest that median, never a position on land, and ``moved`` says so."""
    from leeway.forecast.land import ACTIVE, on_land

    afloat = res.status[-1] == ACTIVE
    sel = afloat if afloat.any() else np.ones_like(afloat)
    lat, lon = float(np.median(res.lat[-1, sel])), float(np.median(res.lon[-1, sel]))
    if not (land and afloat.any() and bool(on_land(lat, lon)[0])):
        return lat, lon, int(sel.sum()), False
    k = np.cos(np.deg2rad(lat))
    i = np.flatnonzero(sel)[np.argmin(np.hypot(res.lat[-1, sel] - lat, k * (res.lon[-1, sel] - lon)))]
    return float(res.lat[-1, i]), float(res.lon[-1, i]), int(sel.sum()), True


def _ticks(lo: float, hi: float, n: int = 6) -> np.ndarray:
    step = next((s for s in STEPS_DEG if (hi - lo) / s <= n), STEPS_DEG[-1])
    return np.arange(np.ceil(lo / step) * step, hi + 1e-9, step)


def _nice(x: float) -> float:
    e = 10 ** np.floor(np.log10(x))
    return float(max(v for v in (1, 2, 5, 10) if v * e <= x) * e)


def extent(res, pad: float = 0.15):
    """(lat_lo, lat_hi, lon_lo, lon_hi) of the chart: every member and area, padded, >= 2 km."""
    lat, lon = res.lat, res.lon
    lat_c = float(np.median(lat[0]))
    k = np.cos(np.deg2rad(lat_c))
    la_lo, la_hi, lo_lo, lo_hi = lat.min(), lat.max(), lon.min(), lon.max()
    for areas in res.areas[1:]:
        for poly, _ in areas.values():
            x0, y0, x1, y1 = poly.bounds
            la_lo, la_hi, lo_lo, lo_hi = min(la_lo, y0), max(la_hi, y1), min(lo_lo, x0), max(lo_hi, x1)
    half = max((la_hi - la_lo) / 2, (lo_hi - lo_lo) * k / 2, 1.0 / KM_PER_DEG) * (1 + pad)
    mid_la, mid_lo = (la_lo + la_hi) / 2, (lo_lo + lo_hi) / 2
    return mid_la - half, mid_la + half, mid_lo - half / k, mid_lo + half / k


def plot_chart(res, land: bool = True):
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path
    from matplotlib.ticker import FixedLocator, FuncFormatter

    from leeway.forecast.land import OUTSIDE, STRANDED, on_land
    from leeway.forecast.units import KM2_PER_NM2, wrap_lon
    from leeway.plots import subplots

    la_lo, la_hi, lo_lo, lo_hi = extent(res)
    lat0 = 0.5 * (la_lo + la_hi)
    k = np.cos(np.deg2rad(lat0))
    fig, ax = subplots(1, 1, figsize=(7.5, 9.4))
    ax.set_facecolor("#dcecf7")
    if land:
        n = 500
        lats, lons = np.linspace(la_lo, la_hi, n), np.linspace(lo_lo, lo_hi, n)
        LO, LA = np.meshgrid(lons, lats)
        mask = on_land(LA, LO).astype(float)
        if mask.any():
            ax.imshow(mask, origin="lower", extent=(lo_lo, lo_hi, la_lo, la_hi), aspect="auto", zorder=0,
                      cmap=ListedColormap(["#dcecf7", "#e8dcc0"]), vmin=0, vmax=1, interpolation="nearest")
            ax.contour(lons, lats, mask, levels=[0.5], colors="#5a4a2a", linewidths=0.8, zorder=1)
    edges = {}
    for f in (res.forcing.wind, res.forcing.current):     # the forcing grids' edges, where they are in view
        if f.gridded and not f.global_lon:
            box = (float(f.lat[0]), float(f.lat[-1]), float(f.lon[0]), float(f.lon[-1]))
            in_view = (la_lo < box[0] < la_hi or la_lo < box[1] < la_hi) and box[2] < lo_hi and box[3] > lo_lo \
                or (lo_lo < box[2] < lo_hi or lo_lo < box[3] < lo_hi) and box[0] < la_hi and box[1] > la_lo
            if in_view:
                edges.setdefault(box, []).append(f.what)
    for (b0, b1, b2, b3), whats in edges.items():
        ax.plot([b2, b3, b3, b2, b2], [b0, b0, b1, b1, b0], ls="--", color="tab:purple", lw=0.9, zorder=1,
                label=f"{' and '.join(whats)} grid edge")
    m = res.lat.shape[1]
    for j in np.linspace(0, m - 1, min(m, 150)).astype(int):
        ax.plot(res.lon[:, j], res.lat[:, j], color="0.6", lw=0.4, alpha=0.7, zorder=2)
    end = res.status[-1]
    for code, colour, marker, name in ((0, "0.35", ".", "active"), (STRANDED, "tab:red", "x", "stranded"),
                                       (OUTSIDE, "tab:purple", "s", "left the forcing domain")):
        sel = end == code
        if sel.any():
            ax.scatter(res.lon[-1, sel], res.lat[-1, sel], s=6 if code == 0 else 14, marker=marker, color=colour,
                       zorder=3, lw=0.8, label=f"members at +{_h(res):g} h: {int(sel.sum())} {name}")
    if len(res.areas) > 1:
        for q, colour in ((0.9, "tab:orange"), (0.5, "tab:red")):
            poly, km2 = res.areas[-1][q]
            sea = "sea " if "sea only" in (res.area_basis[-1] if res.area_basis else "") else ""
            parts = [g for g in (poly.geoms if hasattr(poly, "geoms") else [poly]) if not g.is_empty]
            if not parts:
                continue
            for i, part in enumerate(parts):          # the area at sea: its land cut out (holes, pieces)
                ax.add_patch(PathPatch(Path.make_compound_path(*[Path(np.asarray(r.coords)) for r in
                                                                 [part.exterior, *part.interiors]]),
                                       facecolor=colour, alpha=0.15, lw=0, zorder=3))
                x, y = part.exterior.xy
                ax.plot(x, y, color=colour, lw=1.8, zorder=4, label=None if i else (
                    f"{int(q * 100)} % area +{_h(res):g} h: {km2:.3g} km² {sea}({km2 / KM2_PER_NM2:.3g} NM²)"))
            x, y = max(parts, key=lambda g: g.area).exterior.xy
            top = int(np.argmax(y))
            ax.annotate(f"{int(q * 100)} %: {km2:.3g} km² / {km2 / KM2_PER_NM2:.3g} NM²", (x[top], y[top]),
                        xytext=(0, 4), textcoords="offset points", ha="center", va="bottom", fontsize=8,
                        color=colour, fontweight="bold", zorder=6)
    med_lat, med_lon = res.median
    ax.plot(med_lon, med_lat, "k-", lw=2.0, zorder=5, label="ensemble median track")
    every = max(1, int(np.ceil((len(res.time) - 1) / 8)))
    # labels where they do not cover one another (a stranded or slow median stops moving): boxes in axes
    # fractions, the text ~0.0088 of the width per character and 0.024 of the height; the last label always,
    # right, left or above its point, whichever is free
    frac = lambda x, y: ((x - lo_lo) / (lo_hi - lo_lo), (y - la_lo) / (la_hi - la_lo))
    boxes = []
    picks = list(range(every, len(res.time), every))
    if picks and picks[-1] != len(res.time) - 1:
        picks.append(len(res.time) - 1)
    for n_, i in enumerate(picks):
        ax.plot(med_lon[i], med_lat[i], "ko", ms=3.5, zorder=5)
        text = f"+{(res.time[i] - res.time[0]) / 3600:g} h {when(res.time[i])}"
        fx, fy = frac(med_lon[i], med_lat[i])
        w, h = 0.0088 * len(text) + 0.01, 0.026
        places = [((5, -3), "left", "top", (fx, fy - h, fx + w, fy))]
        if n_ == len(picks) - 1:
            places += [((-5, -3), "right", "top", (fx - w, fy - h, fx, fy)),
                       ((5, 6), "left", "bottom", (fx, fy + 0.01, fx + w, fy + 0.01 + h))]
        free = [p for p in places if not any(p[3][0] < b[2] and b[0] < p[3][2] and p[3][1] < b[3] and b[1] < p[3][3]
                                             for b in boxes)]
        if not free and n_ != len(picks) - 1:
            continue
        offset, ha, va, box = (free or places)[0]
        boxes.append(box)
        ax.annotate(text, (med_lon[i], med_lat[i]), xytext=offset, textcoords="offset points", fontsize=7.5, zorder=6,
                    ha=ha, va=va, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75})
    for j, sg in enumerate(res.stranding()["segments"][:5]):      # where members strand, and how many
        la_c, lo_c = sg["centre"]
        ax.plot(lo_c, la_c, marker="o", ms=11, mfc="none", mec="darkred", mew=2, zorder=6, ls="none",
                label="where members strand: share, first stranding" if j == 0 else None)
        ax.annotate(f"{pct(sg['share'])} from +{(sg['first_s'] - res.time[0]) / 3600:g} h", (lo_c, la_c),
                    xytext=(6, 6), textcoords="offset points", fontsize=7.5, color="darkred", fontweight="bold", zorder=7,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75})
    d_lat, d_lon, d_n, moved = datum(res, land)
    ax.plot(d_lon, d_lat, marker="D", color="gold", ms=8, mec="k", zorder=7, ls="none",
            label=f"datum +{_h(res):g} h {when(res.time[-1])}  {deg_dmin(d_lat, 'N', 'S')} "
                  f"{deg_dmin(float(wrap_lon(d_lon)), 'E', 'W')} "
                  + (f"(the afloat member nearest the median of {d_n}, which is on land)" if moved else
                     f"(median of {d_n} afloat)"))
    ax.plot(res.lon[0, 0], res.lat[0, 0], marker="*", color="tab:blue", ms=15, mec="k", zorder=7, ls="none",
            label=f"last fix {when(res.time[0])}  {deg_dmin(res.lat[0, 0], 'N', 'S')} "
                  f"{deg_dmin(float(wrap_lon(res.lon[0, 0])), 'E', 'W')}")
    ax.set_xlim(lo_lo, lo_hi)
    ax.set_ylim(la_lo, la_hi)
    ax.set_aspect(1 / k)
    ax.yaxis.set_major_locator(FixedLocator(_ticks(la_lo, la_hi)))
    ax.xaxis.set_major_locator(FixedLocator(_ticks(lo_lo, lo_hi)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: deg_min(v, "N", "S")))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: deg_min(float(wrap_lon(v)), "E", "W")))
    ax.tick_params(labelsize=8.5)
    ax.grid(color="0.4", lw=0.4, alpha=0.5, zorder=1)
    _scale_bar(ax, la_lo, la_hi, lo_lo, lo_hi, k)
    ax.annotate("N", xy=(0.95, 0.97), xytext=(0.95, 0.89), xycoords="axes fraction", ha="center", va="center",
                fontsize=12, fontweight="bold", arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5}, zorder=8)
    c = res.counts()
    ax.set_title(f"{res.object_id or res.category.key} ({res.category.key}), {res.model}: {res.settings.members} members, "
                 f"+{_h(res):g} h from {format_utc(res.time[0], 0)[:16]}Z\n"
                 f"{c['active']} active, {c['stranded']} stranded, {c['outside_domain']} left the forcing domain; "
                 "forcing-forecast"
                 + "".join(f"\n{f.source}" for f in (res.forcing.wind, res.forcing.current) if f.fallback),
                 fontsize=10)
    # the legend below the chart, off the data
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, framealpha=0.95)
    fig.tight_layout()
    return fig


def _scale_bar(ax, la_lo, la_hi, lo_lo, lo_hi, k):
    """A scale bar in km with its length in nautical miles, bottom left."""
    width_km = (lo_hi - lo_lo) * KM_PER_DEG * k
    km = _nice(width_km / 4)
    x0 = lo_lo + 0.05 * (lo_hi - lo_lo)
    y0 = la_lo + 0.05 * (la_hi - la_lo)
    dx = km / (KM_PER_DEG * k)
    from matplotlib.patches import Rectangle

    # on a white card, so that it reads on land and sea alike; alternate black and white quarters, outlined
    pad_x, pad_y = 0.02 * (lo_hi - lo_lo), 0.012 * (la_hi - la_lo)
    ax.add_patch(Rectangle((x0 - pad_x, y0 - pad_y), dx + 2 * pad_x, 4.2 * pad_y, fc="white", ec="0.3", lw=0.6,
                           alpha=0.9, zorder=8))
    for q in range(4):
        ax.add_patch(Rectangle((x0 + q * dx / 4, y0 - 0.25 * pad_y), dx / 4, 0.5 * pad_y, fc="k" if q % 2 == 0 else "w",
                               ec="k", lw=0.8, zorder=9))
    ax.annotate(f"{km:g} km ({km / NM_KM:.3g} NM)", (x0 + dx / 2, y0 + 0.5 * pad_y), xytext=(0, 2),
                textcoords="offset points", ha="center", va="bottom", fontsize=8.5, zorder=9)


def _h(res) -> float:
    return round((res.time[-1] - res.time[0]) / 3600, 2)
