"""Stage windows (one per t_h and protocol): features + embeddings -> windows and folds (Algorithm 2)."""

import argparse
import logging
from pathlib import Path

from leeway.data.features import NUMERIC_FEATURES
from leeway.data.windows import windows_from_features
from leeway.io import provenance, read_dataset, write_dataset
from leeway.params import ParamsError, load_params, params_hash
from leeway.stage import run_stage

FEATURES = Path("data/features/features.nc")
EMBED = Path("data/features/text_embeddings.nc")
log = logging.getLogger("leeway.data.windows")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-h", type=int, required=True)
    ap.add_argument("--protocol", required=True)
    ap.add_argument("--features", type=Path, default=FEATURES)
    ap.add_argument("--embeddings", type=Path, default=EMBED)
    ap.add_argument("--out-dir", type=Path, default=Path("data/windows"))
    args = ap.parse_args()
    p = load_params()
    w = p.windows
    if (args.t_h, args.protocol) not in w.combos():
        raise ParamsError(f"--t-h {args.t_h} --protocol {args.protocol}: not in windows.t_h {w.t_h} x "
                          f"windows.protocols {w.protocols} nor windows.ablation_t_h {w.ablation_t_h} x "
                          f"windows.ablations {w.ablations}")
    feats = read_dataset(args.features, variables=list(NUMERIC_FEATURES) + [
        "drift_east_m", "drift_north_m", "object_vel_east_mps", "object_vel_north_mps", "force_factor"],
        dims=["time", "object"])
    emb = read_dataset(args.embeddings, variables=["embedding"], dims=["object", "embedding_dim"])
    ds = windows_from_features(feats, emb, args.t_h, w.encoder_length, w.decoder_length, args.protocol,
                       w.train_fraction, w.augment_noise, p.seed, w.purge_block)
    out = args.out_dir / f"{args.protocol}_th{args.t_h}.nc"
    write_dataset(ds, out, provenance("windows", params_hash({"seed": p.seed, "windows": w.model_dump(),
                                                             "t_h": args.t_h, "protocol": args.protocol})))
    mem = sum(v.nbytes for v in ds.data_vars.values()) / 2 ** 20
    log.info("%s: %d windows x %d steps x %d features, %.1f MiB in memory, %.1f MiB on disk",
             out, ds.sizes["window"], ds.sizes["step"], ds.sizes["feature"], mem, out.stat().st_size / 2 ** 20)


if __name__ == "__main__":
    run_stage("windows", main)
