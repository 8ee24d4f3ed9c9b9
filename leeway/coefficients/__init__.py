"""Coefficient CNN (paper §II-B.2, §IV-A): geometry image -> (C_D, C_L)."""

from leeway.errors import ImageError  # noqa: F401  (re-exported)

# name -> number of attention heads (None: the lightweight CNN of Algorithm 1)
VARIANTS = {"lightweight_cnn": None, "cnn_attention_1": 1, "cnn_attention_2": 2,
            "cnn_attention_4": 4, "cnn_attention_8": 8}


