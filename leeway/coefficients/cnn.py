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

from leeway.coefficients import VARIANTS


class ConvFeatures(nnx.Module):
    """Conv2D(64, 5x5, ReLU) -> MaxPool 2x2 -> Conv2D(32, 3x3, ReLU) -> MaxPool -> Conv2D(32, 3x3, ReLU) -> MaxPool."""

    def __init__(self, *, rngs: nnx.Rngs):
        self.conv1 = nnx.Conv(1, 64, (5, 5), padding="VALID", rngs=rngs)
        self.conv2 = nnx.Conv(64, 32, (3, 3), padding="VALID", rngs=rngs)
        self.conv3 = nnx.Conv(32, 32, (3, 3), padding="VALID", rngs=rngs)

    def __call__(self, x):
        for conv in (self.conv1, self.conv2, self.conv3):
            x = nnx.max_pool(jax.nn.relu(conv(x)), (2, 2), strides=(2, 2))
        return x


def feature_shape(image_size: int) -> tuple[int, int, int]:
    s = image_size
    for k in (5, 3, 3):
        s = (s - k + 1) // 2
    return s, s, 32


class LightweightCNN(nnx.Module):
    """Algorithm 1: conv features -> Flatten -> Dense(32, ReLU) -> Dense(2)."""

    def __init__(self, image_size: int = 128, *, rngs: nnx.Rngs):
        h, w, c = feature_shape(image_size)
        self.features = ConvFeatures(rngs=rngs)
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

    def __init__(self, num_heads: int, image_size: int = 128, key_dim: int = 32, *, rngs: nnx.Rngs):
        h, w, c = feature_shape(image_size)
        self.features = ConvFeatures(rngs=rngs)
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


def build(variant: str, seed: int, image_size: int = 128) -> nnx.Module:
    if variant not in VARIANTS:
        raise ValueError(f"unknown CNN variant {variant!r}; expected one of {list(VARIANTS)}")
    heads = VARIANTS[variant]
    rngs = nnx.Rngs(params=seed)
    if heads is None:
        return LightweightCNN(image_size, rngs=rngs)
    return AttentionCNN(heads, image_size, rngs=rngs)
