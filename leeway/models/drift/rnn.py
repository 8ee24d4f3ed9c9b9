"""Baseline RNN (§IV-B, Table V): two simple-RNN layers (128, 64 units) + Dense(2), l_e -> next step."""

from __future__ import annotations

from flax import nnx

from leeway.models.drift.layers import StackedRNN


class RNN(nnx.Module):
    def __init__(self, n_inputs: int, units: tuple[int, int] = (128, 64), *, rngs: nnx.Rngs):
        self.rnn = StackedRNN("simple", units, n_inputs, rngs=rngs)
        self.out = nnx.Linear(units[-1], 2, rngs=rngs)

    def __call__(self, x, y_dec=None, emb=None, train: bool = False):
        h, _ = self.rnn(x)
        return self.out(h[:, -1:])          # (B, 1, 2): the step after the window
