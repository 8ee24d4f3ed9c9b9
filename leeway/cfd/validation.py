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
# the grid study's extrapolated values (issue 14: within 2 % of the bands)
REQUIRED_EXTRAPOLATED = {(40.0, "cd_mean"): 0.02, (100.0, "cd_mean"): 0.02, (100.0, "strouhal"): 0.02}


def grid_specs(mesh, levels: int, ratio: float) -> list:
    """The grid study's meshes: the sweep's own mesh and ``levels - 1`` refinements of every cell size
    by ``ratio`` (coarsest first)."""
    out = []
    for k in range(levels):
        f = ratio ** k
        out.append(mesh.model_copy(update={"h_wall": mesh.h_wall / f, "h_near": mesh.h_near / f,
                                           "h_wake": mesh.h_wake / f, "h_far": mesh.h_far / f}))
    return out


def grid_study_report(p, runs: dict) -> tuple[list[str], dict, dict]:
    """Markdown lines, metrics and checks of the grid study; ``runs[(re, level)]`` is a case dataset."""
    from leeway.cfd.grid_study import richardson

    v = p.cfd_validate
    lines = [
        "# Grid-convergence study: circular cylinder",
        "",
        f"Mach {p.cfd.mach}, {p.cfd.scheme} time integration"
        + (f" (dt = {p.cfd.dt} t*)" if p.cfd.scheme == "implicit" else "")
        + f"; {v.grid_levels} meshes, every cell size divided by r = {v.grid_ratio:.4g} per level, level 0 "
        "being the sweep's own mesh (the one the labels use). Unsteady cases averaged over "
        f"t/t* = {v.t_avg_start:g}-{v.t_end:g}. Observed order p and Richardson extrapolation from the three "
        "finest meshes; GCI: fine-grid convergence index (Celik et al. 2008).",
        "",
        "| Re | quantity | " + " | ".join(f"level {k}" for k in range(v.grid_levels))
        + " | order p | extrapolated | GCI fine | literature | extrapolated vs band | label mesh error |",
        "|---|---|" + "---|" * v.grid_levels + "---|---|---|---|---|---|",
    ]
    metrics, checks = {}, {}
    for re in v.grid_reynolds:
        sets = [runs[(re, k)] for k in range(v.grid_levels)]
        cells = ", ".join(str(int(ds.n_cells)) for ds in sets)
        for q, (lo, hi, _src) in LITERATURE.get(re, {}).items():
            if re >= p.cfd.steady_below_re or q == "cd_mean":
                vals = [float(ds[q]) for ds in sets]
                rr = richardson(vals, v.grid_ratio)
                err = relative_error(rr.extrapolated, lo, hi)
                label_err = rr.error_of(vals[0])
                order = f"{rr.order:.2f}" + ("" if not rr.monotone else " (p < 1: not yet asymptotic, the "
                                             "extrapolation is unreliable)" if rr.order < 1 else "") \
                    + ("" if rr.monotone else " (not monotone: formal order)")
                lines.append(f"| {re:g} | {q} | " + " | ".join(f"{x:.4f}" for x in vals)
                             + f" | {order} | {rr.extrapolated:.4f} | {100 * rr.gci_fine:.2f} % | {lo:g}-{hi:g} "
                             f"| {100 * err:+.2f} % | {100 * label_err:+.2f} % |")
                key = f"grid_re{re:g}_{q}"
                metrics.update({f"{key}_extrapolated": rr.extrapolated, f"{key}_order": rr.order,
                                f"{key}_error_pct": round(100 * err, 2),
                                f"{key}_label_mesh_error_pct": round(100 * label_err, 2)})
                if (re, q) in REQUIRED_EXTRAPOLATED:
                    checks[f"{key}_extrapolated_within_{100 * REQUIRED_EXTRAPOLATED[(re, q)]:g}pct"] = \
                        abs(err) <= REQUIRED_EXTRAPOLATED[(re, q)]
        lines.append(f"| {re:g} | cells | {cells} |" + " |" * 6)
    lines += ["", "Label mesh error: the sweep mesh's value against the extrapolated one, i.e. the "
              "discretisation error the CFD labels carry.", "",
              "Required (extrapolated within 2 % of the band): " + ", ".join(
                  f"{k}: {'pass' if ok else 'FAIL'}" for k, ok in checks.items())]
    return lines, metrics, checks


def relative_error(value: float, low: float, high: float) -> float:
    """Distance from the published band relative to its nearest edge (0 inside the band)."""
    if value < low:
        return (value - low) / low
    if value > high:
        return (value - high) / high
    return 0.0


