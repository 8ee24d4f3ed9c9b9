"""Temporal convolutional network (§IV-B, Table V).

Causal dilated 1-D convolutions with dilations 32, 16, 8 and kernel 11 -- y_t = b + sum_j
W_j x_{t - (k-1-j) d}, zero before the window's start, so an output never sees a later input --
each followed by batch normalisation and ReLU, He-normal initialisation, no skip connections;
the last step's features -> Dense(2).  One convolution per dilation with 64 filters (the
keras-tcn default filter count; the paper does not give it).

With l_e = 10 most dilated taps reach before the window (into the causal zero padding): only
taps with (k-1-j) d < l_e can touch data, so only those are evaluated -- the same output as the
padded convolution at a fraction of its cost (the others multiply zeros).
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import nnx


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
    def __init__(self, n_inputs: int, filters: int = 64, kernel: int = 11,
                 dilations: tuple[int, ...] = (32, 16, 8), *, rngs: nnx.Rngs):
        dims = (n_inputs,) + (filters,) * len(dilations)
        self.convs = nnx.List([CausalConv(dims[i], dims[i + 1], kernel, d, rngs=rngs) for i, d in enumerate(dilations)])
        self.norms = nnx.List([nnx.BatchNorm(filters, momentum=0.99, epsilon=1e-3, rngs=rngs) for _ in dilations])
        self.out = nnx.Linear(filters, 2, kernel_init=nnx.initializers.he_normal(), rngs=rngs)

    def __call__(self, x, y_dec=None, emb=None, train: bool = False):
        h = x
        for conv, norm in zip(self.convs, self.norms):
            h = nnx.relu(norm(conv(h), use_running_average=not train))
        return self.out(h[:, -1:])
