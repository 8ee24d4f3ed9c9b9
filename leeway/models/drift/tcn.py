"""Temporal convolutional network (§IV-B, Table V).

Causal dilated 1-D convolutions -- y_t = b + sum_j W_j x_{t - (k-1-j) d}, zero before the
window's start, so an output never sees a later input -- each followed by batch normalisation
and ReLU, He-normal initialisation, no skip connections; the last step's features -> Dense(2).
One convolution per dilation with 64 filters (the keras-tcn default filter count; the paper does
not give it).

The paper's dilations 32, 16, 8 (kernel 11) reach far before an encoder of l_e = 6-10 steps:
every tap but the zero-shift one multiplies the causal zero padding, so that TCN sees the last
step alone.  Here the dilations are 1, 2, 4 with kernel 3: a receptive field of 15 steps, which
covers the encoder.  Taps that can only see the padding ((k-1-j) d >= l_e) are not evaluated.
As a correction network (``l_d`` given) the Dense reads the last step's features and every
lead's decoder inputs and returns all ``l_d`` steps.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import nnx

from leeway.models.drift.layers import direct_head, output_layer


class CausalConv(nnx.Module):
    def __init__(self, n_in: int, n_out: int, kernel: int, dilation: int, *, rngs: nnx.Rngs):
        self.kernel = nnx.Param(nnx.initializers.he_normal()(rngs.params(), (kernel, n_in, n_out)))
        self.bias = nnx.Param(jnp.zeros((n_out,)))
        self.k, self.d = kernel, dilation

    def __call__(self, x):
        T = x.shape[1]
        w = self.kernel[...]
        y = jnp.zeros(x.shape[:2] + (w.shape[-1],), x.dtype) + self.bias[...]
        for j in range(self.k):
            shift = (self.k - 1 - j) * self.d
            if shift >= T:
                continue                      # this tap only ever sees the zero padding
            xs = jnp.pad(x, ((0, 0), (shift, 0), (0, 0)))[:, :T] if shift else x
            y = y + xs @ w[j]
        return y


class TCN(nnx.Module):
    def __init__(self, n_inputs: int, filters: int = 64, kernel: int = 3,
                 dilations: tuple[int, ...] = (1, 2, 4), n_dec: int = 2, zero_out: bool = False,
                 l_d: int | None = None, *, rngs: nnx.Rngs):
        dims = (n_inputs,) + (filters,) * len(dilations)
        self.convs = nnx.List([CausalConv(dims[i], dims[i + 1], kernel, d, rngs=rngs) for i, d in enumerate(dilations)])
        self.norms = nnx.List([nnx.BatchNorm(filters, momentum=0.99, epsilon=1e-3, rngs=rngs) for _ in dilations])
        self.l_d = l_d
        n_in = filters + (l_d * n_dec if l_d else 0)
        self.out = output_layer(n_in, 2 * (l_d or 1), zero_out, kernel_init=nnx.initializers.he_normal(), rngs=rngs)

    def __call__(self, x, y_dec=None, emb=None, train: bool = False):
        h = x
        for conv, norm in zip(self.convs, self.norms):
            h = nnx.relu(norm(conv(h), use_running_average=not train))
        if self.l_d:
            return direct_head(h[:, -1], y_dec, self.out, self.l_d)
        return self.out(h[:, -1:])
