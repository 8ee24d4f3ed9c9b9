"""Stage drifter_windows: ragged drifter observations + the type catalogue -> Table I features per
segment, the types' C_D/C_L (given, or the coefficient CNN on their silhouettes), the
all-MiniLM-L6-v2 embeddings of their descriptions, and leave-one-type-out windows per t_h
(``forecast``, and ``forecast_notext`` for the text ablation)."""

import argparse
import logging
from pathlib import Path

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.embeddings import embed
from leeway.data.windows import windows_from_observations
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.models.coefficients.predict import catalogue_coefficients, cnn_predictor
from leeway.params import load_params, params_hash
from leeway.stage import run_stage

log = logging.getLogger("leeway.data.drifters")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--observations", type=Path, default=Path("data/interim/drifter_observations.nc"))
    ap.add_argument("--weights", type=Path, default=Path("data/coefficients/lightweight_cnn.npz"))
    ap.add_argument("--out-dir", type=Path, default=Path("data/drifters/windows"))
    args = ap.parse_args()
    p = load_params()
    d = p.drifters
    obs = read_dataset(args.observations, variables=["east_m", "north_m", "wind_east_mps", "rowSize", "object_type",
                                                     "real_fix", "origin_lat", "origin_lon"], dims=["obs", "trajectory"])
    types = load_catalogue(d.catalogue, "drifters.catalogue")
    coef, source, _ = catalogue_coefficients(types, p, cnn_predictor(args.weights, p, types))
    for t, c, s in zip(types, coef, source):
        log.info("%s: C_D %.3f, C_L %.3f (%s)", t.id, c[0], c[1], s)
    emb = embed([t.description for t in types])
    phash = params_hash({"seed": p.seed, "drifters": d.model_dump(), "coefficients": coef.round(6).tolist()})
    with atomic_directory(args.out_dir) as out:
        for th, pr in d.combos():
            ds = windows_from_observations(obs, types, coef, emb, th, d.encoder_length, d.decoder_length, pr,
                                       d.augment_noise, p.seed, d.velocity_window_s, d.velocity_polyorder)
            ds.attrs["coefficient_source"] = "; ".join(f"{t.id}: {s}" for t, s in zip(types, source))
            write_dataset(ds, out / f"{pr}_th{th}.nc", provenance("drifter_windows", phash))
            per = {t.id: int((ds.window_object.values == j).sum()) for j, t in enumerate(types)}
            log.info("%s_th%d: %d windows (%s) of %d segments, leads %g-%g h", pr, th, ds.sizes["window"], per,
                     len(np.unique(ds.window_segment.values)), ds.lead.values[0] / 3600, ds.lead.values[-1] / 3600)


if __name__ == "__main__":
    run_stage("drifter_windows", main)
