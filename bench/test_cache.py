"""Benchmark: the test suite's shared JAX compilation cache (tests/conftest.py), off and on.

Runs the same test files twice in one run, as `make test` does (two xdist workers, a file per
worker), first with the cache off (``LEEWAY_TEST_JAX_CACHE=0``) and then on, and prints both wall
times and their ratio. The repository's own ``.jax_cache/`` (which the stages the tests start
use) is moved aside for both runs, so neither finds programs compiled before.

    python bench/test_cache.py [tests/test_drift.py tests/test_cfd.py ...] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["tests/test_drift.py", "tests/test_no_future.py", "tests/test_cfd.py", "tests/test_coefficients.py"]


def run_suite(files: list[str], env: dict[str, str], what: str) -> tuple[float, float]:
    """Wall and CPU time (user + system, every process) of ``make test``'s pytest command on ``files``
    with ``env`` set; refuses a failing run."""
    import resource

    def cpu() -> float:
        u = resource.getrusage(resource.RUSAGE_CHILDREN)
        return u.ru_utime + u.ru_stime
    t, c = time.perf_counter(), cpu()
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadfile", "-p", "no:cacheprovider",
                        *files], cwd=ROOT, env={**os.environ, **env}, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"the tests failed ({what}):\n{r.stdout[-3000:]}")
    return time.perf_counter() - t, cpu() - c


def run(files: list[str], cache: bool) -> float:
    return run_suite(files, {"LEEWAY_TEST_JAX_CACHE": "1" if cache else "0"}, f"cache {'on' if cache else 'off'}")[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", default=DEFAULT)
    ap.add_argument("--json", help="also write the figures as JSON to this file")
    args = ap.parse_args()
    repo_cache = ROOT / ".jax_cache"
    aside = Path(tempfile.mkdtemp(prefix="jax-cache-aside-"))
    moved = repo_cache.exists()
    if moved:
        shutil.move(str(repo_cache), aside / "jax_cache")
    try:
        times = {}
        for cache in (False, True):
            shutil.rmtree(repo_cache, ignore_errors=True)
            times[cache] = run(args.files, cache)
            print(f"cache {'on ' if cache else 'off'}: {times[cache]:7.1f} s  ({' '.join(args.files)})")
    finally:
        shutil.rmtree(repo_cache, ignore_errors=True)
        if moved:
            shutil.move(str(aside / "jax_cache"), repo_cache)
        shutil.rmtree(aside, ignore_errors=True)
    print(f"speed-up: {times[False] / times[True]:.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"files": args.files, "off_s": round(times[False], 1), "on_s": round(times[True], 1),
                       "speedup": round(times[False] / times[True], 3), "machine": platform.platform()}, f, indent=1)


if __name__ == "__main__":
    main()
