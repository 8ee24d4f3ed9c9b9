from __future__ import annotations

import os
import shutil
import tempfile
import uuid
from pathlib import Path

import jax
import pytest

# One JAX persistent compilation cache per test run, shared by the xdist workers: many tests build
# their own jitted closures of the same programs (a model's training epoch, the CFD Jacobian of one
# mesh), which XLA would otherwise compile anew in each test and worker. Named by the run's id
# (the controller sets it, the workers read it), so a run never reads another's programs; the
# controller removes it at the end. Set before anything compiles: JAX reads the directory once.
CACHE_PREFIX = "leeway-test-jax-cache-"


def _cache_dir(run_id: str) -> str:
    return os.path.join(tempfile.gettempdir(), CACHE_PREFIX + run_id)


_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID")          # a worker: the controller's run id
TEST_JAX_CACHE = _cache_dir(_RUN) if _RUN else tempfile.mkdtemp(prefix=CACHE_PREFIX)
if os.environ.get("LEEWAY_TEST_JAX_CACHE", "1") != "0":   # 0: off (bench/test_cache.py compares)
    os.makedirs(TEST_JAX_CACHE, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", TEST_JAX_CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)

# Most tests run small programs once: XLA's optimisation passes cost them more than they save
# (compiling was ~57 % of the drift, no-future, CFD and forecast tests' time; without the passes
# the drift models' and the no-future tests took 20-60 % less), so the suite compiles with JAX's
# `jax_disable_most_optimizations` (XLA backend level 0, no expensive LLVM passes). Tests that
# integrate a flow for thousands of steps are marked `xla_optimized` and compile as the pipeline
# does. The programs compute the same thing up to round-off (LLVM may fuse multiply-adds
# differently); every test passes at either effort (bench/test_compile.py runs both). The
# environment variable reaches the stage and CLI processes that tests start; the pipeline itself
# (`dvc repro`) never sets it, and the compilation cache keys hold the effort, so no program
# compiled here is served to a stage. `LEEWAY_TEST_FAST_COMPILE=0` compiles every test fully.
FAST_COMPILE = os.environ.get("LEEWAY_TEST_FAST_COMPILE", "1") != "0"
if FAST_COMPILE:
    os.environ["JAX_DISABLE_MOST_OPTIMIZATIONS"] = "1"

from leeway.data.catalogue import load_catalogue  # noqa: E402 (after the cache set-up)
from leeway.data.lake.instruments import write_raw_logs  # noqa: E402 (after the cache set-up)
from leeway.data.lake.simulate import simulate, truth_dataset  # noqa: E402 (after the cache set-up)
from leeway.params import Params  # noqa: E402 (after the cache set-up)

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


@pytest.fixture(autouse=True)
def _compile_effort(request):
    """Full XLA optimisation for tests marked ``xla_optimized``, most optimisations off for the rest."""
    optimized = request.node.get_closest_marker("xla_optimized") is not None
    jax.config.update("jax_disable_most_optimizations", FAST_COMPILE and not optimized)
    yield


def pytest_configure(config):
    config.addinivalue_line("markers", "xla_optimized: compile with XLA's full optimisation (a long flow "
                                       "integration, whose run time the optimisation repays)")
    if not hasattr(config, "workerinput") and getattr(config.option, "numprocesses", None):
        config.option.testrunuid = config.option.testrunuid or uuid.uuid4().hex   # xdist uses ours


def pytest_unconfigure(config):
    if hasattr(config, "workerinput"):
        return
    shutil.rmtree(TEST_JAX_CACHE, ignore_errors=True)          # the controller's own (a run without workers)
    if getattr(config.option, "testrunuid", None):
        shutil.rmtree(_cache_dir(config.option.testrunuid), ignore_errors=True)
