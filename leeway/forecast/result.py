"""What a forecast returns: the members, their status, the search areas, stranding and provenance,
with the outputs a user opens elsewhere (:mod:`leeway.forecast.output`, :mod:`leeway.forecast.chart`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from leeway.data.readers.forcing import Forcing
from leeway.forecast.land import STATUS_MEANINGS, STRANDED
from leeway.forecast.trajectory_ensemble import EnsembleSettings
from leeway.forecast.units import KM2_PER_NM2
from leeway.leeway_table import LeewayCategory

FORCING_MODE = "forcing-forecast"   # the forcing files *are* the forecast: nothing after the last fix but them


@dataclass
class ForecastResult:
    """Positions of every member at every output time (the last fix first), their status codes
    (:data:`leeway.forecast.land.STATUS_MEANINGS`), and the 50/90 % areas per output time."""

    category: LeewayCategory
    object_id: str
    time: np.ndarray            # (K,) POSIX s, the last fix first
    lat: np.ndarray             # (K, M)
    lon: np.ndarray             # (K, M) continuous about the fix (the outputs wrap them)
    settings: EnsembleSettings
    forcing: Forcing
    areas: list = field(default_factory=list)   # per output time: {level: (Polygon lon/lat, km2)}
    area_basis: list = field(default_factory=list)   # per output time: which members the areas hold, sea only or not
    model: str = "table"
    info: dict = field(default_factory=dict)    # where the law came from (fitted fold, new object's CNN, residual...)
    status: np.ndarray | None = None            # (K, M) uint8 status codes; None: all active

    def __post_init__(self):
        if self.status is None:
            self.status = np.zeros(self.lat.shape, np.uint8)

    @property
    def median(self) -> tuple[np.ndarray, np.ndarray]:
        return np.median(self.lat, axis=1), np.median(self.lon, axis=1)

    @property
    def members(self) -> int:
        return int(self.lat.shape[1])

    @property
    def hours(self) -> float:
        return round((self.time[-1] - self.time[0]) / 3600, 2)

    def counts(self) -> dict[str, int]:
        """Members by their status at the end: active, stranded, outside_domain."""
        last = self.status[-1]
        return {name: int(np.sum(last == code)) for code, name in enumerate(STATUS_MEANINGS.split())}

    def stranding(self, link_km: float = 1.0) -> dict:
        """``fraction`` (K,) of the members stranded at each output time, ``time`` (M,) when each
        member first stranded (POSIX s of the output time; NaN: never), and ``segments``: the stretches
        of coast they stranded on (:func:`leeway.forecast.areas.stranding_segments`), largest first."""
        from leeway.forecast.areas import stranding_segments

        st = self.status == STRANDED
        first = np.where(st.any(axis=0), self.time[np.argmax(st, axis=0)], np.nan)
        end = st[-1]
        segments = stranding_segments(self.lat[-1, end], self.lon[-1, end], first[end], self.members, link_km)
        return {"fraction": st.mean(axis=1), "time": first, "segments": segments}

    def stranding_lines(self) -> list[str]:
        """The stranding summary a planner reads: per stretch of coast, its ends, length, share of
        the members and the first and median stranding time."""
        from leeway.forecast.chart import deg_dmin, pct, when
        from leeway.forecast.units import wrap_lon

        segs = self.stranding()["segments"]
        if not segs:
            return []
        n = sum(s["members"] for s in segs)
        lines = [f"stranded: {n} of {self.members} members ({pct(n / self.members)}) on {len(segs)} stretch(es) of coast"]
        pos = lambda p: f"{deg_dmin(p[0], 'N', 'S')} {deg_dmin(float(wrap_lon(p[1])), 'E', 'W')}"
        for s in segs[:5]:
            lines.append(f"  {pct(s['share'])} ({s['members']}) on {s['length_km']:.1f} km from {pos(s['start'])} to "
                         f"{pos(s['end'])}; first +{(s['first_s'] - self.time[0]) / 3600:g} h {when(s['first_s'])}, "
                         f"median +{(s['median_s'] - self.time[0]) / 3600:g} h")
        if len(segs) > 5:
            lines.append(f"  and {len(segs) - 5} smaller stretch(es)")
        return lines

    @property
    def provenance(self) -> dict:
        """What made the forecast: model, law, forcing (files and what was read of them), settings, hash."""
        from leeway import __version__
        from leeway.forecast.output import inputs_hash

        s = self.settings
        return {"model": self.model, "category": self.category.key, "law": self.category.description,
                "forcing_mode": FORCING_MODE, "forcing_wind": self.forcing.wind.extent(),
                "forcing_current": self.forcing.current.extent(), "members": s.members, "seed": s.seed,
                "time_step_s": s.dt_s, "inputs_hash": inputs_hash(self), "leeway_version": __version__, **self.info}

    # -- outputs -------------------------------------------------------------------------------
    def to_xarray(self):
        """The CF-1.11 trajectory dataset (discrete sampling geometry) that ``to_netcdf`` writes."""
        from leeway.forecast.output import trajectory_dataset

        return trajectory_dataset(self)

    def to_netcdf(self, path: str | Path) -> Path:
        from leeway.forecast.output import write_trajectory

        write_trajectory(self, path)
        return Path(path)

    def to_geojson(self, path: str | Path | None = None) -> dict:
        """The RFC 7946 FeatureCollection (written to ``path`` if given)."""
        import json

        from leeway.forecast.output import geojson

        gj = geojson(self)
        if path is not None:
            Path(path).write_text(json.dumps(gj, indent=1) + "\n")
        return gj

    def to_kml(self, path: str | Path) -> Path:
        from leeway.forecast.output import write_kml

        write_kml(self, Path(path))
        return Path(path)

    def to_gpx(self, path: str | Path) -> Path:
        from leeway.forecast.output import write_gpx

        write_gpx(self, Path(path))
        return Path(path)

    def plot(self, land: bool = True):
        """The chart (a matplotlib Figure): coastline, members, median track, 50/90 % areas, last fix."""
        from leeway.forecast.chart import plot_chart

        return plot_chart(self, land=land)

    def write(self, out_dir: str | Path, stem: str = "forecast", force: bool = False) -> dict[str, Path]:
        """Every output (nc, geojson, kml, gpx, png) into ``out_dir``, all or none."""
        from leeway.forecast.output import check_targets, write_all

        check_targets(out_dir, stem, force)
        return write_all(self, out_dir, stem)

    def headline(self) -> str:
        """One line: the object, model, members and the 90 % area at the end."""
        a90 = self.areas[-1][0.9][1] if self.areas and self.areas[-1] else 0.0
        if self.model not in ("table", "leeway-fit", "opendrift", "recent-error"):     # a learned model: seconds, m2
            return (f"{self.object_id} ({self.model}), {self.settings.members} members, {FORCING_MODE}: "
                    f"+{self.time[-1] - self.time[0]:g} s 90 % area {a90 * 1e6:.3g} m2")
        return (f"{self.object_id} ({self.category.key}), {self.model}, {self.settings.members} members, {FORCING_MODE}: "
                f"+{self.hours:g} h 90 % area {a90:.3g} km2 ({a90 / KM2_PER_NM2:.3g} NM2)")

    def summary(self, paths: dict | None = None) -> str:
        """The lines `leeway forecast` prints after the headline: last fix, forcing, members' status."""
        from leeway.forecast.chart import deg_min
        from leeway.forecast.units import wrap_lon

        c = self.counts()
        lat0, lon0 = float(self.lat[0, 0]), float(wrap_lon(self.lon[0, 0]))
        lines = [f"last fix {lat0:.5f} N {lon0:.5f} E ({deg_min(lat0, 'N', 'S')} {deg_min(lon0, 'E', 'W')})",
                 f"forcing: {self.forcing.wind.extent()}",
                 f"         {self.forcing.current.extent()}",
                 f"members at the end: {c['active']} active, {c['stranded']} stranded, {c['outside_domain']} left "
                 "the forcing domain"]
        if len(self.area_basis) > 1 and self.area_basis[-1]:
            lines.append(f"search areas at the end: of {self.area_basis[-1]}")
        lines += self.stranding_lines()
        if paths:
            lines.append(f"wrote {', '.join(str(p) for p in paths.values())}")
        return "\n".join(lines)
