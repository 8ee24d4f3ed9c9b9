"""The models' registry: the drift models' names, the paper's labels and what each takes, and the
coefficient CNN variants (pure data, so the params can name the models without importing them;
:mod:`leeway.models.drift` and :mod:`leeway.models.coefficients` build them)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ModelSpec:
    name: str          # params.yaml / file name
    label: str         # the paper's name
    seq2seq: bool      # predicts l_d steps (else one step ahead)
    text: bool         # takes the sentence-transformer embedding
    neural: bool = True


MODELS = {
    "curve_fit": ModelSpec("curve_fit", "Curve fit", False, False, neural=False),
    "rnn": ModelSpec("rnn", "RNN", False, False),
    "tcn": ModelSpec("tcn", "TCN", False, False),
    "sts_lstm": ModelSpec("sts_lstm", "STS-LSTM", True, False),
    "mm_attention_sts_lstm": ModelSpec("mm_attention_sts_lstm", "MM-Attention-STS-LSTM", True, True),
    "mm_sts_transformer": ModelSpec("mm_sts_transformer", "MM-STS-Transformer", True, True),
}


# coefficient CNN name -> number of attention heads (None: the lightweight CNN of Algorithm 1)
VARIANTS = {"lightweight_cnn": None, "cnn_attention_1": 1, "cnn_attention_2": 2,
            "cnn_attention_4": 4, "cnn_attention_8": 8}
