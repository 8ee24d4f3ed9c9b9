"""One typed, validated declaration of every knob in ``params.yaml``.

Every field carries its type, default, range, units and a one-line help text
(``leeway params show`` prints them).  :func:`load_params` validates the whole file
before any stage does work and raises :class:`ParamsError` naming the key, the value
and what was expected.
"""

from __future__ import annotations

import hashlib
import json
from datetime import datetime
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from leeway.errors import ParamsError
from leeway.registry import MODELS, VARIANTS

DEFAULT_PATH = Path("params.yaml")
CNN_COEFFICIENTS = "data/coefficients"   # the coefficients stage's output: the CNN weights and the lake objects' C_D/C_L


def knob(default: Any, help: str, units: str = "-", **constraints: Any) -> Any:
    """A params field: default, one-line help, units, and pydantic constraints (ge, gt, ...)."""
    return Field(default, description=help, json_schema_extra={"units": units}, **constraints)


# a (low, high) pair: YAML writes it as a list, so this one type is not strict about list vs tuple
Pair = Annotated[tuple[Annotated[float, Field(strict=True)], Annotated[float, Field(strict=True)]], Field(strict=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Instruments(_Section):
    """How the instruments encode what they measure (shared by the simulator and ingest)."""

    anemometer_height_m: float = knob(
        2.0066, "height of the wind monitor above the waterline (z_ref of Eq. 1)", "m", gt=0)
    wind_speed_full_scale_mps: float = knob(
        100.0, "wind speed at full-scale voltage (Young 05103V: 0-5 V = 0-100 m/s)", "m/s", gt=0)
    wind_direction_full_scale_deg: float = knob(
        360.0, "wind direction at full-scale voltage (Young 05103V: 0-5 V = 0-360 deg)", "deg",
        gt=0, le=360)
    voltage_full_scale_v: float = knob(5.0, "full-scale output voltage of both channels", "V", gt=0)


class Site(_Section):
    """Where the experiment happened: the origin of the local east/north/up frame."""

    origin_lat_deg: float = knob(33.1130767, "latitude of the dock (ENU origin)", "deg", ge=-90, le=90)
    origin_lon_deg: float = knob(-96.9735092, "longitude of the dock (ENU origin)", "deg",
                                 ge=-180, le=180)
    lake_height_m: float = knob(159.0, "ellipsoidal height of the lake surface", "m", ge=-500, le=9000)


class Experiment(_Section):
    """The simulated Lewisville Lake experiment (stands in for the paper's private lake data)."""

    duration_s: float = knob(1500.0, "length of the experiment", "s", gt=60, le=86400)
    dt_s: float = knob(0.05, "integration time step of the object dynamics", "s", gt=0, le=0.5)
    start_utc: str = knob("2024-06-15T16:00:00Z", "UTC start time of the logs (ISO 8601, ends in Z)",
                          pattern=r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$")
    magnetic_declination_deg: float = knob(
        2.6, "true magnetic declination at the site, east positive (what the compass misreads)",
        "deg", ge=-30, le=30)
    wind_speed_min_mps: float = knob(0.8941, "lowest wind speed at the anemometer (paper: 2 mph)",
                                     "m/s", ge=0)
    wind_speed_max_mps: float = knob(2.2352, "highest wind speed at the anemometer (paper: 5 mph)",
                                     "m/s", gt=0, le=30)
    wind_from_deg: float = knob(160.0, "mean direction the wind blows from (true)", "deg", ge=0, lt=360)
    wind_turn_deg: float = knob(35.0, "amplitude of the slow turning of the wind direction", "deg",
                                ge=0, le=180)
    gust_intensity: float = knob(0.15, "std of gust fluctuations relative to the mean wind", "-",
                                 ge=0, le=1)
    gust_time_s: float = knob(8.0, "correlation time of the gusts", "s", gt=0)
    current_speed_min_mps: float = knob(0.0610, "lowest current speed (paper: 0.2 ft/s)", "m/s", ge=0)
    current_speed_max_mps: float = knob(0.1219, "highest current speed (paper: 0.4 ft/s)", "m/s",
                                        gt=0, le=3)
    current_to_deg: float = knob(300.0, "mean direction the current flows towards (true)", "deg",
                                 ge=0, lt=360)
    current_turn_deg: float = knob(25.0, "amplitude of the slow veering of the current", "deg",
                                   ge=0, le=180)
    current_period_s: float = knob(2400.0, "period of the slow current variation", "s", gt=0)
    fetch_m: float = knob(3000.0, "open-water fetch the wind chop grows over (SPM growth curves, "
                          "leeway/data/sea_state.py; the forecaster never sees the waves)", "m", gt=0, le=1e6)
    sea_spinup_s: float = knob(3600.0, "how long the session's first wind blew before the start (the chop "
                               "it found: grown from calm over this time)", "s", ge=0, le=864000)
    draft_range_m: Pair = knob((0.02, 0.15), "range of the objects' hidden drafts (the Stokes drift and "
                               "orbital motion they feel are averaged over it)", "m")
    cd_range: Pair = knob(
        (0.6, 1.4), "range of the hidden true drag coefficients (air and water)", "-")
    cl_abs_max: float = knob(0.3, "largest magnitude of the hidden true lift coefficients", "-",
                             ge=0, le=2)
    added_mass_coefficient: float = knob(
        0.5, "added-mass coefficient of the hulls (effective mass = m (1 + c_a))", "-", ge=0, le=5)
    object_gust_intensity: float = knob(
        0.10, "std of each object's own gusts relative to the anemometer's wind (spatial decorrelation)",
        "-", ge=0, le=1)
    object_gust_time_s: float = knob(5.0, "correlation time of each object's own gusts", "s", gt=0)
    object_veer_deg: float = knob(8.0, "std of each object's own wind direction offset", "deg", ge=0, le=90)
    object_veer_time_s: float = knob(40.0, "correlation time of the wind direction offset", "s", gt=0)
    heading_equilibrium_deg: float = knob(
        30.0, "stable angle between an object's axis and the relative wind (either side: it jibes)",
        "deg", gt=0, lt=90)
    yaw_time_s: float = knob(15.0, "relaxation time of the heading towards its equilibrium", "s", gt=0)
    heading_noise_deg: float = knob(
        10.0, "stationary std of the heading fluctuations (sets how often an object jibes)", "deg",
        ge=0, le=90)
    release_spacing_m: float = knob(4.0, "spacing of the objects along the dock at release", "m", ge=0)
    gps_sigma_m: float = knob(0.8, "std of the slowly varying (Gauss-Markov) GPS error per axis",
                              "m", ge=0, le=50)
    gps_correlation_s: float = knob(90.0, "correlation time of the GPS error", "s", gt=0)
    gps_white_sigma_m: float = knob(0.25, "std of white GPS jitter per axis", "m", ge=0, le=50)
    adc_bits: int = knob(10, "resolution of the Arduino ADC that samples the wind monitor", "bit",
                         ge=6, le=24)
    probe_interval_s: float = knob(300.0, "interval between flow-probe readings (paper: 5 min)", "s",
                                   gt=0)
    probe_speed_resolution_ftps: float = knob(0.1, "display resolution of the flow probe", "ft/s", gt=0)
    probe_direction_sigma_deg: float = knob(4.0, "std of the ribbon/phone-compass direction reading",
                                            "deg", ge=0, le=45)
    # the campaign: session 0 is the paper's day (the weather above); every other session a whole run of the
    # five objects in its own weather, drawn from these ranges about the paper's (docs/data.md)
    sessions: int = knob(8, "sessions of the campaign, each a whole duration_s run of every object (1: the "
                         "paper's single session; the lake dataset's leave_sessions_out folds need >= 3)", "-",
                         ge=1, le=100)
    session_spacing_h: float = knob(24.0, "time between the starts of consecutive sessions", "h", gt=0, le=8760)
    session_wind_from_spread_deg: float = knob(
        90.0, "a session's mean wind direction: wind_from_deg + uniform(-spread, spread)", "deg", ge=0, le=180)
    session_wind_speed_scale: Pair = knob(
        (0.6, 1.8), "a session's wind speed range: [wind_speed_min, wind_speed_max] times a factor drawn in this "
        "range (the wind chop's height scales with its square)", "-")
    session_gust_intensity: Pair = knob((0.08, 0.25), "range of a session's gust_intensity", "-")
    session_current_to_spread_deg: float = knob(
        90.0, "a session's mean current direction: current_to_deg + uniform(-spread, spread)", "deg", ge=0, le=180)
    session_current_speed_scale: Pair = knob(
        (0.5, 1.5), "a session's current speed range: [current_speed_min, current_speed_max] times a factor drawn "
        "in this range", "-")

    @model_validator(mode="after")
    def _ranges_ordered(self) -> Experiment:
        for lo, hi in (("wind_speed_min_mps", "wind_speed_max_mps"),
                       ("current_speed_min_mps", "current_speed_max_mps")):
            if getattr(self, lo) >= getattr(self, hi):
                raise ValueError(f"{lo} ({getattr(self, lo)}) must be below {hi} ({getattr(self, hi)})")
        if not 0 < self.cd_range[0] <= self.cd_range[1]:
            raise ValueError(f"cd_range must be [low, high] with 0 < low <= high, got {list(self.cd_range)}")
        if self.probe_interval_s > self.duration_s:
            raise ValueError("probe_interval_s must not exceed duration_s")
        for name in ("session_wind_speed_scale", "session_gust_intensity", "session_current_speed_scale",
                     "draft_range_m"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must be [low, high] with 0 < low <= high, got {[lo, hi]}")
        if self.session_gust_intensity[1] > 1:
            raise ValueError(f"session_gust_intensity must lie in (0, 1], got {list(self.session_gust_intensity)}")
        return self

    @field_validator("start_utc")
    @classmethod
    def _real_date(cls, v: str) -> str:
        try:
            datetime.fromisoformat(v[:-1])
        except ValueError as exc:
            raise ValueError(f"a real date and time ({exc})") from None
        return v


class Ingest(_Section):
    """Turning raw instrument logs into ``observations.nc``."""

    magnetic_declination_deg: float = knob(
        2.6, "declination used to rotate magnetic bearings to true north, east positive", "deg",
        ge=-30, le=30)
    wind_direction_reference: str = knob(
        "magnetic", "north reference of the wind monitor's calibration", pattern="^(magnetic|true)$")
    power_law_beta: float = knob(0.10, "power-law exponent beta of Eq. (1) (open water: 0.10)", "-",
                                 gt=0, le=0.6)
    wind_height_m: float = knob(10.0, "target height z of Eq. (1)", "m", gt=0)
    sample_interval_s: float = knob(1.0, "interval of the common time grid", "s", gt=0, le=60)
    max_gap_s: float = knob(5.0, "longest gap allowed in the 1 Hz wind and GPS records", "s", gt=0)
    max_probe_gap_s: float = knob(600.0, "longest gap allowed between flow-probe readings", "s", gt=0)
    max_object_speed_mps: float = knob(
        5.0, "fastest speed between consecutive GPS fixes (a drifting object moves < 1 m/s; GPS noise adds "
        "~0.5 m/s at 1 s); a fix implying more is refused", "m s-1", gt=0)
    max_distance_from_site_m: float = knob(10000.0, "farthest a GPS fix may lie from site.origin", "m", gt=0)
    max_wind_mps: float = knob(40.0, "largest plausible 10 m wind speed (a drift test never runs in a storm)",
                               "m s-1", gt=0)
    max_current_mps: float = knob(3.0, "largest plausible water current speed", "m s-1", gt=0)
    max_record_mismatch_s: float = knob(
        60.0, "records (wind, each GPS track) may start or end this much apart; beyond it see on_short_record",
        "s", ge=0)
    on_short_record: str = knob(
        "error", "a record that starts late or stops early by more than max_record_mismatch_s: error "
        "(refuse) or warn (log which record and how much of the others is cut)", pattern="^(error|warn)$")

    @model_validator(mode="before")
    @classmethod
    def _raw_dir_moved(cls, data: Any) -> Any:
        if isinstance(data, dict) and "raw_dir" in data:
            raise ValueError(f"no raw_dir here (it was {data['raw_dir']!r}): it moved to datasets.<name>.source.raw_dir, "
                             "where every dataset names its raw files")
        return data


def _check_window(t_avg_start: float, t_end: float) -> None:
    """The averaging window of an unsteady run lies inside the run (cfd and cfd_validate)."""
    if t_avg_start >= t_end:
        raise ValueError(f"t_avg_start ({t_avg_start}) must be below t_end ({t_end})")


class CfdMesh(_Section):
    """gmsh mesh around a body; lengths in characteristic lengths c of the body."""

    h_wall: float = knob(0.06, "cell size at the wall", "c", gt=0.002, le=0.5)
    h_near: float = knob(0.15, "cell size 0.6 c from the wall", "c", gt=0.005, le=1)
    h_wake: float = knob(0.25, "cell size in the wake box", "c", gt=0.01, le=2)
    h_far: float = knob(2.5, "cell size at the far field", "c", gt=0.05, le=5)
    wake_length: float = knob(10.0, "length of the refined wake box behind the body", "c", gt=0)
    wake_width: float = knob(3.0, "width of the refined wake box", "c", gt=0)
    upstream: float = knob(20.0, "distance from the body to the inlet (paper: >= 10)", "c", ge=10)
    downstream: float = knob(30.0, "distance from the body to the outlet", "c", ge=10)
    lateral: float = knob(25.0, "distance from the body to each lateral edge (paper: >= 10)", "c", ge=10)


class Cfd(_Section):
    """The finite-volume Navier-Stokes solver (shared by cfd run, cfd_validate and cfd_label)."""

    mach: float = knob(0.1, "free-stream Mach number (paper: 0.1)", "-", gt=0.01, le=0.5)
    scheme: str = knob("implicit", "time integration: implicit (BDF2 + Newton; steady: pseudo-transient "
                       "continuation + Newton) or explicit (SSP-RK3 at the acoustic CFL; local time steps)",
                       pattern="^(implicit|explicit)$")
    dt: float = knob(0.05, "implicit time step (paper: 0.05)", "t*", gt=0, le=1)
    newton_tol: float = knob(1e-4, "implicit: Newton converged when max |dU| / U_scale is below this", "-",
                             gt=0, lt=1)
    newton_max: int = knob(20, "implicit: Newton iterations allowed per time step", "-", ge=1)
    ptc_cfl0: float = knob(10.0, "steady implicit: initial pseudo-time CFL (grows as r0 / r)", "-", gt=0)
    ptc_max_steps: int = knob(150, "steady implicit: pseudo-steps allowed", "-", ge=2)
    cfl: float = knob(0.8, "explicit: CFL number of the SSP-RK3 step", "-", gt=0, le=1.5)
    float64: bool = knob(True, "solve in float64 (else float32)")
    limiter_k: float = knob(5.0, "Venkatakrishnan limiter constant K (larger: less limiting)", "-", gt=0)
    t_end: float = knob(60.0, "end of an unsteady run (paper: 1000)", "t*", gt=1)
    t_avg_start: float = knob(30.0, "start of the averaging window (paper: 500)", "t*", ge=0)
    steady_below_re: float = knob(47.0, "Re below which a case is solved as steady (local time steps)",
                                  "-", ge=0)
    steady_max_iters: int = knob(30000, "explicit: iteration cap of a steady solve", "-", ge=100)
    steady_tol: float = knob(1e-8, "steady convergence: RMS density residual drop", "-", gt=0, lt=1)
    steady_force_tol: float = knob(1e-6, "steady convergence: largest change of C_D, C_L (implicit: over the "
                                   "last pseudo-step; explicit: between the last two 2000-iteration blocks)",
                                   "-", gt=0, lt=1)
    mesh: CfdMesh = CfdMesh()

    @model_validator(mode="after")
    def _window(self) -> Cfd:
        _check_window(self.t_avg_start, self.t_end)
        return self


class Geometries(_Section):
    """Random primitives for the CFD dataset (paper §II-B.1: 179 of six families)."""

    n: int = knob(24, "number of geometries (paper: 179)", "-", ge=1, le=100000)
    size_range: Pair = knob((0.6, 1.4), "range of characteristic lengths", "L_ref")
    aspect_range: Pair = knob((0.3, 0.8), "range of minor/major extent ratios", "-")
    image_pixels: int = knob(128, "side of the grayscale geometry images", "px", ge=16, le=1024)
    image_extent: float = knob(2.5, "side of the square window the images show", "L_ref", gt=0)

    @model_validator(mode="after")
    def _ranges(self) -> Geometries:
        for name in ("size_range", "aspect_range"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must be [low, high] with 0 < low <= high, got {[lo, hi]}")
        if self.aspect_range[1] > 1:
            raise ValueError("aspect_range must lie in (0, 1]")
        if self.size_range[1] / 2 * 1.5 > self.image_extent / 2:
            raise ValueError("image_extent must show the largest shape whole (>= 1.5 * size_range high)")
        return self


class CfdLabel(_Section):
    """The Cd/Cl sweep over the geometries."""

    reynolds: float = knob(30.0, "Reynolds number of a shape of size 1 L_ref (Re = this * size)", "-",
                           gt=1, le=1000)
    scheduler_address: str = knob("", "Dask scheduler to send the tasks to (empty: a LocalCluster)")
    n_workers: int = knob(0, "LocalCluster worker processes (0: one per CPU core)", "-", ge=0)


class CfdValidate(_Section):
    """The circular-cylinder validation (its own, finer mesh and window; the sweep's mesh is
    validated too, at ``label_mesh_reynolds``)."""

    reynolds: list[float] = knob([], "Reynolds numbers validated on the validation mesh (unsteady: ~20 min "
                                 "each here; the paper profile runs 20, 40, 100, 150)", "-")
    h_wall: float = knob(0.04, "cell size at the wall of the validation mesh", "D", gt=0.002, le=0.5)
    h_near: float = knob(0.12, "cell size 0.6 D from the wall of the validation mesh", "D", gt=0.005, le=1)
    h_wake: float = knob(0.2, "wake cell size of the validation mesh", "D", gt=0.01, le=2)
    t_end: float = knob(100.0, "end of the unsteady validation and grid-study runs", "t*", gt=1)
    t_avg_start: float = knob(50.0, "start of their averaging window", "t*", ge=0)
    label_mesh_reynolds: list[float] = knob([20.0, 40.0], "Re validated on the sweep's own mesh", "-")
    grid_reynolds: list[float] = knob([40.0], "Re of the grid-convergence study (empty: none; profiles/validation.yaml adds 100)", "-")
    grid_levels: int = knob(3, "meshes of the grid study: the sweep's mesh and levels-1 refinements", "-", ge=3,
                            le=5)
    grid_ratio: float = knob(1.41421356, "refinement ratio of the grid study (every cell size / this)", "-",
                             gt=1.1, le=2.0)
    cdcl_reynolds: float = knob(100.0, "Re of the C_D/C_L history figure (circle, ellipse at cdcl_angles)", "-",
                                gt=1)
    cdcl_angles: list[float] = knob([0.0, 30.0, 40.0], "angles of the ellipse in that figure (paper: 0, 30, 40)",
                                    "degree")
    cdcl_aspect: float = knob(0.5, "minor/major axis ratio of that ellipse", "-", gt=0.05, le=1)

    @model_validator(mode="after")
    def _window(self) -> CfdValidate:
        _check_window(self.t_avg_start, self.t_end)
        if self.reynolds and min(self.reynolds) <= 0:
            raise ValueError("reynolds must be a list of positive numbers")
        if not self.reynolds and not self.label_mesh_reynolds:
            raise ValueError("reynolds and label_mesh_reynolds are both empty: nothing to validate")
        return self


class Coefficients(_Section):
    """The coefficient CNNs (paper §IV-A) and their use on the five objects."""

    variants: list[str] = knob(list(VARIANTS), "CNN variants to train (Table III)")
    learning_rate: float = knob(1e-3, "Adam learning rate (paper: 0.001)", "-", gt=0, le=1)
    batch_size: int = knob(32, "batch size (paper: 32)", "-", ge=1)
    max_epochs: int = knob(200, "maximum epochs (paper: 200)", "-", ge=1)
    patience: int = knob(30, "early-stopping patience on the validation MSE (paper: 30)", "-", ge=1)
    val_fraction: float = knob(0.1, "validation fraction of the train/validation split (paper: 0.1)", "-",
                               gt=0, lt=1)
    object_size_lref: float = knob(1.0, "characteristic length the object silhouettes are drawn at",
                                   "L_ref", gt=0)
    object_angle_deg: float = knob(0.0, "orientation of the object silhouettes to the flow", "deg",
                                   ge=-180, le=180)

    @model_validator(mode="after")
    def _known_variants(self) -> Coefficients:
        bad = [v for v in self.variants if v not in VARIANTS]
        if bad or not self.variants:
            raise ValueError(f"variants must be a non-empty subset of {list(VARIANTS)}, got {bad or '[]'}")
        if "lightweight_cnn" not in self.variants:
            raise ValueError("variants must include lightweight_cnn (it predicts the objects' coefficients)")
        return self



DATASET_NAME = r"^[a-z][a-z0-9_]*$"


class WindowSpecParams(_Section):
    """A dataset's windows (Algorithm 2): horizons, lengths, the augmented copy, the causal velocity."""

    t_h: list[int] = knob([1, 3, 5, 10], "time horizons t_h (down-sampling steps)", "s")
    encoder_length: int = knob(10, "encoder window l_e", "steps", ge=2, le=1000)
    decoder_length: int = knob(10, "decoder window l_d (leads t_h .. l_d t_h)", "steps", ge=1, le=1000)
    augment_noise: float = knob(0.05, "uniform multiplicative noise of the augmented copy", "-", ge=0, le=0.5)
    velocity_window_s: float = knob(30.0, "past window of the causal least-squares track velocity", "s", gt=0)
    velocity_polyorder: int = knob(1, "degree of the polynomial fitted to the past fixes (1: a line)", "-",
                                   ge=1, le=3)

    @field_validator("t_h")
    @classmethod
    def _positive(cls, v):
        if not v or min(v) < 1 or len(set(v)) != len(v):
            raise ValueError(f"distinct whole seconds >= 1, got {v}")
        return v


NEW_OBJECT = "forecast_new_object"   # the leave_sessions_out variant: the test object and its validation object unseen


class Folds(_Section):
    """A dataset's folds: fold k holds out object k under the rule; the windows sets it writes."""

    rule: Literal["own_history", "leave_sessions_out", "leave_type_out"] = knob(
        "own_history", "own_history: train on the other objects and the first train_fraction of the held-out "
        "object's record; leave_sessions_out (a lake campaign): the paper protocols as own_history on session 0, the "
        "forecast protocol tested on sessions never trained on and validated on other held-out sessions; "
        "leave_type_out: train on the other object types alone")
    test_sessions: int = knob(1, "leave_sessions_out: sessions each fold tests on (fold k: the k-th group, in turn)",
                              "-", ge=1, le=50)
    validation_sessions: int = knob(
        1, "leave_sessions_out: sessions each fold stops early and chooses on (the group after its test sessions; "
        "never trained on, never tested on)", "-", ge=1, le=50)
    new_object: bool = knob(
        False, "leave_sessions_out: also the new-object variant (forecast_new_object: fold k trains on neither "
        "object k nor the object it validates on, k + 1, in any session)")
    new_object_t_h: list[int] | None = knob(
        None, "time horizons of the new-object variant, a subset of windows.t_h (null: every one)", "s")
    protocols: list[Literal["paper", "forecast"]] = knob(["paper", "forecast"],
                                                        "inputs: paper (Algorithm 2) and forecast (with the track)")
    train_fraction: float = knob(0.5, "own_history: fraction of the held-out object's record used for training",
                                 "-", gt=0, lt=1)
    ablations: list[Literal["paper_random", "paper_purged", "paper_random_clock"]] = knob(
        [], "own_history: split studies of the paper's Table IV: paper_random, paper_purged, paper_random_clock "
        "(paper_random's split, the networks reading the shared clock)")
    ablation_t_h: list[int] = knob([], "time horizons of the split studies", "s")
    ablation_models: list[str] = knob(
        [], "networks the split studies train (empty: every network of train.common.models); the curve fit, whose "
        "ratio the study reports, and the baselines always run them")
    purge_block: int = knob(4, "blocks per object of the paper_purged split (half train, half test, at random)",
                            "blocks", ge=2, le=1000)
    text_ablation: bool = knob(False, "also train every text model with the embedding removed (forecast_notext)")
    purge_km: float | None = knob(
        None, "leave_type_out: another type's training window whose origin lies within this distance of a test "
        "window's while their spans overlap in time is not used (types released together share the water); null: "
        "no purge", "km", ge=0)
    validation: Literal["slice", "type"] = knob(
        "slice", "what the networks stop early and are chosen on: slice (the last train.common.val_fraction of each "
        "training object's windows) or type (leave_type_out: nested, fold k validates on the next type, which it "
        "never trains on, as the test; needs three or more types)")

    @model_validator(mode="after")
    def _consistent(self) -> Folds:
        if not self.protocols or len(set(self.protocols)) != len(self.protocols):
            raise ValueError(f"protocols must be distinct names from [paper, forecast], got {self.protocols}")
        if len(set(self.ablations)) != len(self.ablations):
            raise ValueError(f"ablations must be distinct, got {self.ablations}")
        if self.purge_km is not None and self.rule != "leave_type_out":
            raise ValueError("purge_km purges other types' concurrent windows: it needs rule leave_type_out "
                             "(own_history purges concurrent windows in time already)")
        if self.validation == "type" and self.rule != "leave_type_out":
            raise ValueError("validation = type holds out another object type for validation: it needs rule "
                             "leave_type_out (own_history validates on the last slice of each object's training part)")
        if self.ablations and self.rule not in ("own_history", "leave_sessions_out"):
            raise ValueError("ablations split the held-out object's own windows: they need rule own_history (or "
                             "leave_sessions_out, whose paper protocols are own_history on session 0)")
        if self.new_object and (self.rule != "leave_sessions_out" or "forecast" not in self.protocols):
            raise ValueError("new_object is the leave_sessions_out variant of the forecast protocol: it needs rule "
                             "leave_sessions_out and protocols with forecast")
        v = self.ablation_t_h
        if (v and min(v) < 1) or len(set(v)) != len(v):
            raise ValueError(f"ablation_t_h must be distinct whole seconds >= 1, got {v}")
        v = self.new_object_t_h
        if v is not None and (not v or len(set(v)) != len(v)):
            raise ValueError(f"new_object_t_h must be distinct time horizons of windows.t_h (null: every one), got {v}")
        if self.text_ablation and "forecast" not in self.protocols:
            raise ValueError("text_ablation removes the text from the forecast windows: protocols must include forecast")
        return self


class Scoring(_Section):
    """How a dataset's forecasts are scored: the metric and the resampling unit of the intervals."""

    metric: Literal["rmse_m", "separation_km"] = knob(
        "rmse_m", "rmse_m: RMSE/MAE/MAPE in metres (Table IV); separation_km: geodesic separation and "
        "Liu-Weisberg skill")
    resampling: Literal["blocks", "tracks"] = knob(
        "blocks", "bootstrap unit: blocks of consecutive origins per object, or whole tracks")
    bootstrap_samples: int = knob(1000, "bootstrap resamples of the intervals", "-", ge=10, le=100000)
    bootstrap_block_s: float = knob(60.0, "blocks: length of the blocks of consecutive forecast origins", "s", gt=0)
    confidence: float = knob(0.95, "level of the bootstrap intervals", "-", gt=0.5, lt=1)
    mape_min_abs_m: float = knob(1.0, "rmse_m: MAPE leaves out components whose true |drift| is below this", "m", gt=0)

    @model_validator(mode="after")
    def _pairs(self) -> Scoring:
        if (self.metric, self.resampling) not in (("rmse_m", "blocks"), ("separation_km", "tracks")):
            raise ValueError(f"metric {self.metric} with resampling {self.resampling}: expected rmse_m with blocks "
                             "or separation_km with tracks")
        return self


class DatasetBaselines(_Section):
    """The baselines every learned model of the dataset is reported beside (besides persistence)."""

    leeway_fit_by: Literal["kind", "all"] = knob(
        "all", "fit the leeway law per object kind (a planner's category table) or over every training window")
    wind_fraction: float | None = knob(None, "current + this fraction of U10 downwind (the rule of thumb); null: off",
                                       "-", ge=0, le=0.2)
    opendrift_members: int = knob(10, "OpenDrift Leeway elements per forecast (even: half each side of downwind)",
                                  "-", ge=2, le=1000)
    opendrift: bool = knob(True, "run OpenDrift's Leeway as a baseline (false: off, and the tables say so)")


class DatasetTraining(_Section):
    """The dataset's training budget where it is not train.common's (null: train.common's): early
    stopping should end every run, and how many epochs that takes depends on the data."""

    max_epochs: int | None = knob(None, "maximum epochs of this dataset's networks (null: train.common.max_epochs)",
                                  "-", ge=1)
    patience: int | None = knob(None, "early-stopping patience of this dataset's networks (null: "
                                "train.common.patience)", "epochs", ge=1)


# no default: dvc.yaml's ingest@<name> depends on ${item.source.raw_dir}, which DVC reads from the file itself
def _raw_dir() -> Any:
    return Field(description="directory of the dataset's raw files (the ingest@<name> stage reads it)", min_length=1)


class LakeSource(_Section):
    """A lake experiment's instrument logs (stage ingest@<name>; the processing knobs: ``ingest``,
    ``site``, ``instruments``; stage simulate_experiment writes the simulated ones)."""

    kind: Literal["lake"] = knob("lake", "a lake experiment's raw instrument logs: wind.csv, flow_probe.csv, "
                                 "gps_<id>.nmea (docs/data.md)")
    raw_dir: str = _raw_dir()


class TrajectorySource(_Section):
    """A directory of CF trajectory files put on a regular grid (stage ingest@<name>)."""

    kind: Literal["trajectories"] = knob("trajectories", "CF trajectory files (README: the drifter format)")
    raw_dir: str = _raw_dir()
    sample_interval_s: float = knob(3600.0, "grid the tracks are put on", "s", ge=60, le=86400)
    snap_tolerance_s: float = knob(600.0, "a fix this close to a grid time stands for it (else a gap)", "s", ge=0)
    max_gap_s: float = knob(7200.0, "grid times between fixes at most this far apart (on the grid: the grid times "
                            "nearest them) are filled; a longer gap splits the track", "s", ge=0)
    max_speed_mps: float = knob(5.0, "plausibility: a fix implying more from its predecessor is refused", "m/s", gt=0)
    grid_phase: Literal["utc", "track"] = knob("utc", "utc: grid times are multiples of sample_interval_s (on the "
                                               "hour); track: each track's grid follows its own first fix's phase")
    max_dropped_fraction: float = knob(0.25, "the ingest fails when it would drop more than this share of the fixes "
                                       "(off the grid, in too-short segments, without a position)", "-", ge=0, le=1)
    wind_power_law_beta: float = knob(0.11, "power-law exponent for winds not at 10 m (height attribute)", "-",
                                      ge=0, le=0.5)


class Dataset(_Section):
    """One dataset of the pipeline: its source, catalogue, windows, folds, scoring and baselines
    (stages windows@, train@, baselines@, evaluate@ run once per dataset)."""

    source: LakeSource | TrajectorySource = Field(discriminator="kind", description="where the observations come from")
    catalogue: str = knob("data/objects.yaml", "the object catalogue (ids the tracks' object_type names)", min_length=1)
    # no default, as raw_dir: dvc.yaml's windows@<name> depends on ${item.coefficients_from}
    coefficients_from: str = Field(
        description=f"where the objects' C_D/C_L come from, and so what windows@<name> depends on: {CNN_COEFFICIENTS} "
        "(the coefficients stage's CNN on the catalogue's silhouettes, trained on the CFD labels) or the catalogue "
        "itself when every object gives cd and cl (then no CFD stage lies on the dataset's path)", min_length=1)
    windows: WindowSpecParams = WindowSpecParams()
    folds: Folds = Folds()
    scoring: Scoring = Scoring()
    baselines: DatasetBaselines = DatasetBaselines()
    training: DatasetTraining = DatasetTraining()

    @model_validator(mode="after")
    def _coefficients_from_known(self) -> Dataset:
        if self.coefficients_from.rstrip("/") not in (CNN_COEFFICIENTS, self.catalogue):
            raise ValueError(f"coefficients_from = {self.coefficients_from!r}: expected {CNN_COEFFICIENTS} (the "
                             f"coefficient CNN) or the dataset's catalogue {self.catalogue!r} (every object gives cd "
                             "and cl)")
        return self

    def coefficients_given(self) -> bool:
        """Whether the catalogue gives every object's C_D/C_L (no CNN, no CFD, on this dataset's path)."""
        return self.coefficients_from.rstrip("/") != CNN_COEFFICIENTS

    @model_validator(mode="after")
    def _scoring_fits_the_source(self) -> Dataset:
        if self.scoring.metric == "separation_km" and self.source.kind != "trajectories":
            raise ValueError("scoring.metric separation_km scores tracks of a trajectories source")
        return self

    @model_validator(mode="after")
    def _new_object_t_h_in_windows(self) -> Dataset:
        extra = sorted(set(self.folds.new_object_t_h or []) - set(self.windows.t_h)) if self.folds.new_object else []
        if extra:
            raise ValueError(f"folds.new_object_t_h = {self.folds.new_object_t_h}: {extra} not in windows.t_h = "
                             f"{self.windows.t_h} (the variant's windows are a subset of the forecast protocol's t_h)")
        return self

    def budget(self, common: TrainCommon) -> tuple[int, int]:
        """(max_epochs, patience) of the dataset's networks: its own ``training``, else train.common's."""
        t = self.training
        return (common.max_epochs if t.max_epochs is None else t.max_epochs,
                common.patience if t.patience is None else t.patience)

    def protocols(self) -> list[str]:
        """The main windows sets: the folds' inputs, and forecast_notext with the text ablation."""
        return list(self.folds.protocols) + (["forecast_notext"] if self.folds.text_ablation else []) + \
            ([NEW_OBJECT] if self.folds.new_object else [])

    def t_hs(self, protocol: str) -> list[int]:
        """The time horizons of a main windows set: windows.t_h, the new-object variant's own subset."""
        if protocol == NEW_OBJECT and self.folds.new_object_t_h is not None:
            return [t for t in self.windows.t_h if t in self.folds.new_object_t_h]
        return list(self.windows.t_h)

    def combos(self) -> list[tuple[int, str]]:
        """Every (t_h, protocol) the windows stage writes: the main grid, then the split studies."""
        return [(t, p) for p in self.protocols() for t in self.t_hs(p)] + \
            [(t, a) for a in self.folds.ablations for t in self.folds.ablation_t_h]

    def trains(self, model: str, protocol: str) -> bool:
        """Whether forecaster ``model`` (a drift model or a baseline) runs on ``protocol``'s windows:
        every one runs every windows set, except that a network (not the curve fit, not a baseline)
        runs a split study only when folds.ablation_models names it (or is empty)."""
        if protocol not in self.folds.ablations or not self.folds.ablation_models:
            return True
        network = model in DRIFT_MODELS and model != "curve_fit"
        return not network or model in self.folds.ablation_models


SIMULATED_LAKE = "data/raw/lake"   # where stage simulate_experiment writes the campaign's logs


def _default_datasets() -> dict[str, Dataset]:
    lake = Dataset(
        source=LakeSource(raw_dir="data/raw/lake"), catalogue="data/objects.yaml", coefficients_from=CNN_COEFFICIENTS,
        windows=WindowSpecParams(),
        folds=Folds(rule="leave_sessions_out", protocols=["paper", "forecast"], new_object=True, new_object_t_h=[10],
                    ablations=["paper_random", "paper_purged", "paper_random_clock"], ablation_t_h=[1]),
        scoring=Scoring(), baselines=DatasetBaselines(leeway_fit_by="kind"))
    ocean = Dataset(
        source=TrajectorySource(raw_dir="data/raw/ocean"), catalogue="data/ocean/catalogue.yaml",
        coefficients_from=CNN_COEFFICIENTS,
        windows=WindowSpecParams(t_h=[3600], encoder_length=6, decoder_length=24, velocity_window_s=10800.0),
        folds=Folds(rule="leave_type_out", protocols=["forecast"], text_ablation=True),
        scoring=Scoring(metric="separation_km", resampling="tracks"),
        baselines=DatasetBaselines(wind_fraction=0.03), training=DatasetTraining(max_epochs=40, patience=8))
    return {"lake": lake, "ocean": ocean}


DRIFT_MODELS = list(MODELS)   # the registry (leeway.registry) (names, labels, kinds); params derive from it


class TrainCommon(_Section):
    """Training shared by the neural drift models (stage train, paper §IV-B)."""

    models: list[str] = knob(list(DRIFT_MODELS), "drift models to train (one train stage each)")
    max_epochs: int = knob(20, "maximum epochs (paper: 1000)", "-", ge=1)
    patience: int = knob(6, "early-stopping patience on the validation MSE (paper: 30)", "epochs", ge=1)
    steps_per_epoch: int | None = knob(
        20, "optimiser steps per epoch; null = one pass over the fold's training pool (paper)", "-", ge=1)
    val_fraction: float = knob(0.3, "validation slice: last fraction of each training object's training "
                               "windows (paper: 0.1)", "-", gt=0, lt=1)
    val_stride: int = knob(4, "early stopping scores every n-th validation window (neighbours share all but one "
                           "step; the model choice scores every window); paper profile: 1", "windows", ge=1)

    @model_validator(mode="after")
    def _known(self) -> TrainCommon:
        bad = [m for m in self.models if m not in DRIFT_MODELS]
        if bad or not self.models or len(set(self.models)) != len(self.models):
            raise ValueError(f"models must be distinct names from {DRIFT_MODELS}, got {self.models}")
        return self


class ModelTraining(_Section):
    """Optimiser settings of one neural drift model (Table V)."""

    learning_rate: float = knob(1e-3, "Adam learning rate (Table V: 0.001)", "-", gt=0, le=1)
    batch_size: int = knob(32, "batch size per fold (Table V)", "-", ge=1, le=4096)


class CurveFit(_Section):
    """The integral physics model d = c1 int v_w + c2 int v_a + c3 t (§IV-B)."""

    terms: list[str] = knob(["current", "wind", "time"], "regressors: any of current, wind, time")

    @model_validator(mode="after")
    def _terms(self) -> CurveFit:
        bad = [t for t in self.terms if t not in ("current", "wind", "time")]
        if bad or not self.terms or len(set(self.terms)) != len(self.terms):
            raise ValueError(f"terms must be distinct names from [current, wind, time], got {self.terms}")
        return self


class Train(_Section):
    """Drift models: fold-batched training over t_h and protocol (stage train, one per model)."""

    workers: int = knob(0, "processes that train one model's windows sets side by side (0: one per CPU core; the "
                        "artifacts do not depend on it, so it is not a param of the train stage)", "-", ge=0)
    common: TrainCommon = TrainCommon()
    curve_fit: CurveFit = CurveFit()
    rnn: ModelTraining = ModelTraining(batch_size=64)
    tcn: ModelTraining = ModelTraining(batch_size=64)
    sts_lstm: ModelTraining = ModelTraining(batch_size=32)
    mm_attention_sts_lstm: ModelTraining = ModelTraining(batch_size=32)
    mm_sts_transformer: ModelTraining = ModelTraining(batch_size=32)


class OpenDrift(_Section):
    """OpenDrift Leeway categories of catalogue objects without their own ``opendrift_category``, by kind."""

    inflatable: str = knob("LIFE-RAFT-NB-2", "OpenDrift Leeway category of the catalogue's inflatables "
                           "(OBJKEY in opendrift/models/OBJECTPROP.DAT)", min_length=1)
    rigid: str = knob("SKIFF-2", "OpenDrift Leeway category of the catalogue's rigid boats", min_length=1)


class Calibration(_Section):
    """Reliability of the leeway ensembles' search areas on the lake hold-out (stage calibrate)."""

    members: int = knob(100, "ensemble members per forecast origin (the 50 % and 90 % areas are hulls of "
                        "the members nearest the median)", "-", ge=10, le=2000)


class Ocean(_Section):
    """The synthetic ocean drifter set (stage simulate_ocean): truth, fixes and the forecaster's modelled forcing."""

    tracks_per_type: int = knob(8, "tracks of every catalogue type", "-", ge=1, le=200)
    released_together: int = knob(0, "joint releases: track k < this of every type starts within 1 km of the "
                                  "others, in the same water and forcing (a campaign's types side by side)", "-",
                                  ge=0, le=200)
    duration_h: float = knob(120.0, "length of every track", "h", gt=12, le=2000)
    dt_s: float = knob(600.0, "integration step of the truth", "s", gt=0, le=3600)
    start_utc: str = knob("2025-03-01T00:00:00Z", "UTC start of the tracks (ISO 8601, ends in Z)",
                          pattern=r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$")
    lat_range: Pair = knob((35.0, 55.0), "latitudes of the tracks' patches of ocean (north: inertial clockwise)", "deg")
    lon_range: Pair = knob((-40.0, -10.0), "longitudes of the patches", "deg")
    wind_speed_range: Pair = knob((4.0, 12.0), "mean 10 m wind speed of a track", "m/s")
    synoptic_amp_mps: float = knob(4.0, "amplitude of the weather-scale wind oscillations", "m/s", ge=0, le=30)
    synoptic_period_h: float = knob(72.0, "their period (each track +-30 %)", "h", gt=1)
    gust_sigma_mps: float = knob(1.0, "std of the hourly-scale wind fluctuations (OU)", "m/s", ge=0, le=10)
    gust_time_h: float = knob(3.0, "their time scale", "h", gt=0)
    current_speed_range: Pair = knob((0.02, 0.15), "mean current speed of a track", "m/s")
    tide_amp_range: Pair = knob((0.05, 0.25), "M2 tidal current amplitude (major axis)", "m/s")
    inertial_amp_range: Pair = knob((0.03, 0.12), "inertial oscillation amplitude", "m/s")
    ekman_factor: float = knob(0.015, "wind-driven current / U10, 45 deg right of the wind (its steady state)",
                               "-", ge=0, le=0.1)
    ekman_damping_days: float | None = knob(
        4.0, "the wind-driven current spins up and rings at the inertial frequency (a damped slab, "
        "Pollard and Millard 1970) with this decay time; null: it follows the wind at once", "d", gt=0, le=100)
    fetch_km: float = knob(1000.0, "open-ocean fetch of the wind sea (SPM growth: it lags the wind by hours)",
                           "km", gt=0, le=1e5)
    stokes_drift: bool = knob(True, "the objects drift with the wind sea's Stokes drift, averaged over their "
                              "draft (leeway/data/sea_state.py); the forecaster never sees the waves")
    sea_spinup_h: float = knob(48.0, "the wind sea grows from calm and the wind-driven current runs from its "
                               "steady state over this time before a track starts, under the track's weather-scale "
                               "wind", "h",
                               ge=0, le=1000)
    draft_range_m: Pair = knob((0.2, 1.2), "range of the types' hidden drafts (the depth the Stokes drift "
                               "is averaged over)", "m")
    unresolved_sigma_mps: float = knob(0.02, "std of the unresolved current (OU)", "m/s", ge=0, le=1)
    unresolved_time_h: float = knob(6.0, "its time scale", "h", gt=0)
    cd_range: Pair = knob((0.6, 1.4), "range of the types' hidden true drag coefficients (air and water)", "-")
    cl_abs_max: float = knob(0.3, "largest |C_L| of a type's hidden lift", "-", ge=0, le=2)
    coefficient_spread: float = knob(0.1, "per-track +- fraction on each hidden drag factor", "-", ge=0, lt=1)
    jibe_time_h: float = knob(12.0, "mean time between jibes (the lift changes side)", "h", gt=0)
    fix_jitter_s: float = knob(120.0, "std of the fix times about the hour", "s", ge=0, le=900)
    fix_dropout: float = knob(0.03, "probability that an hourly fix is missing", "-", ge=0, lt=0.5)
    outage_probability: float = knob(0.3, "probability that a track has one outage", "-", ge=0, le=1)
    outage_h: Pair = knob((3.0, 8.0), "length of an outage", "h")
    gps_sigma_m: float = knob(15.0, "position noise of a fix", "m", ge=0, le=1000)
    model_wind_speed_bias: float = knob(0.10, "forcing model: relative 10 m wind speed bias", "-", gt=-0.9, le=1)
    model_wind_dir_bias_deg: float = knob(10.0, "forcing model: wind direction bias (counter-clockwise)", "deg",
                                          ge=-90, le=90)
    model_wind_timing_error_h: float = knob(3.0, "forcing model: timing (phase) error of the weather", "h", ge=-48, le=48)
    model_wind_noise_mps: float = knob(1.0, "forcing model: wind error noise std (OU; gusts are not modelled)", "m/s",
                                       ge=0, le=10)
    model_wind_noise_time_h: float = knob(6.0, "its time scale", "h", gt=0)
    model_mean_current_error_mps: float = knob(0.03, "forcing model: error of the mean current", "m/s", ge=0, le=1)
    model_tide_phase_error_h: float = knob(0.75, "forcing model: M2 phase error", "h", ge=-6.3, le=6.3)
    model_tide_amp_error: float = knob(0.15, "forcing model: relative M2 amplitude error", "-", gt=-1, le=1)
    model_inertial_fraction: float = knob(0.5, "forcing model: fraction of the inertial oscillation it has", "-",
                                          ge=0, le=2)
    model_inertial_phase_error_deg: float = knob(45.0, "forcing model: largest inertial phase error", "deg", ge=0, le=180)
    model_current_noise_mps: float = knob(0.04, "forcing model: current error noise std (OU)", "m/s", ge=0, le=1)
    model_current_noise_time_h: float = knob(12.0, "its time scale", "h", gt=0)

    @model_validator(mode="after")
    def _ranges_ordered(self) -> Ocean:
        if self.released_together > self.tracks_per_type:
            raise ValueError(f"ocean.released_together = {self.released_together}: at most ocean.tracks_per_type = "
                             f"{self.tracks_per_type} (track k < released_together of every type is a joint release)")
        for name in ("lat_range", "lon_range", "wind_speed_range", "current_speed_range", "tide_amp_range",
                     "inertial_amp_range", "cd_range", "outage_h", "draft_range_m"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"ocean.{name} = [{lo}, {hi}]: expected low <= high")
        if not (-90 < self.lat_range[0] and self.lat_range[1] < 90 and min(self.cd_range) > 0
                and self.draft_range_m[0] > 0):
            raise ValueError("ocean.lat_range inside (-90, 90), ocean.cd_range and ocean.draft_range_m positive expected")
        return self


class Params(_Section):
    """The whole ``params.yaml``."""

    seed: int = knob(20240615, "master random seed; every stage derives its own stream from it",
                     ge=0, lt=2**32)
    site: Site = Site()
    instruments: Instruments = Instruments()
    experiment: Experiment = Experiment()
    ingest: Ingest = Ingest()
    cfd: Cfd = Cfd()
    geometries: Geometries = Geometries()
    cfd_label: CfdLabel = CfdLabel()
    cfd_validate: CfdValidate = CfdValidate()
    coefficients: Coefficients = Coefficients()
    train: Train = Train()
    opendrift: OpenDrift = OpenDrift()
    calibration: Calibration = Calibration()
    ocean: Ocean = Ocean()
    datasets: dict[Annotated[str, Field(pattern=DATASET_NAME)], Dataset] = Field(
        default_factory=_default_datasets, description="every dataset windows/train/baselines/evaluate run on")

    @model_validator(mode="after")
    def _grids_agree(self) -> Params:
        """Cross-key rules the stages would otherwise refuse later: every t_h a whole number of its
        dataset's sample interval, a trajectory source's snap tolerance under half that interval."""
        if not self.datasets:
            raise ValueError("datasets: expected at least one dataset")
        for name, d in self.datasets.items():
            src, key = d.source, f"datasets.{name}"
            dt, where = ((self.ingest.sample_interval_s, "ingest.sample_interval_s") if src.kind == "lake" else
                         (src.sample_interval_s, f"{key}.source.sample_interval_s"))
            for k, t_hs in (("windows.t_h", d.windows.t_h), ("folds.ablation_t_h", d.folds.ablation_t_h)):
                bad = [t for t in t_hs if abs(t / dt - round(t / dt)) > 1e-9]
                if bad:
                    raise ValueError(f"{key}.{k} = {bad}: each must be a whole number of {where} = {dt:g} s")
            networks = [m for m in DRIFT_MODELS if m != "curve_fit"]
            unknown = [m for m in d.folds.ablation_models if m not in networks]
            if unknown:
                raise ValueError(f"{key}.folds.ablation_models = {unknown}: each must be a network of {networks} "
                                 "(one that train.common.models leaves out is not trained at all)")
            if src.kind == "trajectories" and not src.snap_tolerance_s < src.sample_interval_s / 2:
                raise ValueError(f"{key}.source.snap_tolerance_s = {src.snap_tolerance_s:g} s: must be under half of "
                                 f"{where} = {dt:g} s (else one fix stands for two grid times)")
        return self

    @model_validator(mode="after")
    def _windows_fit_the_experiment(self) -> Params:
        """A lake dataset: each object's record (experiment.duration_s), split into its training and
        test parts (and the purged split's blocks), must hold at least one window of l_e + l_d steps
        at every t_h."""
        dur = self.experiment.duration_s
        for name, d in self.datasets.items():
            f = d.folds
            if f.rule == "leave_sessions_out" and d.source.kind != "lake":
                raise ValueError(f"datasets.{name}.folds.rule = leave_sessions_out leaves a lake campaign's sessions "
                                 "out: it needs source.kind lake (a drifter set: leave_type_out)")
            need_s = f.test_sessions + f.validation_sessions + 1
            if (f.rule == "leave_sessions_out" and d.source.raw_dir.rstrip("/") == SIMULATED_LAKE
                    and self.experiment.sessions < need_s):
                raise ValueError(f"experiment.sessions = {self.experiment.sessions}: datasets.{name}.folds "
                                 f"(leave_sessions_out, test_sessions {f.test_sessions}, validation_sessions "
                                 f"{f.validation_sessions}) needs at least {need_s} sessions (one or more to train on)")
            if d.source.kind != "lake":
                continue
            w, f = d.windows, d.folds
            need = w.encoder_length + w.decoder_length
            # the paper protocols split session 0 in time under own_history and under leave_sessions_out
            part = min(f.train_fraction, 1 - f.train_fraction) if f.rule != "leave_type_out" else 1.0
            for k, t_hs in (("windows.t_h", w.t_h), ("folds.ablation_t_h", f.ablation_t_h if f.ablations else [])):
                for t in t_hs:
                    pieces = [("each object's smaller split part", part * dur / t)]
                    if k == "folds.ablation_t_h" and "paper_purged" in f.ablations:
                        pieces.append((f"one of folds.purge_block = {f.purge_block} blocks", dur / f.purge_block / t))
                    for what, steps in pieces:
                        if steps < need:
                            raise ValueError(
                                f"datasets.{name}.{k} = {t} s: {what} holds {steps:.0f} steps of the "
                                f"{dur:g} s experiment, fewer than windows.encoder_length + decoder_length = {need}; "
                                "lower t_h or the window lengths, or lengthen experiment.duration_s")
        return self

    def dataset(self, name: str) -> Dataset:
        """The dataset ``name``, or a ParamsError naming the ones there are."""
        if name not in self.datasets:
            raise ParamsError(f"--dataset {name}: not in params.yaml datasets ({', '.join(self.datasets)})")
        return self.datasets[name]


def format_errors(path: Path, err: ValidationError) -> str:
    lines = [f"{path}: invalid parameters"]
    for e in err.errors():
        loc = [str(p) for p in e["loc"]]
        # a union's tag (datasets.<name>.source.<kind>.x) is not a key of the file
        loc = [q for i, q in enumerate(loc) if not (i and loc[i - 1] == "source" and q in ("lake", "trajectories"))]
        key = ".".join(loc)
        if not key:   # a check across sections: its message names the keys
            lines.append(f"  {e['msg'].removeprefix('Value error, ')}")
            continue
        if e["type"] == "extra_forbidden":
            lines.append(f"  {key}: unknown key (value {e['input']!r}){_nearest_key(key)}; see `leeway params show`")
            continue
        shown = e["input"] if not isinstance(e["input"], dict) else "{...}"
        lines.append(f"  {key} = {shown!r}: expected {e['msg'].removeprefix('Value error, ')}"
                     f"{_units_of(key)}")
    return "\n".join(lines)


def _field_model(ann: Any) -> Any:
    """The section model behind a field annotation: the model itself, a dict's value model (the
    datasets), or the first model of a union (a dataset's source)."""
    import typing

    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    args = typing.get_args(ann)
    if typing.get_origin(ann) is dict and len(args) == 2:
        return _DictOf(args[1])
    models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
    return _UnionOf(models) if models else None


class _UnionOf:
    """A union of sections (a dataset's ``source``): the fields of all of them."""

    def __init__(self, models):
        self.model_fields = {k: f for m in models for k, f in m.model_fields.items()}


class _DictOf:
    """A dict of sections (``datasets``): any key, then the section's fields."""

    def __init__(self, value):
        self.value = value


def _walk(parts: list[str]) -> tuple[Any, Any]:
    """(the model holding the last part, its field or None) of a dotted key."""
    model: Any = Params
    field = None
    for i, part in enumerate(parts):
        if isinstance(model, _DictOf):
            model = _field_model(model.value)
            continue
        fields = getattr(model, "model_fields", {})
        if part not in fields:
            return model, None
        field = fields[part]
        if i < len(parts) - 1:
            model = _field_model(field.annotation)
            if model is None:
                return None, None
    return model, field


def _nearest_key(dotted: str) -> str:
    """`` (did you mean datasets.ocean.source.max_gap_s?)`` for an unknown key, from its section's keys."""
    import difflib

    parts = dotted.split(".")
    model, _ = _walk(parts[:-1] + ["\0"])
    if model is None or isinstance(model, _DictOf) or not hasattr(model, "model_fields"):
        return ""
    near = difflib.get_close_matches(parts[-1], list(model.model_fields), n=1, cutoff=0.5)
    return f" (did you mean {'.'.join(parts[:-1] + near[:1])}?)" if near else ""


def _units_of(dotted: str) -> str:
    _, field = _walk(dotted.split("."))
    extra = (field.json_schema_extra or {}) if field is not None else {}
    units = extra.get("units", "-") if isinstance(extra, dict) else "-"
    return f" [{units}]" if units != "-" else ""


class _UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (YAML says so; DVC refuses it)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def read_params_yaml(path: str | Path) -> dict:
    """A params or profile file as a mapping; ParamsError naming the file (and line) otherwise."""
    path = Path(path)
    try:
        raw = yaml.load(path.read_text(), Loader=_UniqueKeyLoader)  # noqa: S506  (a SafeLoader)
    except FileNotFoundError:
        raise ParamsError(f"{path}: no such params file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else f"{path}"
        what = getattr(exc, "problem", None) or str(exc)
        raise ParamsError(f"{where}: not valid YAML: {what}"[:300]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamsError(f"{path}: cannot read it: {exc}") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ParamsError(f"{path}: expected a mapping of sections at the top level, got {type(raw).__name__}")
    return raw


def load_params(path: str | Path = DEFAULT_PATH) -> Params:
    """Read and validate a params file; raise :class:`ParamsError` on any problem.

    Every section must be present: each is a DVC params dependency of its stages, and a section
    left out would silently run on defaults (a profile, a partial file, goes through
    :func:`leeway.profiles.apply_profile`).
    """
    path = Path(path)
    raw = read_params_yaml(path)
    if not raw:
        raise ParamsError(f"{path}: empty; expected every section of params.yaml (`leeway params show`)")
    try:
        params = Params.model_validate(raw)
    except ValidationError as exc:
        raise ParamsError(format_errors(path, exc)) from None
    missing = [k for k in Params.model_fields if k not in raw]
    if missing:
        raise ParamsError(f"{path}: missing sections {missing} (every section of params.yaml is required; "
                          "`leeway params show` lists them with their defaults)")
    return params


def check_paths(p: Params, path: str | Path = DEFAULT_PATH, dvc_yaml: str | Path = "dvc.yaml") -> None:
    """The input folders and files the params name exist, or a pipeline stage makes them (an output
    of ``dvc.yaml``): what the ingest stages would refuse, said first. Paths are relative to the
    working directory, where ``dvc repro`` runs the stages; without a ``dvc.yaml`` there only
    absolute paths are checked."""
    import yaml

    spec = Path(dvc_yaml)
    made = set()
    if spec.is_file():
        for stage in (yaml.safe_load(spec.read_text()) or {}).get("stages", {}).values():
            for out in stage.get("outs", []) or []:
                made.add(str(next(iter(out)) if isinstance(out, dict) else out).rstrip("/"))
    paths = []
    for name, d in p.datasets.items():
        paths += [(f"datasets.{name}.catalogue", d.catalogue), (f"datasets.{name}.source.raw_dir", d.source.raw_dir)]
    for key, value in paths:
        if value.rstrip("/") in made or not (spec.is_file() or Path(value).is_absolute()):
            continue
        if not Path(value).exists():
            raise ParamsError(f"{path}: {key} = {value!r}: no such file or folder (relative to {Path.cwd()}), and no "
                              f"stage of {dvc_yaml} writes it")


def params_hash(section: BaseModel | dict) -> str:
    """sha256 of the canonical JSON of a params section (the provenance of an artifact)."""
    data = section.model_dump(mode="json") if isinstance(section, BaseModel) else section
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def describe(model: type[BaseModel] = Params, prefix: str = "", instance: BaseModel | None = None
             ) -> list[tuple[str, str, str, str]]:
    """Rows (key, default, units, help) for every knob, for ``leeway params show`` (the datasets:
    every default dataset's knobs, under its name)."""
    instance = instance if instance is not None else model()
    rows = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        value = getattr(instance, name)
        if isinstance(value, BaseModel):
            rows.extend(describe(type(value), key + ".", value))
            continue
        if isinstance(value, dict) and value and all(isinstance(v, BaseModel) for v in value.values()):
            for k, v in value.items():
                rows.extend(describe(type(v), f"{key}.{k}.", v))
            continue
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        rows.append((key, repr(value), str(extra.get("units", "-")), field.description or ""))
    return rows
