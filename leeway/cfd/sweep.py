"""The Cd/Cl sweep over many geometries as independent Dask tasks (paper §II-B.1).

By default a ``LocalCluster`` with one single-threaded worker process per core (one XLA
process per core beat one process using both, on the 2-core machines this was built on);
``scheduler_address`` sends the same tasks to an existing cluster instead.
"""

from __future__ import annotations

import logging
import os
import traceback
from dataclasses import dataclass

import numpy as np

from leeway.cfd.geometry import Shape
from leeway.params import Cfd
from leeway.progress import Progress

log = logging.getLogger("leeway.cfd")

SINGLE_THREAD_ENV = {
    "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
}


@dataclass(frozen=True)
class Task:
    name: str
    shape: Shape
    reynolds: float
    mesh_path: str | None
    cfg: Cfd | None = None  # overrides the sweep's settings for this task


def run_task(task: Task, cfg: Cfd) -> dict:
    """Solve one case; never raises: failures come back with their reason."""
    import jax

    from leeway.cfd.case import solve_case

    c = task.cfg or cfg
    try:
        with jax.enable_x64(c.float64):   # scoped to this task: the worker's JAX state is left as it was
            ds = solve_case(task.shape, task.reynolds, c, task.mesh_path)
    except Exception as exc:  # a failed geometry is reported, not fatal to the sweep
        from leeway.errors import DivergenceError, MeshError

        reason = f"{type(exc).__name__}: {exc}"
        return {"name": task.name, "ok": False, "reason": reason, "traceback": traceback.format_exc(),
                "deterministic": isinstance(exc, (DivergenceError, MeshError))}
    return {"name": task.name, "ok": True, "dataset": ds}


def task_cost(task: Task, cfg: Cfd) -> float:
    """A relative cost estimate (time steps x cells ~ h_wall^-2) to start the longest cases first:
    with a few long unsteady cases among short steady ones, the sweep's wall time is then close
    to the longest case or the total over the workers, whichever is larger."""
    c = task.cfg or cfg
    steps = 15.0 if task.reynolds < c.steady_below_re else c.t_end / c.dt
    return steps / c.mesh.h_wall ** 2


def task_key(task: Task, cfg: Cfd) -> str:
    from leeway.cfd.store import case_key

    c = (task.cfg or cfg).model_dump()
    if task.reynolds < c["steady_below_re"]:   # a steady solve does not read the unsteady run's settings
        for k in ("t_end", "t_avg_start", "dt", "newton_tol", "newton_max"):
            c.pop(k)
    return case_key(task.shape.as_dict(), task.reynolds, c, task.mesh_path)


