"""Benchmark: the test suite's compile effort (tests/conftest.py), full XLA optimisation and then most of it off.

Runs the same test files (default: the whole suite) twice in one run, as `make test` does (two
xdist workers, a file per worker): first with every test compiled as the pipeline compiles (``LEEWAY_TEST_FAST_COMPILE=0``),
then as `make test` runs them (JAX's ``jax_disable_most_optimizations`` for every test not marked
``xla_optimized``). Both runs must pass (the same assertions hold at either effort); prints both
wall and CPU times (user + system of every process) and their ratios. A few files make a poor
sample: their wall time is the longest worker's, often a marked file's (tests/test_cfd.py).

    python bench/test_compile.py [tests/test_drift.py tests/test_no_future.py ...] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import platform

from test_cache import run_suite

DEFAULT = ["tests"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", default=DEFAULT)
    ap.add_argument("--json", help="also write the figures as JSON to this file")
    args = ap.parse_args()
    wall, cpu = {}, {}
    for fast in (False, True):
        what = "most optimisations off" if fast else "full optimisation"
        wall[fast], cpu[fast] = run_suite(args.files, {"LEEWAY_TEST_FAST_COMPILE": "1" if fast else "0"}, what)
        print(f"{what:>22}: wall {wall[fast]:7.1f} s, CPU {cpu[fast]:7.1f} s  ({' '.join(args.files)})", flush=True)
    print(f"speed-up: wall {wall[False] / wall[True]:.2f}x, CPU {cpu[False] / cpu[True]:.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"files": args.files, "full_wall_s": round(wall[False], 1), "fast_wall_s": round(wall[True], 1),
                       "full_cpu_s": round(cpu[False], 1), "fast_cpu_s": round(cpu[True], 1),
                       "wall_speedup": round(wall[False] / wall[True], 3), "cpu_speedup": round(cpu[False] / cpu[True], 3),
                       "machine": platform.platform()}, f, indent=1)


if __name__ == "__main__":
    main()
