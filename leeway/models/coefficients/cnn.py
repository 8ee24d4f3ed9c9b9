"""The lightweight CNN of Algorithm 1 and the attention-augmented CNN of §IV-A, in Flax NNX.

Both take images ``(batch, 128, 128, 1)`` scaled to [0, 1] and return ``(batch, 2)`` =
(C_D, C_L) (in the units the targets were given: the trainer standardises them).
Convolutions use 'VALID' padding, as the paper's TensorFlow/Keras ``Conv2D`` default:
128 -> 124 -> 62 -> 60 -> 30 -> 28 -> 14, so X^c is 14 x 14 x 32.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from leeway.models.coefficients import VARIANTS

_DN = ("NHWC", "HWIO", "NHWC")

# Compiler options of every jitted CNN program of the fast path.  XLA's CPU backend hands
# convolutions to YNNPACK fusions by default; on this machine's CPUs these ran the 3x3 convolutions
# 6-8x slower than XLA's own convolution (conv2 forward, batch 32: 177 vs 28 ms; its kernel
# gradient 312 vs 66 ms), and a dense matmul a little slower too (9.2 vs 7.9 ms at 1024^2).
# Set per program (not by XLA_FLAGS), so the reference path keeps the defaults it was measured with.
XLA_OPTIONS = {"xla_cpu_experimental_ynn_fusion_type": ""}


def conv2d(x, k):
    """A 'VALID', stride-1 NHWC convolution (XLA's, with its own gradient)."""
    return jax.lax.conv_general_dilated(x, k, (1, 1), "VALID", dimension_numbers=_DN)


def _window(x):
    n, h, w, c = x.shape
    return x[:, : h // 2 * 2, : w // 2 * 2].reshape(n, h // 2, 2, w // 2, 2, c)


@jax.custom_vjp
def max_pool2(x):
    """2x2 max pooling, stride 2 ('VALID': an odd last row/column dropped) as a reshape and a max.

    Its gradient goes to the first maximum of each window in row-major order, as Flax's
    ``max_pool`` (select-and-scatter with ``>=``) gives it, but as one elementwise pass: XLA's CPU
    select-and-scatter, and the tie-splitting gradient of a max reduction, were measured slower."""
    return _window(x).max(axis=(2, 4))


def _max_pool2_fwd(x):
    p = max_pool2(x)
    return p, (x, p)


def _max_pool2_bwd(res, g):
    x, p = res
    n, h, w, c = x.shape
    win = _window(x)
    pb, gb = p[:, :, None, :, None], g[:, :, None, :, None]
    taken = jnp.zeros(p.shape, bool)[:, :, None, :, None]
    parts = []
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):                       # window order of reduce_window
        hit = (win[:, :, i:i + 1, :, j:j + 1] == pb) & ~taken
        taken = taken | hit
        parts.append(jnp.where(hit, gb, 0.0))
    top = jnp.concatenate(parts[:2], axis=4)
    bottom = jnp.concatenate(parts[2:], axis=4)
    gx = jnp.concatenate([top, bottom], axis=2).reshape(n, h // 2 * 2, w // 2 * 2, c)
    return (jnp.pad(gx, ((0, 0), (0, h - h // 2 * 2), (0, w - w // 2 * 2), (0, 0))),)


max_pool2.defvjp(_max_pool2_fwd, _max_pool2_bwd)


class ConvFeatures(nnx.Module):
    """Conv2D(64, 5x5, ReLU) -> MaxPool 2x2 -> Conv2D(32, 3x3, ReLU) -> MaxPool -> Conv2D(32, 3x3, ReLU) -> MaxPool.

    ``fast=False`` runs Flax's own ``nnx.Conv`` and ``nnx.max_pool`` (the same function and the
    same gradients, the reference for ``bench/coefficients.py`` and the tests); the fast path is
    meant to be compiled with :data:`XLA_OPTIONS`."""

    def __init__(self, *, rngs: nnx.Rngs, fast: bool = True):
        self.conv1 = nnx.Conv(1, 64, (5, 5), padding="VALID", rngs=rngs)
        self.conv2 = nnx.Conv(64, 32, (3, 3), padding="VALID", rngs=rngs)
        self.conv3 = nnx.Conv(32, 32, (3, 3), padding="VALID", rngs=rngs)
        self.fast = fast

    def __call__(self, x):
        for conv in (self.conv1, self.conv2, self.conv3):
            if self.fast:       # max(relu(z + b)) = relu(max(z) + b): the ReLU on a quarter of the values
                x = jax.nn.relu(max_pool2(conv2d(x, conv.kernel[...])) + conv.bias[...])
            else:
                x = nnx.max_pool(jax.nn.relu(conv(x)), (2, 2), strides=(2, 2))
        return x


def feature_shape(image_size: int) -> tuple[int, int, int]:
    s = image_size
    for k in (5, 3, 3):
        s = (s - k + 1) // 2
    return s, s, 32


class LightweightCNN(nnx.Module):
    """Algorithm 1: conv features -> Flatten -> Dense(32, ReLU) -> Dense(2)."""

    def __init__(self, image_size: int = 128, *, rngs: nnx.Rngs, fast: bool = True):
        h, w, c = feature_shape(image_size)
        self.features = ConvFeatures(rngs=rngs, fast=fast)
        self.dense1 = nnx.Linear(h * w * c, 32, rngs=rngs)
        self.dense2 = nnx.Linear(32, 2, rngs=rngs)

    def __call__(self, x):
        xc = self.features(x)
        u = jax.nn.relu(self.dense1(xc.reshape(xc.shape[0], -1)))
        return self.dense2(u)


class AttentionCNN(nnx.Module):
    """§IV-A: X^c reshaped to S = L W tokens of C channels + a learned positional embedding
    (random-normal initialised), multi-head self-attention with d_k = 32 per head, global
    average pooling, Dense(32, ReLU) -> Dense(2)."""

    def __init__(self, num_heads: int, image_size: int = 128, key_dim: int = 32, *, rngs: nnx.Rngs,
                 fast: bool = True):
        h, w, c = feature_shape(image_size)
        self.features = ConvFeatures(rngs=rngs, fast=fast)
        self.pos = nnx.Param(jax.random.normal(rngs.params(), (h * w, c)) * 0.02)
        self.attention = nnx.MultiHeadAttention(num_heads=num_heads, in_features=c,
                                                qkv_features=num_heads * key_dim, out_features=c,
                                                decode=False, rngs=rngs)
        self.dense1 = nnx.Linear(c, 32, rngs=rngs)
        self.dense2 = nnx.Linear(32, 2, rngs=rngs)

    def __call__(self, x):
        xc = self.features(x)
        seq = xc.reshape(xc.shape[0], -1, xc.shape[-1]) + self.pos[...]
        att = self.attention(seq)
        pooled = jnp.mean(att, axis=1)
        return self.dense2(jax.nn.relu(self.dense1(pooled)))


LABELS = {"lightweight_cnn": "Lightweight CNN", "cnn_attention_1": "CNN + Attention (1 head)",
          "cnn_attention_2": "CNN + Attention (2 heads)", "cnn_attention_4": "CNN + Attention (4 heads)",
          "cnn_attention_8": "CNN + Attention (8 heads)"}
# Table III of the paper (validation set, real CFD labels of 179 geometries)
PAPER_TABLE_III = {"lightweight_cnn": (1.5537, 0.9239), "cnn_attention_1": (8.9316, 2.4267),
                   "cnn_attention_2": (2.3282, 1.1990), "cnn_attention_4": (6.0433, 1.8047),
                   "cnn_attention_8": (5.0413, 1.5854)}


def build(variant: str, seed: int, image_size: int = 128, fast: bool = True) -> nnx.Module:
    if variant not in VARIANTS:
        raise ValueError(f"unknown CNN variant {variant!r}; expected one of {list(VARIANTS)}")
    heads = VARIANTS[variant]
    rngs = nnx.Rngs(params=seed)
    if heads is None:
        return LightweightCNN(image_size, rngs=rngs, fast=fast)
    return AttentionCNN(heads, image_size, rngs=rngs, fast=fast)
