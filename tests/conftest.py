from __future__ import annotations

from pathlib import Path

import pytest

from leeway.data.catalogue import load_catalogue
from leeway.data.lake.instruments import write_raw_logs
from leeway.data.lake.simulate import simulate, truth_dataset
from leeway.params import Params

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def objects():
    return load_catalogue(REPO / "data" / "objects.yaml")


@pytest.fixture(scope="session")
def short_params() -> Params:
    """Default params with a short experiment, to keep the suite fast."""
    base = Params().model_dump()
    base["experiment"]["duration_s"] = 420.0
    base["experiment"]["probe_interval_s"] = 60.0
    base["experiment"]["current_period_s"] = 900.0
    return Params.model_validate(base)


@pytest.fixture(scope="session")
def lake(tmp_path_factory, short_params, objects):
    """A simulated short experiment written as raw logs; returns (raw_dir, truth dataset)."""
    raw = tmp_path_factory.mktemp("raw")
    p = short_params
    run = simulate(p.experiment, p.instruments, objects, p.seed)
    write_raw_logs(run, objects, p.site, p.experiment, p.instruments, p.seed, raw)
    return raw, truth_dataset(run, objects)


def copy_logs(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


@pytest.fixture
def raw_copy(lake, tmp_path) -> Path:
    """A private, mutable copy of the simulated raw logs."""
    return copy_logs(lake[0], tmp_path / "raw")

