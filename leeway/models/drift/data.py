"""Fold data of one windows file (one t_h and protocol) for the drift trainers.

Each fold k holds out object k.  Its training pool is the fold's training windows and their
augmented copies (the ``x_enc_aug`` of the windows stage: index ``i + W`` is the noisy copy of
window ``i``); its validation set, for early stopping and the model choice, is the last
``val_fraction`` of every training object's training windows in time, and the training windows
that overlap a validation window (they share samples) are dropped, so validation never sees a
training sample -- or, where the windows stage held a validation type out (``VALID`` roles,
nested leave-type-out), that type's windows, so validation is an unseen type as the test is.
Test windows are the held-out object's windows after its split.

The encoder inputs leave out ``time_s``: time since a track's first sample is a clock the lake's
objects share (they start together), not a property of the drift (the split study
``paper_random_clock`` puts it back, to show what it does).  In the forecast protocol the
fold data also carry the physics each network corrects, and the inputs are in each window's wind
frame (:mod:`leeway.models.drift.correction`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from leeway.data.windows import CLOCK_PROTOCOLS, TEST, TRAIN, VALID

# the windows' variables the fold data are built from (the train stage and the ridge correction read these)
WINDOW_VARS = ["x_enc", "x_enc_aug", "forcing_lead", "forcing_integral", "y_out", "origin", "role",
               "window_object", "window_start", "origin_time_s", "x_mean", "x_std", "y_mean", "y_std", "embedding",
               "integral_origin", "elapsed_origin_s", "origin_velocity", "force_factor", "object_start", "track_enc"]


@dataclass
class FoldData:
    protocol: str                    # the inputs: "paper" or "forecast" (the ablation splits use "paper")
    t_h: float
    folds: list[str]                 # held-out object of each fold
    x: np.ndarray                    # (2W, l_e, F) raw encoder inputs: originals then augmented copies
    forcing: np.ndarray              # (W, mode, l_d, 4) wind and current at the lead times per forcing mode
    y_out: np.ndarray                # (W, l_d, 2) targets (m)
    origin: np.ndarray               # (W, 2) absolute drift at the forecast origin (m)
    obj: np.ndarray                  # (W,) object index
    emb: np.ndarray                  # (O, E) text embeddings
    x_mean: np.ndarray               # (K, F)
    x_std: np.ndarray
    y_mean: np.ndarray               # (K, 2)
    y_std: np.ndarray
    train_idx: list[np.ndarray]      # per fold, into the 2W pool
    val_idx: list[np.ndarray]        # per fold, into W
    test_idx: list[np.ndarray]       # per fold, into W
    force_factor: np.ndarray | None = None   # (O, 4) 1/2 rho C A per object (rollout forces)
    origin_velocity: np.ndarray | None = None  # (W, 2) causal velocity at the origin (m/s)
    ds: xr.Dataset | None = None
    physics: dict | None = None      # forecast protocol: the physics of every window per fold (correction.fit_physics)
    dec: np.ndarray | None = None    # (K, mode, W, l_d, N_DEC) the correction's decoder inputs per fold

    @property
    def correction(self) -> bool:
        return self.physics is not None

    def __post_init__(self):
        if self.force_factor is None:
            self.force_factor = np.zeros((len(self.emb), 4), np.float32)
        if self.origin_velocity is None:
            self.origin_velocity = np.zeros((len(self.y_out), 2), np.float32)

    @property
    def n_modes(self) -> int:
        return self.forcing.shape[1]

    @property
    def n_windows(self) -> int:
        return len(self.y_out)

    @property
    def l_d(self) -> int:
        return self.y_out.shape[1]

    def absolute(self, pred: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Model-space metres -> absolute east/north drift (m) for windows ``idx``."""
        return pred + self.origin[idx][:, None, :] if self.protocol == "forecast" else pred

    def subset(self, folds: list[int]) -> FoldData:
        """The same data restricted to some folds (the one-fold-at-a-time trainer)."""
        pick = lambda a: a[folds]
        return FoldData(self.protocol, self.t_h, [self.folds[k] for k in folds], self.x, self.forcing,
                        self.y_out, self.origin, self.obj, self.emb, pick(self.x_mean), pick(self.x_std),
                        pick(self.y_mean), pick(self.y_std), [self.train_idx[k] for k in folds],
                        [self.val_idx[k] for k in folds], [self.test_idx[k] for k in folds],
                        self.force_factor, self.origin_velocity, self.ds,
                        None if self.physics is None else {k: v[folds] for k, v in self.physics.items()},
                        None if self.dec is None else self.dec[folds])


def validation_split(role_k: np.ndarray, obj: np.ndarray, start: np.ndarray, val_fraction: float,
                     span: int) -> tuple[np.ndarray, np.ndarray]:
    """(train, validation) window indices of one fold: the last ``val_fraction`` of each training
    object's training windows, and the training windows that do not overlap them."""
    train, val = [], []
    for o in np.unique(obj):
        w = np.flatnonzero((role_k == TRAIN) & (obj == o))
        if len(w) == 0:
            continue
        w = w[np.argsort(start[w])]
        n_val = int(round(val_fraction * len(w)))
        if n_val == 0:
            train.append(w)
            continue
        v = w[-n_val:]
        first = start[v[0]]
        train.append(w[start[w] <= first - span])
        val.append(v)
    cat = lambda a: np.sort(np.concatenate(a)) if a else np.zeros(0, np.int64)
    return cat(train), cat(val)


