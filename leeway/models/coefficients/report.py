"""What the coefficients stage writes besides the weights: Table III (the CNNs' validation scores
beside the paper's) and the catalogue objects' C_D/C_L dataset."""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.models.coefficients.cnn import LABELS, PAPER_TABLE_III


def table_iii(results: dict, n_train: int, n_val: int, p) -> list[str]:
    """Table III's markdown lines: every variant's validation MSE/MAE beside the paper's."""
    lines = ["# Table III: validation-set performance of the coefficient CNNs", "",
             f"Ours: {n_train} training / {n_val} validation images of the simulated CFD "
             f"dataset ({n_train + n_val} geometries, Re = {p.cfd_label.reynolds:g} x size, Mach {p.cfd.mach}). "
             "MSE and MAE in coefficient units over both outputs (C_D, C_L).",
             "Paper: 179 geometries, its own CFD labels. The two are different datasets: compare "
             "the ranking, not the numbers.", "",
             "| Model | MSE (ours) | MAE (ours) | MSE (paper) | MAE (paper) |", "|---|---|---|---|---|"]
    for v, res in results.items():
        pm, pa = PAPER_TABLE_III[v]
        lines.append(f"| {LABELS[v]} | {res.metrics['val_mse']:.4f} | {res.metrics['val_mae']:.4f} "
                     f"| {pm:.4f} | {pa:.4f} |")
    return lines


def object_coefficients_dataset(objects: list, pred: np.ndarray, source: list[str], imgs: np.ndarray, y, x, c
                                ) -> xr.Dataset:
    """The objects' C_D, C_L (``pred``, given or the lightweight CNN's), where each came from, and the
    silhouette images the CNN saw on the image axes ``y``, ``x``; ``c``: the coefficients params."""
    attrs = lambda u, n: {"units": u, "long_name": n}
    return xr.Dataset(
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
                "y": ("y", y.values, dict(y.attrs)), "x": ("x", x.values, dict(x.attrs))},
        attrs={"model": "lightweight_cnn", "object_size_lref": c.object_size_lref,
               "object_angle_deg": c.object_angle_deg,
               "note": "the paper uses the same coefficients for air and water; so do we by default"},
    )
