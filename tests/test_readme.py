"""The README's quick-start commands run as written (those that need neither pipeline outputs nor
minutes); the others are run by CI (`make repro`, `dvc repro`) or need the trained weights."""

import re
import shlex
import shutil
import subprocess

import pytest
from conftest import REPO


def quick_start(after_repro: bool = True) -> list[str]:
    """The block's commands (comments cut); ``after_repro=False`` leaves out those whose comment says
    they need the pipeline's outputs ("after dvc repro")."""
    text = (REPO / "README.md").read_text()
    block = re.search(r"## Quick start\n\n```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no Quick start code block"
    return [ln.split("  #")[0].strip() for ln in block.group(1).splitlines()
            if ln.strip() and (after_repro or "after dvc repro" not in ln)]


CHEAP = [ln for ln in quick_start(after_repro=False) if ln.startswith("leeway ")]


def test_the_quick_start_block_holds_the_commands_a_newcomer_needs():
    lines = quick_start()
    assert {c.split()[1] for c in CHEAP} >= {"params", "cfd", "forecast", "times"}
    assert any(ln.startswith("make env") for ln in lines) and any(ln.startswith("dvc repro") for ln in lines)
    assert any(ln.startswith("compliance-checker ") for ln in lines)


def _outputs(cmd: str) -> list[str]:
    """What a command writes (``--out`` or ``--out-dir``; a forecast's default folder is ``forecast``)."""
    argv = shlex.split(cmd)
    for opt in ("--out", "--out-dir"):
        if opt in argv:
            return [argv[argv.index(opt) + 1]]
    return ["forecast"] if argv[1] == "forecast" else []


def lay_out_repository(root):
    """What the cheap commands read, laid out in ``root`` as in the repository (bench/readme_commands.py too)."""
    root.mkdir(parents=True, exist_ok=True)
    shutil.copy(REPO / "params.yaml", root / "params.yaml")
    shutil.copytree(REPO / "profiles", root / "profiles")
    shutil.copytree(REPO / "data" / "examples", root / "data" / "examples")
    shutil.copy(REPO / "data" / "objects.yaml", root / "data" / "objects.yaml")
    return root


@pytest.mark.parametrize("cmd", [pytest.param(c, marks=[pytest.mark.xla_optimized] if c.split()[1] == "cfd" else [])
                                 for c in CHEAP], ids=[" ".join(c.split()[1:3]) + f" #{i}" for i, c in enumerate(CHEAP)])
def test_a_cheap_quick_start_command_runs_as_written(cmd, tmp_path, monkeypatch, capsys):
    """Each command of the block that needs neither pipeline outputs nor minutes, in a folder laid out as
    the repository (one test each, so that the workers share them); the README's CF check runs on the
    forecast it names.  The command's words go to the console script's own entry point
    (``leeway.cli.main``) in this process, so that the commands share one start-up (imports, the land
    mask, compiled programs); the console script as a program is run by tests/test_bad_input_corpus.py."""
    from leeway.cli import main

    lay_out_repository(tmp_path)
    monkeypatch.chdir(tmp_path)
    argv = shlex.split(cmd)
    rc = main(argv[1:])
    assert rc == 0, f"README command failed: {cmd}\n{capsys.readouterr().err[-2000:]}"
    if argv[1:3] == ["cfd", "run"]:      # the case file: force histories and their scalars
        import numpy as np
        import xarray as xr

        with xr.open_dataset(tmp_path / argv[argv.index("--out") + 1]) as ds:
            for name in ("cd_mean", "cl_mean", "cl_amplitude", "strouhal", "cd", "cl"):
                assert name in ds and np.isfinite(ds[name].values).all(), name
            assert ds.cd.dims == ("time",) and ds.time.values[-1] >= float(argv[argv.index("--t-end") + 1])
            assert ds.attrs["shape_family"] == argv[argv.index("--shape") + 1]
            assert ds.attrs["reynolds"] == float(argv[argv.index("--re") + 1])
    outs = _outputs(cmd)
    for out in outs:
        assert (tmp_path / out).exists(), f"{cmd}: wrote no {out}"
        if (tmp_path / out).is_dir():
            assert (tmp_path / out / "forecast.geojson").is_file() and (tmp_path / out / "forecast.png").is_file()
    # the CF check of the README's example forecast, as written there
    checks = [ln for ln in quick_start() if ln.startswith("compliance-checker ")
              and any(shlex.split(ln)[-1].startswith(f"{o}/") for o in outs)]
    for check in checks:
        exe = str(REPO / ".venv" / "bin" / "compliance-checker") if (REPO / ".venv" / "bin").is_dir() else "compliance-checker"
        proc = subprocess.run([exe, *shlex.split(check)[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0 and "All tests passed!" in proc.stdout, f"{check}\n{proc.stdout[-3000:]}"


def test_the_readme_cf_check_names_a_forecast_the_block_writes():
    checks = [shlex.split(ln)[-1] for ln in quick_start() if ln.startswith("compliance-checker ")]
    written = {o for c in CHEAP for o in _outputs(c)}
    assert checks and all(c.split("/")[0] in written for c in checks), (checks, written)
