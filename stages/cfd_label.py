"""Stage cfd_label: every geometry solved at the configured Re -> labels.nc (paper §II-B.1)."""

import logging
from pathlib import Path

import numpy as np

from leeway.cfd.geometry import Shape
from leeway.cfd.plots import plot_labels
from leeway.cfd.store import CaseStore
from leeway.cfd.sweep import Task, run_sweep
from leeway.io import provenance, read_dataset, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import save_figure
from leeway.stage import run_stage, stage_paths

GEOMETRIES = Path("data/cfd/geometries.nc")
MESH_DIR = Path("data/cfd/meshes")
OUT = Path("data/cfd/labels.nc")
STORE = Path("data/cfd/store_label")
FIGURE = Path("reports/figures/cfd_labels.png")
log = logging.getLogger("leeway.cfd_label")

SCALARS = ("cd_mean", "cd_std", "cl_mean", "cl_std", "cl_amplitude", "strouhal", "converged",
           "run_time_s", "n_cells", "steps", "jacobians")


def histories(datasets) -> dict:
    """Every case's C_D/C_L history, padded with NaN to the longest (steady: per pseudo-step)."""
    n = max(ds.sizes["time"] for ds in datasets)

    def pad(name):
        out = np.full((len(datasets), n), np.nan)
        for i, ds in enumerate(datasets):
            v = ds.time.values if name == "time" else ds[name].values
            out[i, : v.size] = v
        return out

    doc = {"time": ("1", "time t/t* (unsteady) or pseudo-step (steady) of the history sample"),
           "cd": ("1", "instantaneous drag coefficient history"),
           "cl": ("1", "instantaneous lift coefficient history")}
    return {f"{k}_history" if k != "time" else "history_time":
            (("geometry", "sample"), pad(k), {"units": u, "long_name": d, "allow_nan": 1})
            for k, (u, d) in doc.items()}


def main() -> None:
    a = stage_paths(geometries=GEOMETRIES, mesh_dir=MESH_DIR, out=OUT, figure=FIGURE, store=STORE)
    p = load_params()
    geo = read_dataset(a.geometries, variables=["family", "size", "angle_deg", "aspect", "mesh_file"],
                       dims=["geometry"])
    tasks = []
    for i, name in enumerate(geo.geometry.values):
        shape = Shape(str(geo.family.values[i]), float(geo["size"].values[i]),
                      float(geo.angle_deg.values[i]), float(geo.aspect.values[i]))
        tasks.append(Task(str(name), shape, p.cfd_label.reynolds * shape.size,
                          str(a.mesh_dir / str(geo.mesh_file.values[i]))))
    results = run_sweep(tasks, p.cfd, p.cfd_label.scheduler_address, p.cfd_label.n_workers,
                        desc="cfd_label", store=CaseStore(a.store))
    ok = [i for i, r in enumerate(results) if r["ok"]]
    failed = [f"{results[i]['name']}: {results[i]['reason']}" for i in range(len(results)) if i not in ok]
    if not ok:
        raise RuntimeError("every CFD case failed: " + "; ".join(failed))
    sel = geo.isel(geometry=ok)
    data = {k: np.array([float(results[i]["dataset"][k]) for i in ok]) for k in SCALARS}
    ds = sel[["family", "size", "angle_deg", "aspect"]].copy()
    ds["reynolds"] = ("geometry", np.array([tasks[i].reynolds for i in ok]),
                      {"units": "1", "long_name": "Reynolds number u_inf c / nu"})
    for k in SCALARS:
        src = results[ok[0]]["dataset"][k]
        ds[k] = ("geometry", data[k].astype(src.dtype), dict(src.attrs))
    ds = ds.assign(histories([results[i]["dataset"] for i in ok]))
    ds.attrs = {"failed": "; ".join(failed) or "none", "mach": p.cfd.mach,
                "averaging_window": f"t/t* = {p.cfd.t_avg_start:g} to {p.cfd.t_end:g}"}
    used = {"cfd": p.cfd.model_dump(), "cfd_label": p.cfd_label.model_dump(), "geometries": dict(geo.attrs)}
    used["cfd_label"].pop("scheduler_address")
    used["cfd_label"].pop("n_workers")
    write_dataset(ds, a.out, provenance("cfd_label", params_hash(used)))
    save_figure(plot_labels(ds), a.figure)
    solved = sum(not r["stored"] for r in results)
    log.info("%d geometries labelled (%d solved now, %d from the case store), %d failed (excluded)",
             len(ok), solved, len(results) - solved, len(failed))


if __name__ == "__main__":
    run_stage("cfd_label", main)
