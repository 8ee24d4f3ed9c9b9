"""Stage coefficients: CNNs on the CFD labels (Table III) and the five objects' C_D, C_L."""

import json
import logging
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.io import atomic_write_text, provenance, read_dataset, write_dataset
from leeway.models.coefficients.predict import catalogue_coefficients
from leeway.models.coefficients.report import object_coefficients_dataset, table_iii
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

    lines = table_iii(results, len(train_idx), len(val_idx), p)
    atomic_write_text(a.table, "\n".join(lines) + "\n")

    objects = load_catalogue()
    pred, source, imgs = catalogue_coefficients(objects, p, results["lightweight_cnn"].predict)
    pred = pred.astype(np.float32)              # the CNN's precision, as the features read it
    ds = object_coefficients_dataset(objects, pred, source, imgs, geo.y, geo.x, c)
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
