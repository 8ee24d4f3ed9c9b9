"""Parameter profiles: partial params files (``profiles/paper.yaml``) laid over ``params.yaml``.

A profile is applied either by rewriting ``params.yaml`` (:func:`apply_profile`) or as the
``-S key=value`` arguments of a DVC experiment (:func:`set_args`), whose values DVC parses as
YAML; :func:`profile_name` says which profile a params file is in.
"""

from __future__ import annotations

import json
import shlex
from collections.abc import Iterator
from pathlib import Path
from typing import Any

_MISSING = object()


def flatten(d: dict, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, leaf value) pairs of a nested mapping."""
    for k, v in d.items():
        if isinstance(v, dict):
            yield from flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def merge(base: dict, over: dict) -> dict:
    """``over`` laid onto ``base`` (nested mappings merged key by key; ``base`` is modified)."""
    for k, v in over.items():
        base[k] = merge(base.get(k, {}) if isinstance(base.get(k), dict) else {}, v) if isinstance(v, dict) else v
    return base


def lookup(d: dict, dotted: str) -> Any:
    for k in dotted.split("."):
        if not isinstance(d, dict) or k not in d:
            return _MISSING
        d = d[k]
    return d


def set_args(profile: dict) -> str:
    """``dvc exp run`` arguments that set every value of ``profile``.

    Values are written as JSON, which DVC's YAML parser reads back as the same value (``null``
    for None, ``true`` for True, lists as lists), each argument shell-quoted.
    """
    return " ".join(f"-S {shlex.quote(f'{k}={json.dumps(v)}')}" for k, v in flatten(profile))


def apply_profile(params: dict, profile: dict, name: str | Path = "profile") -> dict:
    """The params with the profile laid over them, validated (ParamsError naming the key)."""
    from pydantic import ValidationError

    from leeway.params import Params, ParamsError, format_errors

    merged = merge(json.loads(json.dumps(params)), profile)
    try:
        Params.model_validate(merged)
    except ValidationError as exc:
        raise ParamsError(format_errors(Path(name), exc)) from None
    return merged


def profile_name(params: dict, profile: dict) -> str:
    """'paper' if every setting the profile changes is in force, 'default' if none is, else custom."""
    from leeway.params import Params

    defaults = Params().model_dump()
    changed = [(k, v) for k, v in flatten(profile) if lookup(defaults, k) != v]   # what the profile changes
    hits = [lookup(params, k) == v for k, v in changed]
    if all(hits):
        return "paper"
    return "default" if not any(hits) else "custom (partly the paper profile)"
