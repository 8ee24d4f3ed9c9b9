"""Stage calibrate: leeway ensembles at every test window of the forecast protocol -> the coverage
of their 50 % and 90 % search areas per lead (reports/calibration.md, .csv, figure) and the fitted
leeway laws with their spread (data/calibration/leeway_fit.nc, read by `leeway forecast --model
leeway-fit`). See :mod:`leeway.evaluation.calibration`."""

import logging

import numpy as np

from leeway.data.catalogue import load_catalogue
from leeway.evaluation.calibration import calibrate, calibration_dataset, markdown
from leeway.io import atomic_write_text, provenance, read_dataset, write_dataset
from leeway.leeway_table import category
from leeway.params import ParamsError, load_params, params_hash
from leeway.plots import plot_calibration, save_figure
from leeway.progress import track
from leeway.stage import run_stage, stage_paths

log = logging.getLogger("leeway.calibrate")
VARS = ["y_out", "origin", "role", "window_object", "forcing_integral"]


def main() -> None:
    a = stage_paths(windows="data/lake/windows", out="data/calibration/leeway_fit.nc", table="reports/calibration.md",
                    csv="reports/calibration.csv", figure="reports/figures/calibration.png")
    p = load_params()
    lake = p.dataset("lake")
    protocol = "forecast" if "forecast" in lake.folds.protocols else lake.folds.protocols[0]
    kinds = {o.id: o.kind for o in load_catalogue(lake.catalogue, "datasets.lake.catalogue")}
    cats = {}
    for kind in sorted(set(kinds.values())):
        try:
            cats[kind] = category(getattr(p.opendrift, kind))
        except Exception as exc:
            raise ParamsError(f"params.yaml: opendrift.{kind}: {exc}") from None
    results, leads, folds = {}, {}, None
    for th in track(lake.windows.t_h, "calibrate", unit="t_h"):
        ds = read_dataset(a.windows / f"{protocol}_th{th}.nc", variables=VARS, dims=["window", "fold", "mode"])
        folds = [str(o) for o in ds.object.values]
        order = sorted(set(kinds.values()))
        groups = np.array([order.index(kinds[i]) for i in folds])
        results[th] = calibrate(ds, groups, [cats[k] for k in order], p.calibration.members, p.seed + th)
        leads[th] = ds.lead.values.astype(float)
        fit90 = results[th]["hits"][0, 0, 1] / np.maximum(results[th]["count"][0, 0, 1], 1)
        log.info("t_h=%d s: fitted ensemble, hindcast, 90 %% area coverage per lead %s", th, np.round(fit90, 2).tolist())
    out = calibration_dataset(results, leads, folds)
    out.attrs.update({"protocol": protocol, "members": p.calibration.members})
    phash = params_hash({"seed": p.seed, "windows": lake.windows.model_dump(), "folds": lake.folds.model_dump(),
                         "opendrift": p.opendrift.model_dump(),
                         "calibration": p.calibration.model_dump()})
    write_dataset(out, a.out, provenance("calibrate", phash))
    atomic_write_text(a.table, markdown(out, p.calibration.members))
    df = out[["coverage", "area_m2", "count"]].to_dataframe().reset_index()
    df["lead_s"] = [float(out.lead_s.sel(t_h=t).isel(lead_index=i)) for t, i in zip(df.t_h, df.lead_index)]
    atomic_write_text(a.csv, df.drop(columns="lead_index").to_csv(index=False, float_format="%.4g"))
    save_figure(plot_calibration(out), a.figure)


if __name__ == "__main__":
    run_stage("calibrate", main)
