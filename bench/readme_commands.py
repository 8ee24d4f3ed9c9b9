"""Benchmark: the README's cheap quick-start commands, each as its own program (a process per
command, as tests/test_readme.py ran them before) against all of them through the console
script's entry point in one process (as it runs them now), with the same words, in a folder laid
out as the repository.  Prints each command's time both ways, the totals and their ratio, and
checks that both ways write the same files (the forecasts' members to 1e-9 degrees).

    python bench/readme_commands.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))


def written(root: Path) -> dict[str, Path]:
    return {str(p.relative_to(root)): p for p in root.rglob("*.nc") if "examples" not in p.parts}


def main() -> None:
    import os

    import numpy as np
    import xarray as xr
    from test_readme import CHEAP, lay_out_repository

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    sub, inproc = lay_out_repository(tmp / "subprocess"), lay_out_repository(tmp / "in_process")
    times = {}
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    for cmd in CHEAP:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "leeway.cli", *shlex.split(cmd)[1:]], cwd=sub, check=True,
                       capture_output=True, env=env)
        times[cmd] = [time.perf_counter() - t]
    from leeway.cli import main as cli_main

    here = Path.cwd()
    os.chdir(inproc)
    try:
        for cmd in CHEAP:
            t = time.perf_counter()
            assert cli_main(shlex.split(cmd)[1:]) == 0, cmd
            times[cmd].append(time.perf_counter() - t)
    finally:
        os.chdir(here)
    a_files, b_files = written(sub), written(inproc)
    assert sorted(a_files) == sorted(b_files), (sorted(a_files), sorted(b_files))
    for k in a_files:
        with xr.open_dataset(a_files[k]) as x, xr.open_dataset(b_files[k]) as y:
            for v in ("lat", "lon"):
                if v in x and v in y:
                    np.testing.assert_allclose(x[v].values, y[v].values, rtol=0, atol=1e-9, err_msg=f"{k} {v}")
    print(f"{'command':100s} {'process':>8s} {'in one':>8s}")
    for cmd, (p, q) in times.items():
        print(f"{cmd[:100]:100s} {p:7.1f}s {q:7.1f}s")
    tp, tq = sum(v[0] for v in times.values()), sum(v[1] for v in times.values())
    print(f"{'total':100s} {tp:7.1f}s {tq:7.1f}s   ratio {tp / tq:.2f}x  (same files: {len(a_files)} netCDF compared)")
    if a.json:
        a.json.write_text(json.dumps({"commands": times, "process_s": tp, "in_process_s": tq}, indent=1))
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
