"""Sequence-to-sequence LSTM (§IV-B, Table V): encoder LSTM 64, 64; decoder LSTM 64, 64 started
from the encoder's final (h, c) of the matching layer; a shared Dense(2) on every decoder state.
No attention and no text embedding."""

from __future__ import annotations

from flax import nnx

from leeway.models.drift.layers import StackedRNN, output_layer


class STSLSTM(nnx.Module):
    def __init__(self, n_inputs: int, enc: tuple[int, int] = (64, 64), dec: tuple[int, int] = (64, 64),
                 n_dec: int = 2, zero_out: bool = False, *, rngs: nnx.Rngs):
        if tuple(enc) != tuple(dec):
            raise ValueError("decoder layers are initialised from the encoder's: sizes must match")
        self.encoder = StackedRNN("lstm", enc, n_inputs, rngs=rngs)
        self.decoder = StackedRNN("lstm", dec, n_dec, rngs=rngs)
        self.out = output_layer(dec[-1], 2, zero_out, rngs=rngs)

    def __call__(self, x, y_dec, emb=None, train: bool = False):
        _, carries = self.encoder(x)
        h, _ = self.decoder(y_dec, carries)
        return self.out(h)                   # (B, l_d, 2)
