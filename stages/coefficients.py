"""Stage coefficients: CNNs on the CFD labels (Table III) and the five objects' C_D, C_L."""

import json
import logging
from pathlib import Path

import numpy as np
import xarray as xr

from leeway.data.catalogue import load_catalogue
from leeway.io import atomic_write_text, provenance, read_dataset, write_dataset
from leeway.models.coefficients.cnn import LABELS, PAPER_TABLE_III
from leeway.models.coefficients.predict import catalogue_coefficients
from leeway.models.coefficients.train import TrainConfig, check_images, save_weights, split, train
from leeway.params import load_params, params_hash
from leeway.plots import plot_cnn_curves, plot_cnn_scatter, plot_object_coefficients, save_figure
from leeway.stage import run_stage, stage_paths

GEOMETRIES = Path("data/cfd/geometries.nc")
LABELS_NC = Path("data/cfd/labels.nc")
WEIGHTS = Path("data/coefficients")
OUT = Path("data/coefficients/object_coefficients.nc")
TABLE = Path("reports/table_iii.md")
METRICS = Path("reports/coefficients.json")
FIG = Path("reports/figures")
log = logging.getLogger("leeway.models.coefficients")


def main() -> None:
    a = stage_paths(geometries=GEOMETRIES, labels=LABELS_NC, weights=WEIGHTS, out=OUT, table=TABLE, metrics=METRICS, figures=FIG)
    p = load_params()
    c = p.coefficients
    geo = read_dataset(a.geometries, variables=["image"], dims=["geometry", "y", "x"])
    labels = read_dataset(a.labels, variables=["cd_mean", "cl_mean", "converged"], dims=["geometry"])
    geo = geo.sel(geometry=labels.geometry)  # failed geometries are not in the labels
    x = check_images(geo.image.values, p.geometries.image_pixels, str(a.geometries))
    y = np.stack([labels.cd_mean.values, labels.cl_mean.values], axis=1)
    cfg = TrainConfig.from_params(p)
    train_idx, val_idx = split(len(x), c.val_fraction, np.random.default_rng([p.seed, 7]))
    results = {}
    for variant in c.variants:
        res = train(variant, x, y, cfg, train_idx, val_idx, progress=True)
        results[variant] = res
        save_weights(res.model, a.weights / f"{variant}.npz", {"mean": res.mean, "std": res.std})
        log.info("%s: val MSE %.4f, MAE %.4f (best epoch %d of %d)", variant, res.metrics["val_mse"],
                 res.metrics["val_mae"], res.metrics["best_epoch"], res.metrics["epochs_run"])

    lines = ["# Table III: validation-set performance of the coefficient CNNs", "",
             f"Ours: {len(train_idx)} training / {len(val_idx)} validation images of the simulated CFD "
             f"dataset ({len(x)} geometries, Re = {p.cfd_label.reynolds:g} x size, Mach {p.cfd.mach}). "
             "MSE and MAE in coefficient units over both outputs (C_D, C_L).",
             "Paper: 179 geometries, its own CFD labels. The two are different datasets: compare "
             "the ranking, not the numbers.", "",
             "| Model | MSE (ours) | MAE (ours) | MSE (paper) | MAE (paper) |", "|---|---|---|---|---|"]
    for v, res in results.items():
        pm, pa = PAPER_TABLE_III[v]
        lines.append(f"| {LABELS[v]} | {res.metrics['val_mse']:.4f} | {res.metrics['val_mae']:.4f} "
                     f"| {pm:.4f} | {pa:.4f} |")
    atomic_write_text(a.table, "\n".join(lines) + "\n")

    objects = load_catalogue()
    pred, source, imgs = catalogue_coefficients(objects, p, results["lightweight_cnn"].predict)
    pred = pred.astype(np.float32)              # the CNN's precision, as the features read it
    attrs = lambda u, n: {"units": u, "long_name": n}
    ds = xr.Dataset(
        {
            "cd": ("object", pred[:, 0], attrs("1", "drag coefficient C_D (given, or predicted by the lightweight CNN)")),
            "cl": ("object", pred[:, 1], attrs("1", "lift coefficient C_L (given, or predicted by the lightweight CNN)")),
            "source": ("object", np.array(source, dtype=object), attrs("1", "where the pair came from")),
            "cd_air": ("object", pred[:, 0], attrs("1", "C_D used for the air forces (= cd, as in the paper)")),
            "cl_air": ("object", pred[:, 1], attrs("1", "C_L used for the air forces (= cl, as in the paper)")),
            "cd_water": ("object", pred[:, 0], attrs("1", "C_D used for the water forces (= cd, as in the paper)")),
            "cl_water": ("object", pred[:, 1], attrs("1", "C_L used for the water forces (= cl, as in the paper)")),
            "image": (("object", "y", "x"), imgs, attrs("1", "silhouette image given to the CNN, 255 = body")),
        },
        coords={"object": ("object", [o.id for o in objects], attrs("1", "object identifier")),
                "y": ("y", geo.y.values, dict(geo.y.attrs)), "x": ("x", geo.x.values, dict(geo.x.attrs))},
        attrs={"model": "lightweight_cnn", "object_size_lref": c.object_size_lref,
               "object_angle_deg": c.object_angle_deg,
               "note": "the paper uses the same coefficients for air and water; so do we by default"},
    )
    used = {"seed": p.seed, "coefficients": c.model_dump(), "labels": labels.attrs.get("params_hash", "")}
    write_dataset(ds, a.out, provenance("coefficients", params_hash(used)))
    metrics = {v: r.metrics for v, r in results.items()}
    metrics["objects"] = {o.id: {"cd": float(a), "cl": float(b)} for o, (a, b) in zip(objects, pred)}
    atomic_write_text(a.metrics, json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    save_figure(plot_cnn_curves(results), a.figures / "cnn_loss_curves.png")
    save_figure(plot_cnn_scatter({k: results[k] for k in ("lightweight_cnn", "cnn_attention_2") if k in results}),
                a.figures / "cnn_true_vs_predicted.png")
    save_figure(plot_object_coefficients(ds, [o.name for o in objects]), a.figures / "object_coefficients.png")


if __name__ == "__main__":
    run_stage("coefficients", main)
