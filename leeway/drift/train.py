"""Fold-batched training of the neural drift models (paper §IV-B, Table V).

All folds of one model and one windows file train together: the folds' parameter pytrees are
stacked along a leading fold axis, one jitted step evaluates every fold's batch with
``jax.vmap`` and sums the folds' losses, so each fold gets its own gradient, and one Adam
(element-wise, hence independent per fold) updates the stack.  One epoch is a ``lax.scan``
over its steps: a single dispatch from Python per epoch.

Per fold: inputs and targets are standardised with the fold's training statistics (windows
stage); the decoder input is the standardised target shifted by one with a zero start token
(teacher forcing, Eq. tf); the loss is the MSE in standardised units; early stopping (patience
on the validation slice's teacher-forced MSE) keeps each fold's best weights.  Folds with fewer
training windows than the largest draw their epoch's batches from a second permutation (every
fold takes the same number of steps per epoch).  At test time the sequence-to-sequence models
decode autoregressively from the zero start token, and the one-step models are rolled forward
over the same lead times: the forcing of the next step is known (it is measured, or in a
planner forecast), the position is the model's own previous prediction.
"""

from __future__ import annotations

import logging
import math
import zlib
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import nnx

from leeway.drift import MODELS, build
from leeway.drift.data import FoldData
from leeway.stage import DivergenceError

log = logging.getLogger("leeway.train")


@dataclass(frozen=True)
class TrainConfig:
    learning_rate: float = 1e-3
    batch_size: int = 32
    max_epochs: int = 1000
    patience: int = 30
    seed: int = 0
    steps_per_epoch: int | None = None      # None: one pass over the largest fold's training pool
    capacity: int | None = None             # pad the window arrays to this many (one compile for all t_h)
    val_capacity: int | None = None         # pad each fold's validation slice to this many


@dataclass
class TrainResult:
    model: str
    graphdef: object
    state: object                   # best weights, stacked over folds (leading axis)
    history: dict[str, np.ndarray]  # train_loss / val_loss (epoch, fold); NaN after a fold stopped
    best_epoch: np.ndarray          # (fold,) 1-based
    epochs_run: int
    folds: list[str]
    steps_per_epoch: int
    windows_seen: int
    seconds: float = 0.0
    compile_seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    def fold_model(self, k: int) -> nnx.Module:
        return nnx.merge(self.graphdef, *jax.tree.map(lambda a: a[k], self.state))


def fold_seed(seed: int, *key: int) -> int:
    return int(np.random.SeedSequence([seed, *key]).generate_state(1)[0] % (2 ** 31))


def decode(model, x, emb, l_d: int, feed=None):
    """Autoregressive decoding from the zero start token: step u's output becomes step u+1's input.

    With ``feed`` (B, l_d, 2) the fed-back values are ``feed`` instead of the predictions (for the
    test that autoregressive decoding equals teacher forcing when the truth is fed back).
    """
    y_dec = jnp.zeros((x.shape[0], l_d, 2), x.dtype)
    out = None
    for u in range(l_d):
        out = model(x, y_dec, emb=emb, train=False)
        if u + 1 < l_d:
            nxt = out[:, u] if feed is None else feed[:, u]
            y_dec = y_dec.at[:, u + 1].set(nxt)
    return out


