"""The lake experiment as a drifter dataset: its observations written in the drifter format.

Each lake object becomes one CF trajectory file (its GPS fixes as latitude/longitude, the
shared 10 m wind and current along it, ``object_type`` its catalogue id) and the catalogue
becomes a type catalogue (every object its own type, with its silhouette for the coefficient CNN
and the OpenDrift category of its kind), so ``ingest_drifters`` .. ``evaluate_drifters`` run on the
lake unchanged (``drifters.raw_dir`` / ``drifters.catalogue`` pointed at the export,
``drifters.sample_interval_s: 1``, ``drifters.t_h`` in seconds).  Its folds are then
leave-one-*object*-out without any of the held-out object's own record in training.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from leeway.errors import ArtifactError


def export_lake(obs: xr.Dataset, objects: list, categories: dict[str, str], out_dir: str | Path) -> list[Path]:
    """Write ``out_dir/<object>.nc`` (one per object) and ``out_dir/catalogue.yaml``; returns the files."""
    out_dir = Path(out_dir)
    if "time_utc" not in obs.variables or "lat" not in obs.variables:
        raise ArtifactError(f"{obs.encoding.get('source', 'observations')}: no time_utc / lat / lon "
                            "(re-run the ingest stage)")
    out_dir.mkdir(parents=True, exist_ok=True)
    t = (obs.time_utc.values.astype("datetime64[ns]") - np.datetime64("1970-01-01T00:00:00", "ns")) / np.timedelta64(1, "s")
    by_id = {o.id: o for o in objects}
    written = []
    for oid in map(str, obs.object.values):
        A = lambda sn, u: {"standard_name": sn, "units": u}
        ds = xr.Dataset(
            {"lat": ("time", obs.lat.sel(object=oid).values, A("latitude", "degrees_north")),
             "lon": ("time", obs.lon.sel(object=oid).values, A("longitude", "degrees_east")),
             "u10": ("time", obs.wind_east_mps.values, {**A("eastward_wind", "m s-1"), "height": "10 m"}),
             "v10": ("time", obs.wind_north_mps.values, {**A("northward_wind", "m s-1"), "height": "10 m"}),
             "uo": ("time", obs.current_east_mps.values, A("eastward_sea_water_velocity", "m s-1")),
             "vo": ("time", obs.current_north_mps.values, A("northward_sea_water_velocity", "m s-1"))},
            coords={"time": ("time", t, {"standard_name": "time", "units": "seconds since 1970-01-01T00:00:00Z"})},
            attrs={"Conventions": "CF-1.11", "featureType": "trajectory", "object_type": oid, "trajectory_id": oid,
                   "source": "the lake observations (stage ingest), written in the drifter format"})
        path = out_dir / f"{oid}.nc"
        ds.to_netcdf(path, engine="netcdf4")
        written.append(path)
    types = [{"id": o.id, "name": o.name, "kind": o.kind, "description": o.description, "mass_kg": o.mass_kg,
              "air_area_m2": o.air_area_m2, "water_area_fraction": o.water_area_fraction,
              "opendrift_category": o.category(categories), "silhouette_m": [list(p) for p in o.silhouette_m]}
             for o in (by_id[i] for i in map(str, obs.object.values))]
    (out_dir / "catalogue.yaml").write_text(yaml.safe_dump({"objects": types}, sort_keys=False))
    return written
