"""House order: importing the library changes no process-wide state; leaf modules stay leaves."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, os, sys
import jax, matplotlib
def state():
    return {"x64": bool(jax.config.jax_enable_x64), "backend": repr(matplotlib.rcParams._get("backend")),
            "pyplot": "matplotlib.pyplot" in sys.modules,
            "env": {k: os.environ.get(k) for k in ("XLA_FLAGS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}}
before = state()
import leeway.cfd.solver, leeway.cfd.sweep, leeway.cfd.case, leeway.plots, leeway.models.drift.train, leeway.models.coefficients.train
import leeway.cli, leeway.stage
print(json.dumps({"before": before, "after": state()}))
"""


def test_importing_the_library_changes_no_global_jax_matplotlib_or_env_state():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, cwd=ROOT)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["before"] == res["after"]


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_no_library_module_imports_the_stage_harness_or_the_cli():
    offenders = []
    for f in sorted((ROOT / "leeway").rglob("*.py")):
        rel = f.relative_to(ROOT).as_posix()
        if rel in ("leeway/stage.py", "leeway/cli.py"):
            continue
        bad = {n for n in _imports(f) if n in ("leeway.stage", "leeway.cli") or n.startswith(("leeway.stage.", "leeway.cli."))}
        if bad:
            offenders.append(f"{rel}: {sorted(bad)}")
    assert not offenders


def test_the_error_module_is_a_leaf():
    assert not {n for n in _imports(ROOT / "leeway" / "errors.py") if n.startswith("leeway")}


def test_every_user_error_is_one_family():
    from leeway.data.readers.lake_logs import LogError
    from leeway.errors import USER_ERRORS, LeewayError
    from leeway.io import ArtifactError
    from leeway.params import ParamsError

    assert USER_ERRORS == (LeewayError,)
    for cls in (ArtifactError, LogError, ParamsError):
        assert issubclass(cls, LeewayError) and issubclass(cls, ValueError)


def test_the_solver_refuses_float64_when_jax_runs_in_float32(tmp_path):
    from leeway.cfd.geometry import Shape
    from leeway.cfd.mesh import MeshSpec, generate_mesh, read_mesh
    from leeway.cfd.solver import SolverSettings, run
    from leeway.errors import Float64Error

    spec = MeshSpec(h_wall=0.2, h_near=0.4, h_wake=0.6, h_far=2.0, wake_length=3, upstream=5, downstream=6, lateral=5)
    fv = read_mesh(generate_mesh(Shape("circle"), tmp_path / "c.msh", spec))
    with jax.enable_x64(False), pytest.raises(Float64Error, match="float64"):
        run(fv, 20.0, SolverSettings(float64=True, t_end=0.01))
    assert not jax.config.jax_enable_x64
    with jax.enable_x64(False):
        h = run(fv, 20.0, SolverSettings(float64=False, t_end=0.05, chunk=5, scheme="explicit"))
    assert np.all(np.isfinite(np.asarray(h.cd)))


def test_progress_logs_a_heartbeat_when_there_is_no_terminal(caplog):
    from leeway.progress import Progress

    caplog.set_level("INFO", logger="leeway.progress")
    with Progress(4, "cases", "case", every_s=0.0, tty=False) as p:
        p.update()
        p.set_total(3)
        p.update(2)
    lines = [r.getMessage() for r in caplog.records]
    assert lines[0].startswith("cases: 0/4 case") and "started" in lines[0]
    assert any(m.startswith("cases: 1/4 case (25 %)") and "ETA" in m for m in lines)
    assert lines[-1].startswith("cases: 3/3 case (100 %)") and "done" in lines[-1]
    caplog.clear()
    with Progress(4, "quiet", enabled=False, tty=False) as p:
        p.update()
    assert not caplog.records


# the library's layers, bottom to top; a package may import only packages below it (entry points:
# the CLI and the stage harness, above everything)
LAYERS = {"core": 0, "io": 1, "plots": 2, "data": 3, "cfd": 3, "models": 4, "evaluation": 5, "forecast": 5}


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "leeway" or len(parts) < 2 or parts[1] in ("cli", "stage", "__main__"):
        return None
    return parts[1] if parts[1] in LAYERS else "core"


def test_the_import_graph_is_layered_so_it_has_no_circle():
    """data (sources, catalogue, features, windows) imports no model, no evaluation and no forecast;
    models import no evaluation; nothing imports the CLI: every edge points down a layer."""
    offenders = []
    for f in sorted((ROOT / "leeway").rglob("*.py")):
        mod = ".".join(f.relative_to(ROOT).with_suffix("").parts)
        src = _layer(mod)
        if src is None:
            continue
        for name in _imports(f):
            tgt = _layer(name)
            if tgt is not None and tgt != src and LAYERS[tgt] >= LAYERS[src]:
                offenders.append(f"{f.relative_to(ROOT)} ({src}) imports {name} ({tgt})")
    assert not offenders, "\n".join(offenders)


# the forecast package top-down: a module imports only those before it (docs/api.md, "The modules")
FORECAST_ORDER = ["units", "request", "fixes", "land", "examples", "areas", "trajectory_ensemble", "chart", "output", "result",
                  "laws", "opendrift_run", "physics", "learned", "api", "__init__"]


def test_the_forecast_package_imports_only_downward():
    pkg = ROOT / "leeway" / "forecast"
    assert sorted(FORECAST_ORDER) == sorted(f.stem for f in pkg.glob("*.py")), "a forecast module is not placed"
    offenders = []
    for i, name in enumerate(FORECAST_ORDER):
        for imp in _imports(pkg / f"{name}.py"):
            parts = imp.split(".")
            if parts[:2] == ["leeway", "forecast"] and len(parts) > 2 and parts[2] in FORECAST_ORDER:
                if FORECAST_ORDER.index(parts[2]) >= i:
                    offenders.append(f"leeway/forecast/{name}.py imports {imp}")
    assert not offenders, "\n".join(offenders)


def test_no_two_modules_import_each_other_even_lazily():
    """The module graph (module-level and function-level imports alike) has no circle: e.g.
    data.fields under data.readers under data.forcing, forecast.chart under forecast.output."""
    mods = {".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): f
            for f in (ROOT / "leeway").rglob("*.py")}
    graph = {}
    for m, f in mods.items():
        deps = set()
        for name in _imports(f):
            while name and name not in mods:
                name = name.rpartition(".")[0]
            if name and name != m:
                deps.add(name)
        graph[m] = deps
    state, circles = {}, []

    def visit(m, path):
        state[m] = "open"
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                circles.append(" -> ".join(path[path.index(d):] + [d]))
            elif d not in state:
                visit(d, path + [d])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not circles, "\n".join(circles)


def test_the_suite_compiles_unmarked_tests_with_most_optimisations_off():
    """tests/conftest.py: an unmarked test compiles with JAX's most optimisations off (and tells the
    processes it starts so), unless LEEWAY_TEST_FAST_COMPILE=0 asked for full optimisation."""
    import os

    from conftest import FAST_COMPILE
    assert jax.config.values["jax_disable_most_optimizations"] is FAST_COMPILE
    assert (os.environ.get("JAX_DISABLE_MOST_OPTIMIZATIONS") == "1") is FAST_COMPILE


@pytest.mark.xla_optimized
def test_a_test_marked_xla_optimized_compiles_as_the_pipeline_does():
    assert jax.config.values["jax_disable_most_optimizations"] is False