class Batcher:
    """Gathers and standardises batches on the device from the fold data's arrays."""

    def __init__(self, data: FoldData, spec, capacity: int | None = None):
        self.spec = spec
        self.protocol = data.protocol
        self.n = data.n_windows
        self.W = max(capacity or 0, self.n)      # arrays padded to W windows: shapes independent of t_h
        self.l_d = data.l_d
        pad = lambda a: np.concatenate([a, np.zeros((self.W - len(a),) + a.shape[1:], a.dtype)])  # noqa: E731
        n = self.n
        self.arrays = {
            "x": jnp.asarray(np.concatenate([pad(data.x[:n]), pad(data.x[n:])])),
            "xf": jnp.asarray(pad(data.x_future)), "y": jnp.asarray(pad(data.y_out)),
            "obj": jnp.asarray(pad(data.obj)), "emb": jnp.asarray(data.emb),
            "xm": jnp.asarray(data.x_mean, jnp.float32), "xs": jnp.asarray(data.x_std, jnp.float32),
            "ym": jnp.asarray(data.y_mean, jnp.float32), "ys": jnp.asarray(data.y_std, jnp.float32),
        }

    def pool(self, idx: np.ndarray) -> np.ndarray:
        """Host pool indices (augmented copies at i + n) -> indices into the padded arrays."""
        return np.where(idx >= self.n, idx - self.n + self.W, idx).astype(np.int32)

    def inputs(self, a, k_stats, x_raw, obj):
        """Standardised numeric inputs of raw encoder windows (B, L, F) and their text embeddings."""
        xz = (x_raw - k_stats["xm"]) / k_stats["xs"]
        return xz, (a["emb"][obj] if self.spec.text else None)

    def batch(self, a, k_stats, idx):
        """(inputs, embeddings, decoder inputs, targets) in standardised units for pool indices ``idx``."""
        w = idx % self.W
        xz, e = self.inputs(a, k_stats, a["x"][idx], a["obj"][w])
        yz = (a["y"][w] - k_stats["ym"]) / k_stats["ys"]
        y_dec = jnp.concatenate([jnp.zeros_like(yz[:, :1]), yz[:, :-1]], axis=1)
        return xz, e, y_dec, (yz if self.spec.seq2seq else yz[:, :1])


def _stats(a):
    return {key: a[key] for key in ("xm", "xs", "ym", "ys")}


_FUNCTIONS: dict = {}


def make_functions(graphdef, batcher: Batcher, learning_rate: float):
    """Jitted (epoch, validation loss, predict) functions, cached so that every windows file of
    the same shapes (same capacity, l_d, protocol) reuses one compilation."""
    key = (graphdef, batcher.spec.name, batcher.protocol, batcher.W, batcher.l_d, float(learning_rate))
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _make_functions(graphdef, batcher, optax.adam(learning_rate))
    return _FUNCTIONS[key]


def _make_functions(graphdef, batcher: Batcher, tx):
    spec = batcher.spec

    def forward(params, rest, x, e, y_dec, train):
        m = nnx.merge(graphdef, params, rest)
        out = m(x, y_dec, emb=e, train=train)
        return out, nnx.state(m, nnx.Not(nnx.Param))

    def fold_loss(params, rest, a, st, idx):
        xz, e, y_dec, tgt = batcher.batch(a, st, idx)
        out, new_rest = forward(params, rest, xz, e, y_dec, True)
        return jnp.mean((out - tgt) ** 2), new_rest

    def total_loss(params, rest, a, idx):
        losses, new_rest = jax.vmap(fold_loss, in_axes=(0, 0, None, 0, 0))(params, rest, a, _stats(a), idx)
        return losses.sum(), (losses, new_rest)

    @jax.jit
    def epoch(params, rest, opt_state, a, idx):           # idx (S, K, B)
        def step(carry, idx_s):
            params, rest, opt_state = carry
            grads, (losses, rest) = jax.grad(total_loss, has_aux=True)(params, rest, a, idx_s)
            updates, opt_state = tx.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), rest, opt_state), losses
        (params, rest, opt_state), losses = jax.lax.scan(step, (params, rest, opt_state), idx)
        return params, rest, opt_state, losses.mean(axis=0)

    @jax.jit
    def val_loss(params, rest, a, idx, mask):               # idx, mask (K, N)
        def one(p, r, st, i, m):
            xz, e, y_dec, tgt = batcher.batch(a, st, i)
            out, _ = forward(p, r, xz, e, y_dec, False)
            err = jnp.mean((out - tgt) ** 2, axis=(1, 2))
            return jnp.sum(err * m), jnp.sum(m)
        return jax.vmap(one, in_axes=(0, 0, 0, 0, 0))(params, rest, _stats(a), idx, mask)

    @jax.jit
    def predict(params, rest, a, idx):                      # idx (K, N) window indices -> (K, N, l_d, 2) m
        def one(p, r, st, i):
            m = nnx.merge(graphdef, p, r)
            obj = a["obj"][i]
            if spec.seq2seq:
                out = decode(m, *batcher.inputs(a, st, a["x"][i], obj), batcher.l_d)
                return out * st["ys"] + st["ym"]
            return roll(m, batcher, a, st, i, obj)
        return jax.vmap(one, in_axes=(0, 0, 0, 0))(params, rest, _stats(a), idx)

    return epoch, val_loss, predict


