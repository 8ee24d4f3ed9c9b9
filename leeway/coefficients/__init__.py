"""Coefficient CNN (paper §II-B.2, §IV-A): geometry image -> (C_D, C_L)."""

# name -> number of attention heads (None: the lightweight CNN of Algorithm 1)
VARIANTS = {"lightweight_cnn": None, "cnn_attention_1": 1, "cnn_attention_2": 2,
            "cnn_attention_4": 4, "cnn_attention_8": 8}


class ImageError(ValueError):
    """An image the CNN cannot use (wrong size, colour, empty)."""