def fold_splits(ds: xr.Dataset, val_fraction: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per fold, (train, validation) window indices: the windows stage's held-out validation type
    where it set one (``VALID``), else :func:`validation_split`; a fold without a validation slice
    (too few windows) validates on its training windows."""
    span = int(ds.attrs["encoder_length"]) + int(ds.attrs["decoder_length"])
    role, obj, start = ds.role.values, ds.window_object.values, ds.window_start.values
    out = []
    for k in range(role.shape[0]):
        if (role[k] == VALID).any():
            out.append((np.flatnonzero(role[k] == TRAIN), np.flatnonzero(role[k] == VALID)))
            continue
        tr, va = validation_split(role[k], obj, start, val_fraction, span)
        out.append((tr, va if len(va) else tr))
    return out


def validation_sizes(ds: xr.Dataset, val_fraction: float) -> int:
    """The largest validation slice of a windows dataset's folds (what :func:`load_fold_data` makes
    ``val_idx``), without building the folds' data."""
    return max(len(va) for _, va in fold_splits(ds, val_fraction))


CLOCK = "time_s"       # the input left out of the networks' encoder (a shared clock on the lake)


def input_columns(features, clock: bool = False) -> np.ndarray:
    """Indices of the encoder features the networks read: every one but the clock (with ``clock``,
    the split study ``paper_random_clock``: every one)."""
    return np.array([i for i, f in enumerate(features) if clock or str(f) != CLOCK])


def wind_frame_stats(x: np.ndarray, role: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-fold mean and std (K, F) of encoder inputs ``x`` (W, l_e, F) over the fold's training
    windows (the windows stage's statistics are of the east/north inputs)."""
    mean, std = [], []
    for k in range(role.shape[0]):
        xs = x[role[k] == TRAIN].reshape(-1, x.shape[-1]).astype(float)
        sd = xs.std(axis=0)
        mean.append(xs.mean(axis=0))
        std.append(np.where(sd > 1e-12, sd, 1.0))
    return np.stack(mean).astype(np.float32), np.stack(std).astype(np.float32)


def load_fold_data(ds: xr.Dataset, val_fraction: float, groups: np.ndarray | None = None) -> FoldData:
    """Fold data from a windows dataset (as written by the windows stage); ``groups``: the leeway
    law's fit groups of the forecast protocol's physics (``baseline_run.fit_groups``)."""
    w = ds.sizes["window"]
    role = ds.role.values
    obj = ds.window_object.values
    train_idx, val_idx, test_idx = [], [], []
    folds = [str(f) for f in ds.fold.values]
    for k, (fold, (tr, va)) in enumerate(zip(folds, fold_splits(ds, val_fraction))):
        te = np.flatnonzero(role[k] == TEST)
        for what, idx in (("training", tr), ("test", te)):
            if len(idx) == 0:
                raise ValueError(f"fold {fold}: no {what} windows (t_h = {ds.attrs['t_h_s']} s)")
        train_idx.append(np.concatenate([tr, tr + w]))
        val_idx.append(va)
        test_idx.append(te)
    cols = input_columns(ds.feature.values, clock=ds.attrs["protocol"] in CLOCK_PROTOCOLS)
    x = np.concatenate([ds.x_enc.values, ds.x_enc_aug.values])[..., cols].astype(np.float32)
    x_mean, x_std = ds.x_mean.values[:, cols], ds.x_std.values[:, cols]
    physics = dec = None
    if ds.attrs["inputs"] == "forecast":
        from leeway.models.drift.correction import decoder_inputs, fit_physics, to_wind_frame, wind_frame
        physics = fit_physics(ds, groups)
        rot = wind_frame(x[:w])
        physics["rot"] = rot
        x = np.concatenate([to_wind_frame(x[:w], rot), to_wind_frame(x[w:], rot)])
        x_mean, x_std = wind_frame_stats(x[:w], role)
        f = ds.forcing_lead.values
        dec = np.stack([decoder_inputs(f, physics["base"][k], physics["r0"][k], x_mean[k, :4], x_std[k, :4],
                                       physics["scale"][k], float(physics["r0_scale"][k]), rot)
                        for k in range(len(folds))])
    return FoldData(
        protocol=str(ds.attrs["inputs"]), t_h=float(ds.attrs["t_h_s"]), folds=folds,
        x=x,
        forcing=ds.forcing_lead.values.astype(np.float32), y_out=ds.y_out.values.astype(np.float32),
        origin=ds.origin.values.astype(np.float32), obj=obj.astype(np.int32),
        emb=ds.embedding.values.astype(np.float32), x_mean=x_mean, x_std=x_std,
        y_mean=ds.y_mean.values, y_std=ds.y_std.values, train_idx=train_idx, val_idx=val_idx,
        test_idx=test_idx, force_factor=ds.force_factor.values.astype(np.float32),
        origin_velocity=ds.origin_velocity.values.astype(np.float32), ds=ds, physics=physics, dec=dec)
