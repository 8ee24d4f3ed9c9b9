"""Stage windows@<dataset>: the dataset's observations (the CF trajectory contract) + its catalogue
-> Table I features per track, the objects' C_D/C_L (given, or the coefficient CNN on their
silhouettes), the all-MiniLM-L6-v2 embeddings of their descriptions, and the windows of every
(t_h, protocol) under the dataset's fold rule (Algorithm 2) -> ``data/<dataset>/windows/``."""

import argparse
import logging

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.data.datasets import DatasetPaths
from leeway.data.embeddings import embed
from leeway.data.windows import observation_tracks, protocol_spec, windows_from_observations
from leeway.io import atomic_directory, provenance, read_dataset, write_dataset
from leeway.models.baselines import category_laws
from leeway.models.coefficients.predict import catalogue_coefficients, coefficient_cnn
from leeway.params import load_params, params_hash
from leeway.plots import plot_model_inputs, save_figure
from leeway.stage import run_stage

log = logging.getLogger("leeway.windows")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", required=True)
    args = ap.parse_args()
    p = load_params()
    d, at = p.dataset(args.dataset), DatasetPaths(args.dataset)
    obs = read_dataset(at.observations, variables=["east_m", "north_m", "wind_east_mps", "rowSize", "object_type",
                                                   "real_fix", "origin_lat", "origin_lon"], dims=["obs", "trajectory"])
    objects = load_catalogue(d.catalogue, f"datasets.{args.dataset}.catalogue")
    coef, source, _ = catalogue_coefficients(objects, p, coefficient_cnn(d, objects, p, args.dataset))
    for o, c, s in zip(objects, coef, source):
        log.info("%s: C_D %.3f, C_L %.3f (%s)", o.id, c[0], c[1], s)
    emb = embed([o.description for o in objects])
    laws = category_laws(objects, p)
    w, f = d.windows, d.folds
    phash = params_hash({"seed": p.seed, "dataset": d.model_dump(), "coefficients": coef.round(6).tolist(),
                         "opendrift": p.opendrift.model_dump()})
    with atomic_directory(at.windows) as out:
        for th, pr in d.combos():
            spec = protocol_spec(pr, f.rule, th, w.encoder_length, w.decoder_length, w.augment_noise, p.seed,
                                 f.train_fraction, f.purge_block, f.purge_km, f.validation, f.test_sessions,
                                 f.validation_sessions)
            ds = windows_from_observations(obs, objects, coef, emb, spec, w.velocity_window_s, w.velocity_polyorder,
                                           name=f"datasets.{args.dataset}.windows", category_laws=laws)
            ds.attrs["coefficient_source"] = "; ".join(f"{o.id}: {s}" for o, s in zip(objects, source))
            write_dataset(ds, out / f"{pr}_th{th}.nc", provenance("windows", phash))
            per = {str(o): int((ds.window_object.values == j).sum()) for j, o in enumerate(ds.object.values)}
            log.info("%s_th%d: %d windows (%s) of %d tracks, leads %g-%g s", pr, th, ds.sizes["window"], per,
                     len(np.unique(ds.window_segment.values)), ds.lead.values[0], ds.lead.values[-1])
    tracks, _ = observation_tracks(obs, objects, coef, w.velocity_window_s, w.velocity_polyorder)
    tracks = [t for t in tracks if t.session in (None, 0)]     # a campaign: its first session's
    save_figure(plot_model_inputs(tracks, [o.name for o in objects]), at.figures / "model_inputs.png")


if __name__ == "__main__":
    run_stage("windows", main)
