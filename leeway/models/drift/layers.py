"""Recurrent layers shared by the drift models.

Flax's fused-gate cells (``OptimizedLSTMCell``, ``SimpleCell``) stepped through the window, every
layer at each step.  The windows are short (l_e, l_d ~ 10), so the loop is unrolled in Python:
XLA compiles it into one straight-line program, faster on CPU than a ``lax.scan`` of the same
cell (and than precomputing each layer's input projections over the whole sequence: 24 vs 29 ms
for a forward+backward of 160 windows x 20 steps here).
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import nnx

from leeway.models.drift.correction import DECODER_INPUTS

MODE_COLUMN = DECODER_INPUTS.index("persistence_mode")


class StackedRNN(nnx.Module):
    """Recurrent layers one on top of the other; returns the top layer's outputs and every final carry."""

    def __init__(self, kind: str, sizes: tuple[int, ...], n_in: int, *, rngs: nnx.Rngs):
        make = {"lstm": nnx.OptimizedLSTMCell, "simple": nnx.SimpleCell}[kind]
        dims = (n_in,) + tuple(sizes)
        self.cells = nnx.List([make(dims[i], dims[i + 1], rngs=rngs) for i in range(len(sizes))])
        self.kind = kind
        self.sizes = tuple(sizes)

    def zero_carry(self, batch: int, dtype=jnp.float32):
        z = lambda n: jnp.zeros((batch, n), dtype)
        return [(z(n), z(n)) if self.kind == "lstm" else z(n) for n in self.sizes]

    def __call__(self, x, carries=None, extra=None):
        """x (B, T, n) -> outputs (B, T, sizes[-1]) and the final carries ((c, h) for an LSTM).

        ``extra`` (B, E), a per-window constant input (the text embedding), is appended to every
        step's input: the first layer sees [x_t ; e], p = n + E inputs."""
        if extra is not None:
            x = jnp.concatenate([x, jnp.broadcast_to(extra[:, None, :], x.shape[:2] + extra.shape[-1:])], axis=-1)
        carries = list(carries) if carries is not None else self.zero_carry(x.shape[0], x.dtype)
        outs = []
        for t in range(x.shape[1]):
            h = x[:, t]
            for i, cell in enumerate(self.cells):
                carries[i], h = cell(carries[i], h)
            outs.append(h)
        return jnp.stack(outs, axis=1), carries


def output_layer(n_in: int, n_out: int, zero: bool, *, rngs: nnx.Rngs, **kw) -> nnx.Linear:
    """The model's output layer; ``zero``: kernel and bias start at zero (a correction network
    whose untrained output is no correction)."""
    if zero:
        kw["kernel_init"] = nnx.initializers.zeros_init()
    return nnx.Linear(n_in, n_out, rngs=rngs, **kw)


def direct_head(h, y_dec, out: nnx.Linear, l_d: int):
    """A one-step model's correction head: its last state (B, H) and every lead's decoder inputs
    (B, l_d, D) -> (B, l_d, 2)."""
    z = jnp.concatenate([h, y_dec.reshape(y_dec.shape[0], -1)], axis=-1)
    return out(z).reshape(h.shape[0], l_d, 2)


class Highway(nnx.Module):
    """The linear part of a correction network (as LSTNet's autoregressive highway): from the
    encoder's last step, mean and linear trend of every input (3 F) to every lead, plus a map of
    each lead's decoder inputs; both start at zero.  Gradient descent finds a linear correction
    (extrapolating the recent forcing, say) here quickly, the network the rest."""

    def __init__(self, n_inputs: int, n_dec: int, l_d: int, *, rngs: nnx.Rngs):
        zero = nnx.initializers.zeros_init()
        self.enc = nnx.Linear(3 * n_inputs, 2 * 2 * l_d, kernel_init=zero, rngs=rngs)   # one map per forcing mode
        self.dec = nnx.Linear(n_dec, 2, kernel_init=zero, use_bias=False, rngs=rngs)
        self.l_d = l_d

    def __call__(self, x, y_dec):
        """``y_dec`` (B, l_d, N_DEC): the decoder inputs of correction.DECODER_INPUTS; the map of
        the window's forcing mode is picked by its persistence_mode column."""
        L = x.shape[1]
        tc = jnp.arange(L) - (L - 1) / 2
        trend = jnp.einsum("l,blf->bf", tc, x) / jnp.maximum(jnp.sum(tc ** 2), 1.0)
        z = jnp.concatenate([x[:, -1], x.mean(axis=1), trend], axis=-1)
        both = self.enc(z).reshape(x.shape[0], 2, self.l_d, 2)
        p = y_dec[:, :1, MODE_COLUMN:MODE_COLUMN + 1]              # (B, 1, 1): 1 under persistence forcing
        return (1 - p) * both[:, 0] + p * both[:, 1] + self.dec(y_dec)


class Correction(nnx.Module):
    """A correction network: one of the paper's architectures plus the linear highway."""

    def __init__(self, net: nnx.Module, n_inputs: int, n_dec: int, l_d: int, *, rngs: nnx.Rngs):
        self.net = net
        self.highway = Highway(n_inputs, n_dec, l_d, rngs=rngs)

    def __call__(self, x, y_dec, emb=None, train: bool = False):
        return self.net(x, y_dec, emb=emb, train=train) + self.highway(x, y_dec)