def roll(model, batcher: Batcher, a, st, idx, obj):
    """A one-step model rolled forward l_d steps (m, model space: drift, or displacement from the origin).

    Step k's encoder window is the last l_e steps of the observed window followed by the k known
    forcing steps; in the forecast protocol its track inputs are the predicted positions, relative
    to the latest predicted position (the window's new origin).
    """
    x = a["x"][idx]
    n_track = 2 if batcher.protocol == "forecast" else 0
    numeric = x[..., : x.shape[-1] - n_track]
    track = x[..., x.shape[-1] - n_track:]
    xf = a["xf"][idx]
    cur = jnp.zeros((x.shape[0], 2), x.dtype)
    preds = []
    for k in range(batcher.l_d):
        if k > 0:
            numeric = jnp.concatenate([numeric[:, 1:], xf[:, k - 1:k]], axis=1)
            if n_track:
                track = jnp.concatenate([track[:, 1:], cur[:, None]], axis=1)
        feats = jnp.concatenate([numeric, track - cur[:, None]], axis=-1) if n_track else numeric
        xz, e = batcher.inputs(a, st, feats, obj)
        d = model(xz, None, emb=e, train=False)[:, 0] * st["ys"] + st["ym"]
        cur = cur + d if n_track else d
        preds.append(cur)
    return jnp.stack(preds, axis=1)


class _Stream:
    """Shuffled passes over one fold's training pool, drawn ``n`` at a time (epochs of any length)."""

    def __init__(self, pool: np.ndarray, rng: np.random.Generator):
        self.pool, self.rng, self.buf = pool, rng, np.zeros(0, np.int32)

    def take(self, n: int) -> np.ndarray:
        while len(self.buf) < n:
            self.buf = np.concatenate([self.buf, self.rng.permutation(self.pool)])
        out, self.buf = self.buf[:n], self.buf[n:]
        return out


def _pad(idx_list: list[np.ndarray], n: int | None = None):
    n = n or max(1, max(len(i) for i in idx_list))
    idx = np.zeros((len(idx_list), n), np.int32)
    mask = np.zeros((len(idx_list), n), np.float32)
    for k, i in enumerate(idx_list):
        idx[k, : len(i)], mask[k, : len(i)] = i, 1.0
    return idx, mask


def init_stack(name: str, n_inputs: int, l_d: int, seeds: list[int], n_text: int = 384):
    models = [build(name, n_inputs, l_d, s, n_text) for s in seeds]
    graphdef, params, rest = nnx.split(models[0], nnx.Param, ...)
    ps = [nnx.split(m, nnx.Param, ...)[1:] for m in models]
    stack = lambda trees: jax.tree.map(lambda *a: jnp.stack(a), *trees)  # noqa: E731
    return graphdef, stack([p for p, _ in ps]), stack([r for _, r in ps])


