"""Published values for the flow past a circular cylinder (validation of the solver)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import xarray as xr

from leeway.errors import DivergenceError
from leeway.params import Params

log = logging.getLogger("leeway.cfd_validate")

# (Re) -> {quantity: (low, high, source)}
LITERATURE = {
    20.0: {"cd_mean": (2.05, 2.09, "Dennis & Chang (1970) 2.05; Tritton (1959) 2.09")},
    40.0: {"cd_mean": (1.52, 1.57, "Dennis & Chang (1970) 1.52; Tritton (1959) 1.57")},
    100.0: {"cd_mean": (1.32, 1.35, "Park et al. (1998) 1.33; Liu et al. (1998) 1.35"),
            "strouhal": (0.164, 0.165, "Williamson (1996) 0.164; Park et al. (1998) 0.165"),
            "cl_amplitude": (0.33, 0.34, "Park et al. (1998) 0.33; Liu et al. (1998) 0.34")},
    150.0: {"cd_mean": (1.32, 1.34, "Inoue & Hatakeyama (2002) 1.32; Cagnone et al. (2013) 1.34"),
            "strouhal": (0.18, 0.185, "Williamson (1996) 0.183; Inoue & Hatakeyama (2002) 0.183")},
}

# the bands the default profile must meet (issue: Cd within 5 % at Re 40 and 100, St at Re 100)
REQUIRED = {(40.0, "cd_mean"): 0.05, (100.0, "cd_mean"): 0.05, (100.0, "strouhal"): 0.05}


def relative_error(value: float, low: float, high: float) -> float:
    """Distance from the published band relative to its nearest edge (0 inside the band)."""
    if value < low:
        return (value - low) / low
    if value > high:
        return (value - high) / high
    return 0.0


def run_validation(p: Params, out: Path, table: Path, metrics_json: Path, figure: Path) -> None:
    """Solve the validation cases (cfd_validate.reynolds on the validation mesh, label_mesh_reynolds
    on the sweep's mesh), compare them with the published bands and write the dataset, the table,
    the metrics and the figure (stage ``cfd_validate``)."""
    from leeway.cfd.geometry import Shape
    from leeway.cfd.sweep import Task, run_sweep
    from leeway.io import atomic_write_text, provenance, write_dataset
    from leeway.params import params_hash
    from leeway.plots import plot_cylinder_validation, save_figure

    v = p.cfd_validate
    fine = p.cfd.model_copy(update={
        "mesh": p.cfd.mesh.model_copy(update={"h_wall": v.h_wall, "h_near": v.h_near, "h_wake": v.h_wake}),
        "t_end": v.t_end, "t_avg_start": v.t_avg_start})
    tasks = [Task(f"cylinder_re{re:g}", Shape("circle"), re, None, fine) for re in v.reynolds]
    tasks += [Task(f"cylinder_re{re:g}_label_mesh", Shape("circle"), re, None) for re in v.label_mesh_reynolds]
    results = run_sweep(tasks, p.cfd, p.cfd_label.scheduler_address, p.cfd_label.n_workers,
                        desc="cylinder validation")
    failed = [r for r in results if not r["ok"]]
    if failed:
        raise DivergenceError("; ".join(f"{r['name']}: {r['reason']}" for r in failed))
    n_fine = len(v.reynolds)
    runs = {re: r["dataset"] for re, r in zip(v.reynolds, results[:n_fine])}
    label_runs = {re: r["dataset"] for re, r in zip(v.label_mesh_reynolds, results[n_fine:])}

    def describe(m, t_end, t_avg):
        return (f"h_wall = {m.h_wall} D, h_near = {m.h_near} D, wake box {m.wake_length} D x "
                f"{m.wake_width} D at {m.h_wake} D, far field {m.h_far} D; domain {m.upstream} D "
                f"upstream, {m.downstream} D downstream, {m.lateral} D to each side; unsteady cases "
                f"averaged over t/t* = {t_avg:g}-{t_end:g}")

    lines = [
        "# CFD validation: flow past a circular cylinder",
        "",
        f"Mach {p.cfd.mach}; Re < {p.cfd.steady_below_re:g} solved as steady (local time stepping).",
        f"Validation mesh: {describe(fine.mesh, fine.t_end, fine.t_avg_start)}.",
        f"Sweep (label) mesh, rows marked *: {describe(p.cfd.mesh, p.cfd.t_end, p.cfd.t_avg_start)}.",
        "Steady cases report the mean over the last 2000 iterations; `converged` below says whether "
        "the block means had settled.",
        "",
        "| Re | quantity | ours | literature | source | error vs band | cells | run time | converged |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    metrics, checks = {}, {}
    for tag, group in (("", runs), ("*", label_runs)):
        for re, ds in group.items():
            for q, (lo, hi, src) in LITERATURE.get(re, {}).items():
                ours = float(ds[q])
                err = relative_error(ours, lo, hi)
                lines.append(f"| {re:g}{tag} | {q} | {ours:.4f} | {lo:g}-{hi:g} | {src} | {100 * err:+.1f} % "
                             f"| {int(ds.n_cells)} | {float(ds.run_time_s):.0f} s | {'yes' if int(ds.converged) else 'no'} |")
                key = f"re{re:g}{'_label_mesh' if tag else ''}_{q}"
                metrics[key] = ours
                metrics[f"{key}_error_pct"] = round(100 * err, 2)
                if (re, q) in REQUIRED:
                    checks[f"re{re:g}{'_label_mesh' if tag else ''}_{q}_within_{100 * REQUIRED[(re, q)]:g}pct"] = \
                        abs(err) <= REQUIRED[(re, q)]
    lines += ["", "Required bands (default profile): " + ", ".join(
        f"{k}: {'pass' if v else 'FAIL'}" for k, v in checks.items())]
    metrics["checks"] = checks
    atomic_write_text(table, "\n".join(lines) + "\n")
    atomic_write_text(metrics_json, json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    every = [(re, "validation", ds) for re, ds in runs.items()] + [(re, "sweep", ds) for re, ds in label_runs.items()]
    save_figure(plot_cylinder_validation({f"{re:g} ({mesh} mesh)": ds for re, mesh, ds in every}), figure)
    combined = xr.concat([ds[["cd_mean", "cl_mean", "cl_amplitude", "strouhal", "n_cells", "run_time_s", "converged"]]
                          for _, _, ds in every], dim="case")
    combined = combined.assign_coords(
        reynolds=("case", [re for re, _, _ in every], {"units": "1", "long_name": "Reynolds number"}),
        mesh=("case", [m for _, m, _ in every], {"units": "1", "long_name": "mesh the case ran on"}))
    combined.attrs = {}
    used = {"cfd": p.cfd.model_dump(), "cfd_validate": v.model_dump()}
    write_dataset(combined, out, provenance("cfd_validate", params_hash(used)))
    for k, v in checks.items():
        (log.info if v else log.warning)("%s: %s", k, "pass" if v else "FAIL")

