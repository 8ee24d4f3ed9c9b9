"""Stage cfd_validate: the circular cylinder at several Re against published values."""

import json
import logging
from pathlib import Path

import xarray as xr

from leeway.cfd.geometry import Shape
from leeway.cfd.sweep import Task, run_sweep
from leeway.cfd.validation import LITERATURE, REQUIRED, relative_error
from leeway.io import atomic_write_text, provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import plot_cylinder_validation, save_figure
from leeway.stage import run_stage

OUT = Path("data/cfd/validation.nc")
TABLE = Path("reports/cfd_validation.md")
METRICS = Path("reports/cfd_validation.json")
FIGURE = Path("reports/figures/cfd_validation.png")
log = logging.getLogger("leeway.cfd_validate")


def main() -> None:
    p = load_params()
    tasks = [Task(f"cylinder_re{re:g}", Shape("circle"), re, None) for re in p.cfd_validate.reynolds]
    results = run_sweep(tasks, p.cfd, p.cfd_label.scheduler_address, p.cfd_label.n_workers,
                        desc="cylinder validation")
    failed = [r for r in results if not r["ok"]]
    if failed:
        from leeway.cfd.solver import DivergenceError
        raise DivergenceError("; ".join(f"{r['name']}: {r['reason']}" for r in failed))
    runs = {re: r["dataset"] for re, r in zip(p.cfd_validate.reynolds, results)}
    m = p.cfd.mesh
    lines = [
        "# CFD validation: flow past a circular cylinder",
        "",
        f"Mesh: h_wall = {m.h_wall} D, h_near = {m.h_near} D, wake box {m.wake_length} D x "
        f"{m.wake_width} D at {m.h_wake} D, far field {m.h_far} D; domain {m.upstream} D upstream, "
        f"{m.downstream} D downstream, {m.lateral} D to each side. Mach {p.cfd.mach}. "
        f"Unsteady cases averaged over t/t* = {p.cfd.t_avg_start:g}-{p.cfd.t_end:g}; "
        f"Re < {p.cfd.steady_below_re:g} solved as steady (local time stepping).",
        "",
        "| Re | quantity | ours | literature | source | error vs band |",
        "|---|---|---|---|---|---|",
    ]
    metrics, checks = {}, {}
    for re, ds in runs.items():
        extra = f" ({int(ds.n_cells)} cells, {float(ds.run_time_s):.0f} s)"
        for q, (lo, hi, src) in LITERATURE.get(re, {}).items():
            ours = float(ds[q])
            err = relative_error(ours, lo, hi)
            lines.append(f"| {re:g} | {q} | {ours:.4f} | {lo:g}-{hi:g} | {src} | {100 * err:+.1f} %{extra} |")
            metrics[f"re{re:g}_{q}"] = ours
            metrics[f"re{re:g}_{q}_error_pct"] = round(100 * err, 2)
            if (re, q) in REQUIRED:
                checks[f"re{re:g}_{q}_within_{100 * REQUIRED[(re, q)]:g}pct"] = abs(err) <= REQUIRED[(re, q)]
            extra = ""
    lines += ["", "Required bands (default profile): " + ", ".join(
        f"{k}: {'pass' if v else 'FAIL'}" for k, v in checks.items())]
    metrics["checks"] = checks
    atomic_write_text(TABLE, "\n".join(lines) + "\n")
    atomic_write_text(METRICS, json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    save_figure(plot_cylinder_validation(runs), FIGURE)
    combined = xr.concat([ds[["cd_mean", "cl_mean", "cl_amplitude", "strouhal", "n_cells", "run_time_s"]]
                          for ds in runs.values()], dim="reynolds")
    combined = combined.assign_coords(reynolds=("reynolds", list(runs), {"units": "1", "long_name": "Reynolds number"}))
    combined.attrs = {}
    used = {"cfd": p.cfd.model_dump(), "cfd_validate": p.cfd_validate.model_dump()}
    write_dataset(combined, OUT, provenance("cfd_validate", params_hash(used)))
    for k, v in checks.items():
        (log.info if v else log.warning)("%s: %s", k, "pass" if v else "FAIL")


if __name__ == "__main__":
    run_stage("cfd_validate", main)
