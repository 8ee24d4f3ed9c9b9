"""MM-Attention-STS-LSTM (§III-B, Eqs. enc, dec, kqv, sdatt, lstm:out; Algorithm 3).

Encoder: two LSTM layers (64, 64) over the multi-modal inputs X^e (numeric + text embedding);
H = [h^(2)_1 .. h^(2)_le].  Decoder: one LSTM layer (64) initialised with (h^(2)_le, c^(2)_le),
driven by the teacher-forcing inputs Y^d.  At every decoder step u: q_u = h^(3)_u W^Q,
k_t = h^(2)_t W^K, v_t = h^(2)_t W^V (d_k = 32), one-head scaled dot-product attention over the
encoder steps, c_u = sum_t a_ut v_t, and y_u = W^out [h^(3)_u || c_u] + b^out, W^out in R^{2x96}.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from leeway.models.drift.layers import StackedRNN, output_layer


class MMAttentionSTSLSTM(nnx.Module):
    def __init__(self, n_inputs: int, n_text: int = 384, enc: tuple[int, int] = (64, 64), dec: int = 64,
                 d_k: int = 32, n_dec: int = 2, zero_out: bool = False, *, rngs: nnx.Rngs):
        if dec != enc[-1]:
            raise ValueError("the decoder is initialised from the encoder's top layer: sizes must match")
        self.encoder = StackedRNN("lstm", enc, n_inputs + n_text, rngs=rngs)   # p = 15 (17) + 384
        self.decoder = StackedRNN("lstm", (dec,), n_dec, rngs=rngs)
        self.wq = nnx.Linear(dec, d_k, use_bias=False, rngs=rngs)
        self.wk = nnx.Linear(enc[-1], d_k, use_bias=False, rngs=rngs)
        self.wv = nnx.Linear(enc[-1], d_k, use_bias=False, rngs=rngs)
        self.out = output_layer(dec + d_k, 2, zero_out, rngs=rngs)       # W^out in R^{2 x 96}
        self.d_k = d_k

    def attention(self, h_dec, h_enc):
        """Context vectors c_u (B, l_d, d_k) and weights a_ut (B, l_d, l_e)."""
        q, k, v = self.wq(h_dec), self.wk(h_enc), self.wv(h_enc)
        a = jax.nn.softmax(jnp.einsum("bud,btd->but", q, k) / jnp.sqrt(self.d_k), axis=-1)
        return jnp.einsum("but,btd->bud", a, v), a

    def __call__(self, x, y_dec, emb=None, train: bool = False):
        h_enc, carries = self.encoder(x, extra=emb)
        h_dec, _ = self.decoder(y_dec, [carries[-1]])
        ctx, _ = self.attention(h_dec, h_enc)
        return self.out(jnp.concatenate([h_dec, ctx], axis=-1))
