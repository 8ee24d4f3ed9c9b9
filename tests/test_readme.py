"""The README's quick-start commands run as written (those that need neither pipeline outputs nor
minutes); the others are run by CI (`make repro`, `dvc repro`) or need the trained weights."""

import os
import re
import shlex
import shutil
import subprocess
import sys

from conftest import REPO


def quick_start(after_repro: bool = True) -> list[str]:
    """The block's commands (comments cut); ``after_repro=False`` leaves out those whose comment says
    they need the pipeline's outputs ("after dvc repro")."""
    text = (REPO / "README.md").read_text()
    block = re.search(r"## Quick start\n\n```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no Quick start code block"
    return [ln.split("  #")[0].strip() for ln in block.group(1).splitlines()
            if ln.strip() and (after_repro or "after dvc repro" not in ln)]


def test_the_cheap_quick_start_commands_run_as_written(tmp_path):
    lines = quick_start()
    cheap = [ln for ln in quick_start(after_repro=False) if ln.startswith("leeway ")]
    assert {c.split()[1] for c in cheap} >= {"params", "cfd", "forecast", "times"}
    assert any(ln.startswith("make env") for ln in lines) and any(ln.startswith("dvc repro") for ln in lines)
    shutil.copy(REPO / "params.yaml", tmp_path / "params.yaml")
    shutil.copytree(REPO / "profiles", tmp_path / "profiles")
    shutil.copytree(REPO / "data" / "examples", tmp_path / "data" / "examples")
    shutil.copy(REPO / "data" / "objects.yaml", tmp_path / "data" / "objects.yaml")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    for cmd in cheap:
        argv = [sys.executable, "-m", "leeway.cli", *shlex.split(cmd)[1:]]
        proc = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
        assert proc.returncode == 0, f"README command failed: {cmd}\n{proc.stderr[-2000:]}"
    assert (tmp_path / "ellipse.nc").is_file()
    assert (tmp_path / "forecast" / "forecast.geojson").is_file() and (tmp_path / "forecast_piw" / "forecast.png").is_file()
    # the CF check of the README's example forecast, as written there
    checks = [ln for ln in lines if ln.startswith("compliance-checker ")]
    assert checks
    for cmd in checks:
        exe = str(REPO / ".venv" / "bin" / "compliance-checker") if (REPO / ".venv" / "bin").is_dir() else "compliance-checker"
        proc = subprocess.run([exe, *shlex.split(cmd)[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0 and "All tests passed!" in proc.stdout, f"{cmd}\n{proc.stdout[-3000:]}"
