"""Baseline RNN (§IV-B, Table V): two simple-RNN layers (128, 64 units) + Dense(2), l_e -> next step.

As a correction network (``l_d`` given) the Dense reads the last state and every lead's decoder
inputs and returns all ``l_d`` steps."""

from __future__ import annotations

from flax import nnx

from leeway.models.drift.layers import StackedRNN, direct_head, output_layer


class RNN(nnx.Module):
    def __init__(self, n_inputs: int, units: tuple[int, int] = (128, 64), n_dec: int = 2, zero_out: bool = False,
                 l_d: int | None = None, *, rngs: nnx.Rngs):
        self.rnn = StackedRNN("simple", units, n_inputs, rngs=rngs)
        self.l_d = l_d
        n_in = units[-1] + (l_d * n_dec if l_d else 0)
        self.out = output_layer(n_in, 2 * (l_d or 1), zero_out, rngs=rngs)

    def __call__(self, x, y_dec=None, emb=None, train: bool = False):
        h, _ = self.rnn(x)
        if self.l_d:
            return direct_head(h[:, -1], y_dec, self.out, self.l_d)
        return self.out(h[:, -1:])          # (B, 1, 2): the step after the window
