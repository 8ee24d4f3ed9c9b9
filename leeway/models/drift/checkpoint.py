"""Checkpoint I/O of the fold-stacked drift models (one .npz per model, protocol and t_h)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx

from leeway.models.drift import build


def init_stack(name: str, n_inputs: int, l_d: int, seeds: list[int], n_text: int = 384, correction: bool = False):
    """(graphdef, params, rest) of ``len(seeds)`` freshly initialised models stacked on a fold axis."""
    models = [build(name, n_inputs, l_d, s, n_text, correction) for s in seeds]
    graphdef, params, rest = nnx.split(models[0], nnx.Param, ...)
    ps = [nnx.split(m, nnx.Param, ...)[1:] for m in models]
    stack = lambda trees: jax.tree.map(lambda *a: jnp.stack(a), *trees)
    return graphdef, stack([p for p, _ in ps]), stack([r for _, r in ps])


def flat(tree) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {jax.tree_util.keystr(path): np.asarray(v) for path, v in leaves}


def save_stack(state, path, extra: dict[str, np.ndarray] | None = None) -> None:
    """Every fold's weights (leading fold axis) and ``extra`` arrays as one .npz, atomically."""
    from leeway.io import atomic_path

    arrays = flat(state)
    arrays.update({f"__{k}": np.asarray(v) for k, v in (extra or {}).items()})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)


def load_stack(name: str, path, n_numeric: int, l_d: int, n_folds: int, n_text: int = 384, correction: bool = False):
    """(graphdef, (params, rest)) of a file written by :func:`save_stack`."""
    graphdef, params, rest = init_stack(name, n_numeric, l_d, list(range(n_folds)), n_text, correction)
    data = dict(np.load(path))
    leaves, treedef = jax.tree_util.tree_flatten_with_path((params, rest))
    missing = [jax.tree_util.keystr(p) for p, _ in leaves if jax.tree_util.keystr(p) not in data]
    if missing:
        raise ValueError(f"{path}: weights lack {missing[:3]} (a different model or size?)")
    new = [jnp.asarray(data[jax.tree_util.keystr(p)]) for p, _ in leaves]
    return graphdef, jax.tree_util.tree_unflatten(treedef, new)