def run_sweep(tasks: list[Task], cfg: Cfd, scheduler_address: str = "", n_workers: int = 0,
              desc: str = "cfd", store=None) -> list[dict]:
    """Run every task on Dask with a progress bar; results in task order.

    With ``store`` (a :class:`leeway.cfd.store.CaseStore`), cases already in it are read, not
    solved (their result has ``"stored": True``), and every newly solved case is stored as soon
    as it finishes."""
    results: list[dict | None] = [None] * len(tasks)
    keys = [task_key(t, cfg) for t in tasks]
    first: dict[str, int] = {}      # identical cases (same key) are solved once
    duplicates: dict[int, list[int]] = {}
    todo = []
    for i, (t, k) in enumerate(zip(tasks, keys)):
        if k in first:
            duplicates.setdefault(first[k], []).append(i)
            continue
        first[k] = i
        ds = store.get(k) if store is not None else None
        failed = store.failure(k) if store is not None and ds is None else None
        if ds is not None:
            results[i] = {"name": t.name, "ok": True, "dataset": ds, "stored": True}
        elif failed is not None:
            results[i] = {"name": t.name, "ok": False, "reason": failed + " (from the case store)", "stored": True}
        else:
            todo.append(i)
    if store is not None:
        log.info("%s: %d of %d cases from the case store %s, %d to solve", desc, len(first) - len(todo),
                 len(first), store.root, len(todo))

    def done():
        for i, same in duplicates.items():
            for j in same:
                results[j] = {**results[i], "name": tasks[j].name}
        return results

    if not todo:
        return done()  # type: ignore[return-value]
    from dask.distributed import Client, LocalCluster, as_completed

    logging.getLogger("distributed").setLevel(logging.WARNING)  # importing it reset the level
    if scheduler_address:
        client, cluster = Client(scheduler_address), None
    else:
        workers = n_workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=min(workers, len(todo)) or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None, silence_logs=logging.ERROR,
                               env=SINGLE_THREAD_ENV)   # the worker processes' environment, not ours
        client = Client(cluster)
    try:
        todo.sort(key=lambda i: -task_cost(tasks[i], cfg))   # longest first (results stay in task order)
        futures = {client.submit(run_task, tasks[i], cfg, key=f"cfd-{tasks[i].name}", pure=False,
                                 priority=len(todo) - rank): i for rank, i in enumerate(todo)}
        with Progress(len(todo), desc, "case") as bar:
            for fut in as_completed(futures):
                res = fut.result()
                i = futures[fut]
                res["stored"] = False
                results[i] = res
                if not res["ok"]:
                    log.warning("%s failed and is excluded: %s", res["name"], res["reason"])
                    if store is not None and res["deterministic"]:   # not a killed worker or full disk
                        store.put_failure(keys[i], res["reason"])
                elif store is not None:
                    store.put(keys[i], res["dataset"])
                bar.update(1)
        return done()  # type: ignore[return-value]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


SCALARS = ("cd_mean", "cd_std", "cl_mean", "cl_std", "cl_amplitude", "strouhal", "converged",
           "run_time_s", "n_cells", "steps", "jacobians")


def histories(datasets) -> dict:
    """Every case's C_D/C_L history, padded with NaN to the longest (steady: per pseudo-step)."""
    n = max(ds.sizes["time"] for ds in datasets)

    def pad(name):
        out = np.full((len(datasets), n), np.nan)
        for i, ds in enumerate(datasets):
            v = ds.time.values if name == "time" else ds[name].values
            out[i, : v.size] = v
        return out

    doc = {"time": ("1", "time t/t* (unsteady) or pseudo-step (steady) of the history sample"),
           "cd": ("1", "instantaneous drag coefficient history"),
           "cl": ("1", "instantaneous lift coefficient history")}
    return {f"{k}_history" if k != "time" else "history_time":
            (("geometry", "sample"), pad(k), {"units": u, "long_name": d, "allow_nan": 1})
            for k, (u, d) in doc.items()}


def labels_dataset(geo, tasks: list[Task], results: list[dict], cfg: Cfd):
    """(labels, indices of the solved cases, "name: reason" of the failed) from a sweep's ``results``
    over the geometries ``geo`` (failed cases excluded; every case failing is an error)."""
    ok = [i for i, r in enumerate(results) if r["ok"]]
    failed = [f"{results[i]['name']}: {results[i]['reason']}" for i in range(len(results)) if i not in ok]
    if not ok:
        raise RuntimeError("every CFD case failed: " + "; ".join(failed))
    sel = geo.isel(geometry=ok)
    data = {k: np.array([float(results[i]["dataset"][k]) for i in ok]) for k in SCALARS}
    ds = sel[["family", "size", "angle_deg", "aspect"]].copy()
    ds["reynolds"] = ("geometry", np.array([tasks[i].reynolds for i in ok]),
                      {"units": "1", "long_name": "Reynolds number u_inf c / nu"})
    for k in SCALARS:
        src = results[ok[0]]["dataset"][k]
        ds[k] = ("geometry", data[k].astype(src.dtype), dict(src.attrs))
    ds = ds.assign(histories([results[i]["dataset"] for i in ok]))
    ds.attrs = {"failed": "; ".join(failed) or "none", "mach": cfg.mach,
                "averaging_window": f"t/t* = {cfg.t_avg_start:g} to {cfg.t_end:g}"}
    return ds, ok, failed