def run_validation(p: Params, out: Path, table: Path, metrics_json: Path, figure: Path,
                   grid_table: Path | None = None, grid_figure: Path | None = None, store: Path | None = None,
                   cdcl_figure: Path | None = None) -> None:
    """Solve the validation cases (cfd_validate.reynolds on the validation mesh, label_mesh_reynolds
    on the sweep's mesh), compare them with the published bands and write the dataset, the table,
    the metrics and the figure (stage ``cfd_validate``)."""
    from leeway.cfd.geometry import Shape
    from leeway.cfd.plots import plot_cylinder_validation
    from leeway.cfd.store import CaseStore
    from leeway.cfd.sweep import Task, run_sweep
    from leeway.io import atomic_write_text, provenance, write_dataset
    from leeway.params import params_hash
    from leeway.plots import save_figure

    v = p.cfd_validate
    fine = p.cfd.model_copy(update={
        "mesh": p.cfd.mesh.model_copy(update={"h_wall": v.h_wall, "h_near": v.h_near, "h_wake": v.h_wake}),
        "t_end": v.t_end, "t_avg_start": v.t_avg_start})
    tasks = [Task(f"cylinder_re{re:g}", Shape("circle"), re, None, fine) for re in v.reynolds]
    tasks += [Task(f"cylinder_re{re:g}_label_mesh", Shape("circle"), re, None) for re in v.label_mesh_reynolds]
    grid = [] if grid_table is None else [(re, k) for re in v.grid_reynolds for k in range(v.grid_levels)]
    specs = grid_specs(p.cfd.mesh, v.grid_levels, v.grid_ratio)
    grid_cfg = p.cfd.model_copy(update={"t_end": v.t_end, "t_avg_start": v.t_avg_start})
    n_main = len(tasks)
    tasks += [Task(f"cylinder_re{re:g}_grid{k}", Shape("circle"), re, None,
                   grid_cfg.model_copy(update={"mesh": specs[k]})) for re, k in grid]
    n_grid = len(tasks)
    cdcl = [] if cdcl_figure is None else (
        [("circular cylinder", Shape("circle"))]
        + [(f"elliptical cylinder (aspect {v.cdcl_aspect:g}) at {a:g} deg", Shape("ellipse", 1.0, a, v.cdcl_aspect))
           for a in v.cdcl_angles])
    # the figure's runs are the label sweep's own (mesh, t_end, averaging window): shedding at Re 100
    # is developed by t/t* ~ 40 (C_L amplitude within 1 % of its t/t* = 80-100 value by 50-60)
    tasks += [Task(f"cdcl_{i}", shape, v.cdcl_reynolds, None) for i, (_, shape) in enumerate(cdcl)]
    results = run_sweep(tasks, p.cfd, p.cfd_label.scheduler_address, p.cfd_label.n_workers,
                        desc="cylinder validation", store=CaseStore(store) if store is not None else None)
    grid_runs = {rk: r["dataset"] for rk, r in zip(grid, results[n_main:n_grid]) if r["ok"]}
    cdcl_runs = {title: r["dataset"] for (title, _), r in zip(cdcl, results[n_grid:]) if r["ok"]}
    results = results[:n_main] + [r for r in results[n_main:] if not r["ok"]]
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
        f"Mach {p.cfd.mach}, {p.cfd.scheme} time integration; Re < {p.cfd.steady_below_re:g} solved as steady ("
        + ("pseudo-transient continuation with Newton to a residual drop of "
           f"{p.cfd.steady_tol:g})." if p.cfd.scheme == "implicit" else "explicit local time stepping)."),
        f"Validation mesh: {describe(fine.mesh, fine.t_end, fine.t_avg_start)}.",
        f"Sweep (label) mesh, rows marked *: {describe(p.cfd.mesh, p.cfd.t_end, p.cfd.t_avg_start)}.",
        ("Steady cases report the converged coefficients; `converged`: the residual fell by "
         f"{p.cfd.steady_tol:g} and C_D, C_L changed by less than {p.cfd.steady_force_tol:g} in the last "
         "pseudo-step (a case that does not is reported as failed)." if p.cfd.scheme == "implicit" else
         "Steady cases report the mean over the last 2000 iterations; `converged` below says whether "
         "the block means had settled."),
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
    if grid:
        glines, gmetrics, gchecks = grid_study_report(p, grid_runs)
        metrics.update(gmetrics)
        checks.update(gchecks)
        atomic_write_text(grid_table, "\n".join(glines) + "\n")
        from leeway.cfd.plots import plot_grid_study
        save_figure(plot_grid_study(grid_runs, p.cfd_validate, LITERATURE), grid_figure)
    if cdcl:
        from leeway.cfd.plots import plot_cdcl_histories
        save_figure(plot_cdcl_histories({f"{t}, Re {v.cdcl_reynolds:g}": ds for t, ds in cdcl_runs.items()}),
                    cdcl_figure)
    metrics["checks"] = checks
    atomic_write_text(table, "\n".join(lines) + "\n")
    atomic_write_text(metrics_json, json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    every = [(re, "validation", ds) for re, ds in runs.items()] + [(re, "sweep", ds) for re, ds in label_runs.items()]
    every_grid = [(re, f"grid level {k}", ds) for (re, k), ds in grid_runs.items()]
    save_figure(plot_cylinder_validation({f"{re:g} ({mesh} mesh)": ds for re, mesh, ds in every}), figure)
    every = every + every_grid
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

