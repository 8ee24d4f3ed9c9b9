"""MM-STS-Transformer (§III-C, Eqs. project, enc:MHA, encffn, MSA, crossatt, ffn_d, trout; Algorithm 4).

Written as the paper writes it, LayerNorms and residuals included:

    Z0  = LN(W^E X^e + b^E + PE)                 (input embedding, d_m = 64, sinusoidal PE)
    Z0  = LN(Z0)                                  (Algorithm 4, line 2)
    U^e = LN(MHA(Z0))                             (4 heads, d_k = 64; no residual, as written)
    Z1  = LN(FFN_e(U^e))                          (f = 128, ReLU; no residual, as written)
    D0  = LN(W^D Y^d + b^D + PE)                  (output embedding)
    U^d = LN(D0 + MaskedMHA(D0))                  (causal mask 1_{j <= i})
    U2  = LN(U^d + CrossMHA(U^d, Z1))
    D1  = LN(U2 + FFN_d(U2))
    Y   = W^P D1 + b^P
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from flax import nnx

from leeway.models.drift.layers import output_layer


def sinusoidal_encoding(length: int, d_m: int) -> np.ndarray:
    """PE(t, 2i) = sin(t / 10000^(2i/d_m)), PE(t, 2i+1) = cos(...)."""
    t = np.arange(length)[:, None]
    i = np.arange(0, d_m, 2)[None, :]
    pe = np.zeros((length, d_m), np.float32)
    pe[:, 0::2] = np.sin(t / 10000 ** (i / d_m))
    pe[:, 1::2] = np.cos(t / 10000 ** (i / d_m))
    return pe


class MMSTSTransformer(nnx.Module):
    def __init__(self, n_inputs: int, n_text: int = 384, d_m: int = 64, heads: int = 4, d_k: int = 64, f: int = 128,
                 max_len: int = 64, n_dec: int = 2, zero_out: bool = False, *, rngs: nnx.Rngs):

        mha = lambda: nnx.MultiHeadAttention(heads, d_m, qkv_features=heads * d_k, out_features=d_m,
                                             decode=False, deterministic=True, keep_rngs=False,
                                             rngs=rngs)
        ln = lambda: nnx.LayerNorm(d_m, rngs=rngs)
        self.embed_in = nnx.Linear(n_inputs, d_m, rngs=rngs)
        self.embed_text = nnx.Linear(n_text, d_m, use_bias=False, rngs=rngs)   # W^E's text columns: W^E [x_t; e] = W_x x_t + W_e e
        self.embed_out = nnx.Linear(n_dec, d_m, rngs=rngs)
        self.pe = nnx.Variable(jnp.asarray(sinusoidal_encoding(max_len, d_m)))
        self.ln_in, self.ln_in2, self.ln_att_e, self.ln_ffn_e = ln(), ln(), ln(), ln()
        self.ln_out, self.ln_msa, self.ln_cross, self.ln_ffn_d = ln(), ln(), ln(), ln()
        self.att_e, self.msa, self.cross = mha(), mha(), mha()
        self.ffn_e1, self.ffn_e2 = nnx.Linear(d_m, f, rngs=rngs), nnx.Linear(f, d_m, rngs=rngs)
        self.ffn_d1, self.ffn_d2 = nnx.Linear(d_m, f, rngs=rngs), nnx.Linear(f, d_m, rngs=rngs)
        self.proj = output_layer(d_m, 2, zero_out, rngs=rngs)

    def encode(self, x, emb):
        pe = self.pe[...][: x.shape[1]]
        z0 = self.ln_in2(self.ln_in(self.embed_in(x) + self.embed_text(emb)[:, None, :] + pe))
        u = self.ln_att_e(self.att_e(z0, z0, z0))
        return self.ln_ffn_e(self.ffn_e2(nnx.relu(self.ffn_e1(u))))

    def decode(self, y_dec, z1):
        l_d = y_dec.shape[1]
        d0 = self.ln_out(self.embed_out(y_dec) + self.pe[...][:l_d])
        causal = jnp.tril(jnp.ones((l_d, l_d), bool))[None, None]
        u = self.ln_msa(d0 + self.msa(d0, d0, d0, mask=causal))
        u2 = self.ln_cross(u + self.cross(u, z1, z1))
        d1 = self.ln_ffn_d(u2 + self.ffn_d2(nnx.relu(self.ffn_d1(u2))))
        return self.proj(d1)

    def __call__(self, x, y_dec, emb=None, train: bool = False):
        return self.decode(y_dec, self.encode(x, emb))
