"""A process's runtime set-up, shared by the stages and the worker processes they start: logging
and JAX's persistent compilation cache."""

from __future__ import annotations

import logging
import os
import sys

CACHE_ENV = "LEEWAY_JAX_CACHE"


def persistent_compilation_cache() -> str:
    """JAX's persistent compilation cache for a stage run (and the processes it starts): the XLA
    programs one run compiles are loaded, not recompiled, by the next run or another stage that
    compiles the same program (e.g. cfd_label the Jacobian buckets cfd_validate compiled).
    Directory ``.jax_cache/`` of the working directory; ``LEEWAY_JAX_CACHE`` names another, or ""
    disables it.  Outputs do not depend on it (the cache holds compiled code, keyed by the program,
    the compile options and the JAX version).  Returns the directory ("" when disabled)."""
    d = os.environ.get(CACHE_ENV, os.path.abspath(".jax_cache"))
    if not d:
        return ""
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", d)
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")
    if "jax" in sys.modules:       # imported already by the stage module: set its config as well
        import jax
        jax.config.update("jax_compilation_cache_dir", os.environ["JAX_COMPILATION_CACHE_DIR"])
        jax.config.update("jax_persistent_cache_min_compile_time_secs",
                          float(os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"]))
    return os.environ["JAX_COMPILATION_CACHE_DIR"]


def configure_process() -> None:
    """A stage's logging and JAX compilation cache, for the stage and the worker processes it starts."""
    persistent_compilation_cache()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s",
                        datefmt="%H:%M:%S")
    for noisy in ("distributed", "jax", "absl", "sentence_transformers", "httpx"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
