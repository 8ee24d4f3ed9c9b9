"""simulate_experiment -> raw logs -> ingest recovers the simulator's truth within instrument noise."""

import numpy as np
import pytest
import xarray as xr

from leeway.data.lake.ingest import ingest
from leeway.data.lake.instruments import write_raw_logs
from leeway.data.lake.simulate import simulate
from leeway.data.readers.lake_logs import FT_TO_M, parse_utc, read_nmea_track, rmc_sentence


@pytest.fixture(scope="module")
def recovered(lake, short_params, objects):
    """(the ingest's observations contract, the same as a time x object view, the truth at its times)."""
    raw, truth = lake
    p = short_params
    obs = ingest(raw, objects, p.site, p.instruments, p.ingest)
    edges = np.concatenate([[0], np.cumsum(obs.rowSize.values)])
    rows = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
    t = obs.time.values[rows[0]]
    col = lambda v: (("time", "object"), np.stack([obs[v].values[r] for r in rows], axis=1))
    view = xr.Dataset({"wind_east_mps": ("time", obs.wind_east_mps.values[rows[0]]),
                       "wind_north_mps": ("time", obs.wind_north_mps.values[rows[0]]),
                       "current_east_mps": ("time", obs.current_east_mps.values[rows[0]]),
                       "current_north_mps": ("time", obs.current_north_mps.values[rows[0]]),
                       "drift_east_m": col("east_m"), "drift_north_m": col("north_m")},
                      coords={"time": t - t[0], "object": [str(x) for x in obs.object_type.values]})
    offset = parse_utc(obs.attrs["start_utc"]) - parse_utc(p.experiment.start_utc)
    return obs, view, truth.sel(time=view.time.values + offset)


def test_observations_layout(recovered, objects):
    """The contract: CF trajectories (one per object, all on one grid here), rowSize, CF time."""
    obs, view, _ = recovered
    assert obs.attrs["featureType"] == "trajectory" and obs.attrs["Conventions"] == "CF-1.11"
    assert list(obs.object_type.values) == [o.id for o in objects] == list(obs.trajectory_id.values)
    assert obs.rowSize.attrs["sample_dimension"] == "obs" and int(obs.rowSize.sum()) == obs.sizes["obs"]
    assert len(set(obs.rowSize.values.tolist())) == 1 and np.all(np.diff(view.time.values) == 1.0)
    assert obs.time.attrs["units"] == "seconds since 1970-01-01T00:00:00Z"
    assert np.allclose(obs.origin_lat.values, obs.attrs["origin_lat_deg"])
    assert set(np.unique(obs.real_fix.values)) <= {0, 1} and obs.real_fix.values.mean() > 0.99
    for name in obs.variables:
        assert {"units", "long_name"} <= set(obs[name].attrs), name


def test_wind_recovered_within_adc_resolution(recovered, short_params):
    _, obs, truth = recovered
    p = short_params
    lsb_speed = p.instruments.wind_speed_full_scale_mps / (2 ** p.experiment.adc_bits - 1)
    tol = 0.5 * lsb_speed * (10 / 2.0066) ** 0.1 + 0.01  # half an ADC step at 10 m, + direction step
    for comp in ("east", "north"):
        err = obs[f"wind_{comp}_mps"].values - truth[f"wind10_{comp}_mps"].values
        assert np.abs(err).max() < tol, comp
        assert abs(err.mean()) < 0.02


def test_current_recovered_within_probe_noise(recovered, short_params):
    _, obs, truth = recovered
    p = short_params.experiment
    speed_tol = 0.5 * p.probe_speed_resolution_ftps * FT_TO_M
    dir_tol = np.deg2rad(4 * p.probe_direction_sigma_deg) * p.current_speed_max_mps
    for comp in ("east", "north"):
        err = obs[f"current_{comp}_mps"].values - truth[f"current_{comp}_mps"].values
        assert np.abs(err).max() < speed_tol + dir_tol + 0.005, comp
        assert np.sqrt(np.mean(err ** 2)) < 0.02


def test_positions_recovered_within_gps_noise(recovered, short_params):
    _, obs, truth = recovered
    e = short_params.experiment
    sigma = np.hypot(e.gps_sigma_m, e.gps_white_sigma_m)
    for comp in ("east", "north"):
        err = obs[f"drift_{comp}_m"].values - truth[f"{comp}_m"].values
        assert np.sqrt(np.mean(err ** 2)) < 2.0 * sigma, comp
        assert np.abs(err).max() < 6 * sigma
    # the objects did move, much further than the noise
    moved = np.hypot(truth.east_m[-1] - truth.east_m[0], truth.north_m[-1] - truth.north_m[0])
    assert float(moved.min()) > 15 * sigma


def test_forcing_in_paper_ranges(lake, short_params):
    _, truth = lake
    e = short_params.experiment
    assert truth.wind_ref_speed_mps.min() >= e.wind_speed_min_mps - 1e-9
    assert truth.wind_ref_speed_mps.max() <= e.wind_speed_max_mps + 1e-9
    cur = np.hypot(truth.current_east_mps, truth.current_north_mps)
    assert cur.min() >= e.current_speed_min_mps - 1e-9 and cur.max() <= e.current_speed_max_mps + 1e-9


def test_light_windage_objects_drift_faster(lake, objects):
    """Physics sanity: inflatables (A_w = 10 % A_a) sail faster than 3-D printed hulls (25 %)."""
    _, truth = lake
    speed = np.hypot(truth.vel_east_mps, truth.vel_north_mps).mean("time").values
    kinds = np.array([o.kind for o in objects])
    assert speed[kinds == "inflatable"].min() > speed[kinds == "rigid"].max() * 0.9


def test_same_seed_same_logs_other_seed_other_logs(tmp_path, short_params, objects):
    p = short_params
    outs = []
    for seed, name in ((p.seed, "a"), (p.seed, "b"), (p.seed + 1, "c")):
        d = tmp_path / name
        d.mkdir()
        run = simulate(p.experiment, p.instruments, objects, seed)
        write_raw_logs(run, objects, p.site, p.experiment, p.instruments, seed, d)
        outs.append({f.name: f.read_bytes() for f in d.iterdir()})
    assert outs[0] == outs[1]
    assert outs[0]["wind.csv"] != outs[2]["wind.csv"]


def test_rmc_roundtrip(tmp_path):
    path = tmp_path / "gps_x.nmea"
    lat, lon = 33.1130767, -96.9735092
    path.write_text(rmc_sentence(1718467200.0, lat, lon) + "\r\n"
                    + rmc_sentence(1718467201.0, -lat, -lon) + "\r\n")
    tr = read_nmea_track(path)
    np.testing.assert_allclose(tr.lat_deg, [lat, -lat], atol=1e-9)
    np.testing.assert_allclose(tr.lon_deg, [lon, -lon], atol=1e-9)
    np.testing.assert_allclose(np.diff(tr.time), [1.0])
