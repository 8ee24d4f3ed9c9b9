"""Stage geometries: N seeded random primitives -> gmsh meshes + 128x128 images (paper §II-B.1)."""

import logging
import tempfile
from pathlib import Path

import numpy as np

from leeway.cfd.case import mesh_spec
from leeway.cfd.geometry import geometries_dataset, outline, random_shapes, rasterise
from leeway.cfd.mesh import MeshError, generate_mesh, read_mesh
from leeway.io import atomic_directory, provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.progress import track
from leeway.stage import run_stage, stage_paths

MESH_DIR = Path("data/cfd/meshes")
OUT = Path("data/cfd/geometries.nc")
MONTAGE = Path("reports/figures/geometries.png")
MESH_FIGURE = Path("reports/figures/mesh_domain.png")
log = logging.getLogger("leeway.geometries")


def main() -> None:
    a = stage_paths(mesh_dir=MESH_DIR, out=OUT, montage=MONTAGE, mesh_figure=MESH_FIGURE)
    p = load_params()
    g = p.geometries
    rng = np.random.default_rng([p.seed, 3])  # stream 3: geometries
    shapes = random_shapes(g.n, rng, g.size_range, g.aspect_range)
    spec = mesh_spec(p.cfd)
    rows, images, failed = [], [], []
    with atomic_directory(a.mesh_dir) as tmp:
        for i, shape in enumerate(track(shapes, "geometries", "mesh")):
            name = f"g{i:04d}"
            try:
                path = generate_mesh(shape, tmp / f"{name}.msh", spec)
                n_cells = read_mesh(path).n_cells
            except MeshError as exc:
                log.warning("%s excluded: %s", name, exc)
                failed.append(f"{name}: {exc}")
                continue
            rows.append((name, shape, n_cells))
            images.append(rasterise(outline(shape), g.image_pixels, g.image_extent))
    if not rows:
        raise MeshError("every geometry failed to mesh")
    ds = geometries_dataset(rows, images, failed, g.image_pixels, g.image_extent)
    used = {"seed": p.seed, "geometries": g.model_dump(), "mesh": p.cfd.mesh.model_dump()}
    write_dataset(ds, a.out, provenance("geometries", params_hash(used)))
    from leeway.cfd.geometry import Shape
    from leeway.cfd.plots import plot_geometry_montage, plot_mesh_domain
    from leeway.plots import save_figure

    save_figure(plot_geometry_montage(ds), a.montage)
    with tempfile.TemporaryDirectory() as d:   # the domain and its mesh, around the unit circle
        fv = read_mesh(generate_mesh(Shape("circle"), Path(d) / "circle.msh", spec))
    save_figure(plot_mesh_domain(fv, spec), a.mesh_figure)
    log.info("%d geometries meshed (%d failed), %d-%d cells", len(rows), len(failed),
             ds.n_cells.min(), ds.n_cells.max())


if __name__ == "__main__":
    run_stage("geometries", main)
