"""Training the coefficient CNNs (paper §IV-A).

Images scaled to [0, 1]; a seeded 90/10 train/validation split; Adam (lr 1e-3), batch 32,
up to 200 epochs, early stopping with patience 30 on the validation MSE, best weights
restored.  Targets (C_D, C_L) are standardised with the training split's mean and std for
the optimisation (the two coefficients have different scales); the reported MSE and MAE are
in coefficient units, averaged over samples and both outputs (as Keras reports them); the
training metrics of an epoch are, as Keras's, over the predictions its batches made before
their updates (the reference trainer, ``fast=False``, re-evaluates the training images).
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import nnx

from leeway.errors import DivergenceError
from leeway.models.coefficients import ImageError
from leeway.models.coefficients.cnn import XLA_OPTIONS, build
from leeway.params import Coefficients, Params
from leeway.progress import Progress

log = logging.getLogger("leeway.models.coefficients")


def check_images(images, size: int = 128, what: str = "image") -> np.ndarray:
    """Validate grayscale uint8/float images (N, H, W) or (H, W); return float32 (N, H, W, 1) in [0, 1]."""
    a = np.asarray(images)
    if a.ndim == 2:
        a = a[None]
    if a.ndim == 4 and a.shape[-1] in (3, 4):
        raise ImageError(f"{what}: has {a.shape[-1]} colour channels; expected a single-channel grayscale image")
    if a.ndim == 4 and a.shape[-1] == 1:
        a = a[..., 0]
    if a.ndim != 3:
        raise ImageError(f"{what}: array of shape {np.shape(images)}; expected (N, {size}, {size}) grayscale")
    if a.shape[1:] != (size, size):
        raise ImageError(f"{what}: size {a.shape[2]}x{a.shape[1]}; expected {size}x{size}")
    a = a.astype(np.float32)
    if a.max(initial=0) > 1.0 + 1e-6:
        a = a / 255.0  # paper: I = I_original / 255
    if a.min() < 0 or a.max() > 1.0 + 1e-6:
        raise ImageError(f"{what}: values outside [0, 255]")
    flat = a.reshape(a.shape[0], -1) >= 0.5
    empty = np.flatnonzero(~flat.any(axis=1))
    if empty.size:
        raise ImageError(f"{what}: image {int(empty[0])} is empty (no body pixels)")
    full = np.flatnonzero(flat.all(axis=1))
    if full.size:
        raise ImageError(f"{what}: image {int(full[0])} is all body (white everywhere); expected a white body "
                         "on a black background")
    # the body is an island in the flow: a frame of body pixels means the colours are inverted
    edge = np.concatenate([flat[:, :size], flat[:, -size:], flat.reshape(-1, size, size)[:, :, 0],
                           flat.reshape(-1, size, size)[:, :, -1]], axis=1).mean(axis=1)
    inverted = np.flatnonzero(edge > 0.5)
    if inverted.size:
        raise ImageError(f"{what}: image {int(inverted[0])} has a white border ({100 * edge[inverted[0]]:.0f} % "
                         "of the edge pixels): a black body on white? expected a white body on a black background")
    return a[..., None]


@dataclass(frozen=True)
class TrainConfig:
    # defaults are params.yaml's coefficients section; build it from params with from_params
    learning_rate: float = Coefficients().learning_rate
    batch_size: int = Coefficients().batch_size
    max_epochs: int = Coefficients().max_epochs
    patience: int = Coefficients().patience
    val_fraction: float = Coefficients().val_fraction
    seed: int = Params().seed

    @classmethod
    def from_params(cls, p: Params) -> TrainConfig:
        c = p.coefficients
        return cls(c.learning_rate, c.batch_size, c.max_epochs, c.patience, c.val_fraction, p.seed)


@dataclass
class TrainResult:
    variant: str
    model: nnx.Module
    history: dict[str, list[float]]
    best_epoch: int
    train_idx: np.ndarray
    val_idx: np.ndarray
    val_pred: np.ndarray
    val_true: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    metrics: dict[str, float] = field(default_factory=dict)

    def predict(self, x: np.ndarray) -> np.ndarray:
        return predict(self.model, x, self.mean, self.std)


def split(n: int, val_fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    perm = rng.permutation(n)
    n_val = max(1, int(round(val_fraction * n))) if n > 1 else 0
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


@nnx.jit
def _forward(model, x):            # the reference path's forward pass (XLA's default options)
    return model(x)


@functools.lru_cache(maxsize=16)
def _forward_fast(graphdef):
    return jax.jit(lambda state, x: nnx.merge(graphdef, state)(x), compiler_options=XLA_OPTIONS)


def predict(model, x: np.ndarray, mean: np.ndarray, std: np.ndarray, batch: int = 64,
            fast: bool = True) -> np.ndarray:
    if fast:
        graphdef, state = nnx.split(model)
        fwd = _forward_fast(graphdef)
        out = [np.asarray(fwd(state, jnp.asarray(x[i:i + batch]))) for i in range(0, len(x), batch)]
    else:
        out = [np.asarray(_forward(model, jnp.asarray(x[i:i + batch]))) for i in range(0, len(x), batch)]
    return np.concatenate(out) * std + mean


@functools.lru_cache(maxsize=16)
def _make_epoch(graphdef, learning_rate: float, batch: int, n_train: int):
    """An epoch without host round trips: jitted batch steps dispatched back to back (the full
    batches of a shuffled order, then the last partial one: two compilations per variant), then the
    validation predictions; Python waits once per epoch.  Each step also returns its batch's
    predictions before the update, from which the epoch's training metrics are computed as Keras
    reports them (the running mean over the epoch's batches), so no second pass over the training
    images.  Compiled with :data:`XLA_OPTIONS`.  (A ``lax.scan`` over the batches was measured
    1.5-10x slower: XLA's CPU backend ran the convolutions inside a loop body far slower than at
    the top level of a program.)  Returns the epoch function and the optimiser."""
    tx = optax.adam(learning_rate)

    @functools.partial(jax.jit, compiler_options=XLA_OPTIONS)
    def step(params, opt_state, x, yz, idx):
        def loss_fn(p):
            pred = nnx.merge(graphdef, p)(x[idx])
            return jnp.mean((pred - yz[idx]) ** 2), pred
        (loss, pred), grads = jax.value_and_grad(loss_fn, has_aux=True)(params)
        updates, opt_state = tx.update(grads, opt_state, params)
        return optax.apply_updates(params, updates), opt_state, loss, pred

    @functools.partial(jax.jit, compiler_options=XLA_OPTIONS)
    def evaluate(params, x, idx):
        return nnx.merge(graphdef, params)(x[idx])

    def epoch(params, opt_state, x, yz, order, eval_idx):
        losses, preds = [], []
        for i in range(0, n_train, batch):
            params, opt_state, loss, pred = step(params, opt_state, x, yz, order[i:i + batch])
            losses.append(loss)
            preds.append(pred)
        return params, opt_state, jnp.stack(losses), jnp.concatenate(preds), evaluate(params, x, eval_idx)

    return epoch, tx


def train(variant: str, x: np.ndarray, y: np.ndarray, cfg: TrainConfig,
          train_idx: np.ndarray | None = None, val_idx: np.ndarray | None = None,
          progress: bool = False, fast: bool = True) -> TrainResult:
    """Train one variant on images ``x`` (N, H, W, 1) in [0, 1] and targets ``y`` (N, 2).

    ``fast=False``: Flax's convolution and pooling, a host round trip per batch and a separate
    evaluation pass (the trainer before ``bench/coefficients.py`` measured it: the same
    optimisation, kept as that benchmark's baseline and the tests' reference)."""
    rng = np.random.default_rng([cfg.seed, 7])
    if train_idx is None:
        train_idx, val_idx = split(len(x), cfg.val_fraction, rng)
    y = np.asarray(y, np.float32)
    mean = y[train_idx].mean(axis=0)
    std = np.where(y[train_idx].std(axis=0) > 1e-8, y[train_idx].std(axis=0), 1.0).astype(np.float32)
    yz = (y - mean) / std
    model = build(variant, cfg.seed, x.shape[1], fast=fast)
    hist = {k: [] for k in ("train_mse", "train_mae", "val_mse", "val_mae")}
    best, best_epoch, best_params, wait = np.inf, -1, None, 0
    has_val = val_idx is not None and len(val_idx) > 0
    vidx = np.asarray(val_idx if has_val else train_idx)
    if fast:
        graphdef, params = nnx.split(model)
        epoch_fn, tx = _make_epoch(graphdef, float(cfg.learning_rate), cfg.batch_size, len(train_idx))
        opt_state = tx.init(params)
        xd, yzd = jnp.asarray(x), jnp.asarray(yz)
        eval_idx = jnp.asarray(vidx)
    else:
        optimizer = nnx.Optimizer(model, optax.adam(cfg.learning_rate), wrt=nnx.Param)
    bar = Progress(cfg.max_epochs, variant, "epoch", enabled=progress, leave=False)
    for epoch in range(cfg.max_epochs):
        order = rng.permutation(train_idx)
        if fast:
            params, opt_state, losses, train_pred, val_pred = epoch_fn(params, opt_state, xd, yzd, order, eval_idx)
            losses = np.asarray(losses)
            parts = {"train": np.asarray(train_pred) * std + mean - y[order],
                     "val": np.asarray(val_pred) * std + mean - y[vidx]}
        else:
            losses = []
            for i in range(0, len(order), cfg.batch_size):
                b = order[i:i + cfg.batch_size]
                losses.append(float(_train_step(model, optimizer, jnp.asarray(x[b]), jnp.asarray(yz[b]))))
            parts = {"train": predict(model, x[train_idx], mean, std, fast=False) - y[train_idx],
                     "val": predict(model, x[vidx], mean, std, fast=False) - y[vidx]}
        if not np.all(np.isfinite(losses)):
            raise DivergenceError(f"{variant}: loss is {np.asarray(losses)[~np.isfinite(losses)][0]} at epoch "
                                  f"{epoch + 1}; lower coefficients.learning_rate ({cfg.learning_rate:g})")
        for part, err in parts.items():
            hist[f"{part}_mse"].append(float(np.mean(err ** 2)))
            hist[f"{part}_mae"].append(float(np.mean(np.abs(err))))
        monitor = hist["val_mse"][-1]
        if monitor < best:
            best, best_epoch, wait = monitor, epoch, 0
            best_params = params if fast else jax.tree.map(jnp.copy, nnx.state(model))
        else:
            wait += 1
        bar.set_total(min(cfg.max_epochs, epoch + 1 + cfg.patience - wait))   # early stopping's horizon
        bar.set_postfix(val_mse=f"{monitor:.3g}")
        bar.update()
        if wait >= cfg.patience:
            break
    bar.close()
    if fast:
        model = nnx.merge(graphdef, best_params)
    else:
        nnx.update(model, best_params)
    val_pred = predict(model, x[vidx], mean, std, fast=fast)
    res = TrainResult(variant, model, hist, best_epoch, np.asarray(train_idx), vidx,
                      val_pred, y[vidx], mean, std)
    res.metrics = {"val_mse": float(np.mean((val_pred - y[vidx]) ** 2)),
                   "val_mae": float(np.mean(np.abs(val_pred - y[vidx]))),
                   "best_epoch": best_epoch + 1, "epochs_run": len(hist["val_mse"])}
    return res


@nnx.jit
def _train_step(model, optimizer, x, y):      # the reference trainer's batch step (fast=False)
    def loss_fn(m):
        return jnp.mean((m(x) - y) ** 2)
    loss, grads = nnx.value_and_grad(loss_fn)(model)
    optimizer.update(model, grads)
    return loss


def save_weights(model: nnx.Module, path, extra: dict[str, np.ndarray] | None = None) -> None:
    """Model parameters (and e.g. the target scaling) as an .npz, written atomically."""
    from leeway.io import atomic_path

    flat = {"/".join(map(str, k)): np.asarray(v.get_value() if hasattr(v, "get_value") else v.value)
            for k, v in nnx.to_flat_state(nnx.state(model))}
    flat.update({f"__{k}": np.asarray(v) for k, v in (extra or {}).items()})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **flat)


def load_weights(model: nnx.Module, path) -> dict[str, np.ndarray]:
    """Load parameters saved by :func:`save_weights` into ``model``; returns the extras."""
    data = dict(np.load(path))
    state = nnx.state(model)
    flat = nnx.to_flat_state(state)
    missing = ["/".join(map(str, k)) for k, _ in flat if "/".join(map(str, k)) not in data]
    if missing:
        raise ValueError(f"{path}: weights lack {missing[:3]} (a different model variant?)")
    for k, v in flat:
        value = jnp.asarray(data["/".join(map(str, k))])
        if hasattr(v, "set_value"):
            v.set_value(value)
        else:
            v.value = value
    nnx.update(model, nnx.from_flat_state(flat))
    return {k[2:]: v for k, v in data.items() if k.startswith("__")}
