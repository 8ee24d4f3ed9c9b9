"""Stage cfd_label: every geometry solved at the configured Re -> labels.nc (paper §II-B.1)."""

import logging
from pathlib import Path

from leeway.cfd.geometry import Shape
from leeway.cfd.plots import plot_labels
from leeway.cfd.store import CaseStore
from leeway.cfd.sweep import Task, labels_dataset, run_sweep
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
    ds, ok, failed = labels_dataset(geo, tasks, results, p.cfd)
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
