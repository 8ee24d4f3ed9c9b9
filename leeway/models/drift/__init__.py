"""Drift models of the paper (§III-B, §III-C, §IV-B) and their fold-batched trainer.

Every neural model is a Flax NNX module with the same call::

    model(x, y_dec, emb=None, train=False) -> (batch, n_out, 2)

``x`` (batch, l_e, F) are the standardised numeric encoder inputs, ``emb`` (batch, 384) the
object's text embedding for the multi-modal models, appended to every step (the paper's
p = F + 384 inputs, [x_t ; e]); ``y_dec`` (batch, l_d, 2) the standardised teacher-forcing
decoder inputs (zero start token).  One-step models (RNN, TCN) ignore ``y_dec`` and return one
step; sequence-to-sequence models return ``l_d`` steps and are causal in ``y_dec``.

Built with ``correction=True`` (the forecast protocol, :mod:`leeway.models.drift.correction`) a
model is a correction network: ``y_dec`` (batch, l_d, N_DEC) is what is known at the origin about
each lead, every model returns ``l_d`` steps (the one-step models through a direct head on their
last state and the decoder inputs), the output layer starts at zero, and a linear highway
(:class:`~leeway.models.drift.layers.Highway`, also zero at the start) is added to its output.
The curve fit (:mod:`leeway.models.drift.curve_fit`) is a least-squares physics model, not a module.
"""

from __future__ import annotations

from leeway.registry import MODELS, ModelSpec  # noqa: F401  (the registry, re-exported)


def build(name: str, n_inputs: int, l_d: int, seed: int, n_text: int = 384, correction: bool = False):
    """A freshly initialised neural model (``n_inputs`` numeric features; ``n_text`` embedding size;
    ``correction``: the physics-plus-correction form)."""
    from flax import nnx

    from leeway.models.drift.correction import N_DEC

    rngs = nnx.Rngs(seed)
    kw = {"n_dec": N_DEC, "zero_out": True} if correction else {}
    head = {"l_d": l_d} if correction else {}
    net = None
    if name == "rnn":
        from leeway.models.drift.rnn import RNN
        net = RNN(n_inputs, **kw, **head, rngs=rngs)
    elif name == "tcn":
        from leeway.models.drift.tcn import TCN
        net = TCN(n_inputs, **kw, **head, rngs=rngs)
    elif name == "sts_lstm":
        from leeway.models.drift.sts_lstm import STSLSTM
        net = STSLSTM(n_inputs, **kw, rngs=rngs)
    elif name == "mm_attention_sts_lstm":
        from leeway.models.drift.mm_attention_sts_lstm import MMAttentionSTSLSTM
        net = MMAttentionSTSLSTM(n_inputs, n_text, **kw, rngs=rngs)
    elif name == "mm_sts_transformer":
        from leeway.models.drift.mm_sts_transformer import MMSTSTransformer
        net = MMSTSTransformer(n_inputs, n_text, max_len=max(64, 2 * l_d), **kw, rngs=rngs)
    if net is not None:
        if correction:
            from leeway.models.drift.layers import Correction
            return Correction(net, n_inputs, N_DEC, l_d, rngs=rngs)
        return net
    raise ValueError(f"unknown drift model {name!r}; expected one of {[m for m in MODELS if MODELS[m].neural]}")
