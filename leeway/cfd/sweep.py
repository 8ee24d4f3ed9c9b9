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
        reason = f"{type(exc).__name__}: {exc}"
        return {"name": task.name, "ok": False, "reason": reason, "traceback": traceback.format_exc()}
    return {"name": task.name, "ok": True, "dataset": ds}


def run_sweep(tasks: list[Task], cfg: Cfd, scheduler_address: str = "", n_workers: int = 0,
              desc: str = "cfd") -> list[dict]:
    """Run every task on Dask with a progress bar; results in task order."""
    from dask.distributed import Client, LocalCluster, as_completed

    logging.getLogger("distributed").setLevel(logging.WARNING)  # importing it reset the level
    if scheduler_address:
        client, cluster = Client(scheduler_address), None
    else:
        workers = n_workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=min(workers, len(tasks)) or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None, silence_logs=logging.ERROR,
                               env=SINGLE_THREAD_ENV)   # the worker processes' environment, not ours
        client = Client(cluster)
    try:
        futures = {client.submit(run_task, t, cfg, key=f"cfd-{t.name}", pure=False): i
                   for i, t in enumerate(tasks)}
        results: list[dict | None] = [None] * len(tasks)
        with Progress(len(tasks), desc, "case") as bar:
            for fut in as_completed(futures):
                res = fut.result()
                results[futures[fut]] = res
                if not res["ok"]:
                    log.warning("%s failed and is excluded: %s", res["name"], res["reason"])
                bar.update(1)
        return results  # type: ignore[return-value]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