def train_folds(name: str, data: FoldData, cfg: TrainConfig, progress: bool = False,
                desc: str | None = None) -> TrainResult:
    """Train model ``name`` on every fold of ``data`` at once; best weights per fold."""
    import time

    from tqdm import trange

    spec = MODELS[name]
    K = len(data.folds)
    seeds = [fold_seed(cfg.seed, int(data.t_h), list(MODELS).index(name), zlib.crc32(f.encode())) for f in data.folds]
    graphdef, params, rest = init_stack(name, data.x.shape[-1], data.l_d, seeds, data.emb.shape[-1])
    opt_state = optax.adam(cfg.learning_rate).init(params)
    batcher = Batcher(data, spec, cfg.capacity)
    epoch_fn, val_fn, _ = make_functions(graphdef, batcher, cfg.learning_rate)
    a = batcher.arrays
    B = cfg.batch_size
    n_max = max(len(i) for i in data.train_idx)
    S = cfg.steps_per_epoch or max(1, math.ceil(n_max / B))
    rngs = [np.random.default_rng(s) for s in seeds]
    v_idx, v_mask = (jnp.asarray(t) for t in _pad(data.val_idx, cfg.val_capacity))
    streams = [_Stream(batcher.pool(p), r) for p, r in zip(data.train_idx, rngs)]

    best = np.full(K, np.inf)
    best_epoch = np.zeros(K, int)
    wait = np.zeros(K, int)
    best_state = (params, rest)
    hist_t, hist_v = [], []
    t0 = time.perf_counter()
    compile_s = 0.0
    bar = trange(cfg.max_epochs, desc=desc or name, unit="epoch", disable=None if progress else True, leave=False)
    for ep in bar:
        idx = np.stack([s.take(S * B).reshape(S, B) for s in streams], axis=1)      # (S, K, B)
        t_ep = time.perf_counter()
        params, rest, opt_state, losses = epoch_fn(params, rest, opt_state, a, jnp.asarray(idx))
        losses = np.asarray(losses)
        if ep == 0:
            compile_s = time.perf_counter() - t_ep
        bad = np.flatnonzero(~np.isfinite(losses))
        if bad.size:
            k = int(bad[0])
            raise DivergenceError(f"{name}: training loss is {losses[k]} for fold {data.folds[k]} (held-out object) "
                                  f"at epoch {ep + 1} ({data.protocol} protocol, t_h = {data.t_h:g} s); "
                                  f"lower train.{name}.learning_rate")
        s, n = (np.asarray(t) for t in val_fn(params, rest, a, v_idx, v_mask))
        val = s / np.maximum(n, 1)
        active = wait < cfg.patience
        hist_t.append(np.where(active, losses, np.nan))
        hist_v.append(np.where(active, val, np.nan))
        improved = active & (val < best)
        if improved.any():
            sel = jnp.asarray(improved)
            pick = lambda new, old: jnp.where(sel.reshape((-1,) + (1,) * (new.ndim - 1)), new, old)  # noqa: E731
            best_state = jax.tree.map(pick, (params, rest), best_state)
        best = np.where(improved, val, best)
        best_epoch = np.where(improved, ep + 1, best_epoch)
        wait = np.where(improved, 0, wait + active)
        bar.set_postfix(train=f"{np.nanmean(losses):.3g}", val=f"{np.nanmean(val):.3g}")
        if (wait >= cfg.patience).all():
            break
    seconds = time.perf_counter() - t0
    return TrainResult(name, graphdef, best_state, {"train_loss": np.array(hist_t), "val_loss": np.array(hist_v)},
                       best_epoch, len(hist_t), list(data.folds), S, S * B * K * len(hist_t), seconds, compile_s,
                       {"learning_rate": cfg.learning_rate})


def predict_folds(res: TrainResult, data: FoldData, chunk: int = 512, capacity: int | None = None) -> list[np.ndarray]:
    """Test predictions per fold in absolute metres, (n_test, l_d, 2) each (fixed-size chunks: one compile)."""
    spec = MODELS[res.model]
    batcher = Batcher(data, spec, capacity)
    _, _, predict = make_functions(res.graphdef, batcher, res.extra["learning_rate"])
    params, rest = res.state
    n = max(len(i) for i in data.test_idx)
    idx, _ = _pad(data.test_idx, chunk * math.ceil(n / chunk))
    outs = []
    for c in range(0, idx.shape[1], chunk):
        outs.append(np.asarray(predict(params, rest, batcher.arrays, jnp.asarray(idx[:, c:c + chunk]))))
    pred = np.concatenate(outs, axis=1)
    return [data.absolute(pred[k, : len(i)], i) for k, i in enumerate(data.test_idx)]


def _flat(tree) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {jax.tree_util.keystr(path): np.asarray(v) for path, v in leaves}


def save_stack(res: TrainResult, path, extra: dict[str, np.ndarray] | None = None) -> None:
    """Every fold's best weights (leading fold axis) and ``extra`` arrays as one .npz, atomically."""
    from leeway.io import atomic_path

    flat = _flat(res.state)
    flat.update({f"__{k}": np.asarray(v) for k, v in (extra or {}).items()})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **flat)


def load_stack(name: str, path, n_numeric: int, l_d: int, n_folds: int, n_text: int = 384):
    """(graphdef, (params, rest)) of a file written by :func:`save_stack`."""
    graphdef, params, rest = init_stack(name, n_numeric, l_d, list(range(n_folds)), n_text)
    data = dict(np.load(path))
    leaves, treedef = jax.tree_util.tree_flatten_with_path((params, rest))
    missing = [jax.tree_util.keystr(p) for p, _ in leaves if jax.tree_util.keystr(p) not in data]
    if missing:
        raise ValueError(f"{path}: weights lack {missing[:3]} (a different model or size?)")
    new = [jnp.asarray(data[jax.tree_util.keystr(p)]) for p, _ in leaves]
    return graphdef, jax.tree_util.tree_unflatten(treedef, new)
