"""Stage features: observations + object coefficients -> features.nc (Table I, paper §II-C)."""

from pathlib import Path

from leeway.data.catalogue import load_catalogue
from leeway.data.features import build_features
from leeway.io import provenance, read_dataset, write_dataset
from leeway.params import load_params, params_hash
from leeway.plots import plot_model_inputs, save_figure
from leeway.stage import run_stage, stage_paths

OBS = Path("data/interim/observations.nc")
COEF = Path("data/coefficients/object_coefficients.nc")
OUT = Path("data/features/features.nc")
FIG = Path("reports/figures/model_inputs.png")


def main() -> None:
    a = stage_paths(observations=OBS, coefficients=COEF, out=OUT, figure=FIG)
    p = load_params()
    obs = read_dataset(a.observations, variables=["wind_east_mps", "wind_north_mps", "current_east_mps",
                                       "current_north_mps", "drift_east_m", "drift_north_m"],
                       dims=["time", "object"])
    coef = read_dataset(a.coefficients, variables=["cd_air", "cl_air", "cd_water", "cl_water"], dims=["object"])
    objects = load_catalogue()
    ds = build_features(obs, coef, objects, p.features.velocity_window_s, p.features.velocity_polyorder)
    write_dataset(ds, a.out, provenance("features", params_hash(p.features)))
    save_figure(plot_model_inputs(ds, {o.id: o.name for o in objects}), a.figure)


if __name__ == "__main__":
    run_stage("features", main)
