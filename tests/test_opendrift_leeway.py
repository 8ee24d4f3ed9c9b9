"""OpenDrift's Leeway as a baseline: each window's elements see that window's forcing (both modes)."""

import numpy as np
import pytest

pytest.importorskip("opendrift")


def test_each_window_drifts_downwind_with_its_own_forcing_and_the_modes_differ():
    from leeway.models.opendrift_leeway import category_names, leeway_forecasts

    assert "LIFE-RAFT-NB-2" in category_names()
    W, L = 3, 5
    forcing = np.zeros((W, 2, L, 4))
    forcing[0, :, :, 0] = 5.0                     # window 0: 5 m/s wind towards the east
    forcing[1, :, :, 1] = 5.0                     # window 1: towards the north
    forcing[2, :, :, 0] = 5.0                     # window 2: window 0's wind, plus 0.2 m/s current north
    forcing[2, :, :, 3] = 0.2
    forcing[0, 0, 2:, 0] = 10.0                   # hindcast: window 0's wind doubles after 2 steps
    origin = np.array([[10.0, 20.0], [0.0, 0.0], [-5.0, 3.0]])
    out = leeway_forecasts(origin, np.array([5.0, 5.0, 13.0]), forcing, ["LIFE-RAFT-NB-2"] * W,
                           np.arange(1, L + 1) * 2.0, 2.0, members=4, seed=1)
    assert out.shape == (2, W, L, 2) and np.isfinite(out).all()
    d = out - origin[None, :, None]
    assert (d[1, 0, -1, 0] > 0.3) and abs(d[1, 0, -1, 1]) < 0.5 * d[1, 0, -1, 0]    # downwind: east
    assert (d[1, 1, -1, 1] > 0.3) and abs(d[1, 1, -1, 0]) < 0.5 * d[1, 1, -1, 1]    # downwind: north
    tau = 2.0 * L
    # the current carries window 2 north (crosswind leeway of the few members scatters it +-0.3 m)
    assert abs(d[1, 2, -1, 1] - 0.2 * tau) < 0.6 and abs(d[1, 0, -1, 1]) < 0.6
    assert d[0, 0, -1, 0] > 1.15 * d[1, 0, -1, 0]          # hindcast saw the stronger wind, persistence did not
    np.testing.assert_allclose(d[0, 1], d[1, 1])           # window 1's forcing is the same in both modes


def test_a_dataset_of_more_windows_than_sites_on_the_globe_runs_with_sites_reused_per_run():
    """6,000 windows at the drifter set's 2-degree spacing (2,400 sites fit on the globe): each run
    reuses the sites, windows of another phase on the t_h grid (fixes at :32) run apart, and every
    window still drifts with its own current."""
    from leeway.models.opendrift_leeway import leeway_forecasts

    W, L, t_h = 6000, 2, 3600.0
    i = np.arange(W)
    origin_t = 86400.0 * 20000 + 3600.0 * (i % 3) + np.where(i % 5 == 0, 1920.0, 0.0)
    speed = 0.5 + 0.5 * (i % 7)                                  # 0.5 .. 3.5 m/s east, per window
    forcing = np.zeros((W, 1, L, 4))
    forcing[:, :, :, 2] = speed[:, None, None]
    origin = np.stack([i * 10.0, -i * 5.0], axis=1)
    out = leeway_forecasts(origin, origin_t, forcing, ["PIW-1"] * W, np.arange(1, L + 1) * t_h, t_h, members=2,
                           seed=3, spacing_deg=2.0, row=60)
    assert out.shape == (1, W, L, 2) and np.isfinite(out).all()
    east = out[0, :, -1, 0] - origin[:, 0]
    # no wind: the current and the category's leeway offsets (their random part up to ~0.13 m/s for
    # a mean of 2 elements) carry each window; another window's current would be >= 0.5 m/s off
    np.testing.assert_allclose(east, speed * L * t_h, atol=0.2 * L * t_h)


def test_one_virtual_clock_gives_the_forecasts_of_the_origin_times_and_an_escaped_window_runs_again(caplog):
    """Windows at scattered origin times (each its own phase on the t_h grid) on one virtual clock
    (one run per mode) forecast as when each is seeded at its own time (one run per phase); a window
    whose current takes it out of its 0.01-degree site's cell is found and run again at 0.02 degrees,
    its drift the current's."""
    import logging

    from leeway.models.opendrift_leeway import leeway_forecasts

    W, L, t_h = 30, 5, 60.0
    rng = np.random.default_rng(0)
    origin_t = 1e6 + 60.0 * np.arange(W) + 7.0 * (np.arange(W) % 5)   # 5 phases on the 60 s grid
    forcing = np.zeros((W, 2, L, 4))
    forcing[:, :, :, 0] = rng.uniform(2, 8, W)[:, None, None]     # wind east
    forcing[:, :, :, 3] = rng.uniform(-0.3, 0.3, W)[:, None, None]
    forcing[7, :, :, 2] = 3.0                                    # window 7: 3 m/s east, 900 m in 300 s
    origin = rng.normal(0, 100, (W, 2))
    lead = np.arange(1, L + 1) * t_h
    with caplog.at_level(logging.INFO, logger="leeway"):
        common = leeway_forecasts(origin, origin_t, forcing, ["LIFE-RAFT-NB-2"] * W, lead, t_h, members=40, seed=2)
    assert "1 of 30 windows drifted out of their 0.01-degree site; run again at 0.02 degrees" in caplog.text
    own = leeway_forecasts(origin, origin_t, forcing, ["LIFE-RAFT-NB-2"] * W, lead, t_h, members=40, seed=2,
                           clock="origin")
    d_c, d_o = common - origin[None, :, None], own - origin[None, :, None]
    others = np.delete(d_c[0, :, -1, 0], 7)                       # the wind's leeway alone: 20-100 m east
    assert 900.0 + 0.5 * others.min() < d_c[0, 7, -1, 0] < 900.0 + 1.5 * others.max()
    # the same forecasts up to the 40 members' random leeway (~10 m here), with no bias between the clocks
    gap = np.hypot(*(d_c - d_o).transpose(3, 0, 1, 2))[..., -1]
    assert np.median(gap) < 0.3 * np.median(others) and abs(np.mean((d_c - d_o)[..., -1, 0])) < 3.0, \
        (np.median(gap), np.median(others), np.mean((d_c - d_o)[..., -1, 0]))
