"""The wind sea and the wind-driven current the simulators hide from the forecaster (issue 36, item 4):
the SPM growth curves, the Stokes drift over a draft and the damped slab, each against its closed form."""

from __future__ import annotations

import numpy as np
import pytest

from leeway.data import sea_state as ss
from leeway.data.drifters.simulate import wind_driven


def test_a_steady_wind_grows_the_sea_along_the_duration_limited_curve_to_full_development():
    u10, dt = 10.0, 60.0
    ua = float(ss.adjusted_wind(u10))
    assert ua == pytest.approx(0.71 * 10 ** 1.23)
    hs, tp = ss.grow(np.full(3000, u10), dt, 1e7)
    t = np.arange(3000) * dt
    # from calm: g H / U_A^2 = 1.6e-3 (g t / (68.8 U_A))^(3/4) until full development (g H / U_A^2 = 0.2433)
    closed = np.minimum(1.6e-3 * (ss.G * t / (68.8 * ua)) ** 0.75, 0.2433) * ua ** 2 / ss.G
    np.testing.assert_allclose(hs, closed, rtol=1e-9, atol=1e-12)
    assert hs[-1] == pytest.approx(0.2433 * ua ** 2 / ss.G) and tp[-1] == pytest.approx(8.134 * ua / ss.G, rel=1e-3)
    # the step does not change the sea (the equivalent duration is exact for a steady wind)
    coarse, _ = ss.grow(np.full(300, u10), 600.0, 1e7)
    np.testing.assert_allclose(coarse, hs[::10], rtol=1e-9)


def test_a_short_fetch_caps_the_sea_and_a_falling_wind_takes_its_own_limit():
    hs, _ = ss.grow(np.full(5000, 2.0), 10.0, 3000.0)
    ua = float(ss.adjusted_wind(2.0))
    assert hs[-1] == pytest.approx(1.6e-3 * np.sqrt(ss.G * 3000.0 / ua ** 2) * ua ** 2 / ss.G)
    wind = np.r_[np.full(3000, 8.0), np.full(10, 3.0)]
    hs, _ = ss.grow(wind, 60.0, 1e7)
    ua3 = float(ss.adjusted_wind(3.0))
    assert hs[-1] == pytest.approx(0.2433 * ua3 ** 2 / ss.G)       # 3 m/s cannot hold the 8 m/s sea
    # a rising wind: the sea keeps its height and grows on under the new wind (it lags the wind)
    wind = np.r_[np.full(100, 4.0), np.full(100, 12.0)]
    hs, _ = ss.grow(wind, 600.0, 1e7)
    assert hs[100] == pytest.approx(hs[99] * 1.0, rel=0.05) and hs[150] > hs[101] > hs[100]


def test_stokes_drift_of_the_deep_water_wave_of_the_seas_energy_and_its_mean_over_a_draft():
    hs, tp = 2.0, 8.0
    omega = 2 * np.pi / tp
    a = hs / (2 * np.sqrt(2))
    assert ss.stokes_drift(hs, tp) == pytest.approx(omega * (omega ** 2 / ss.G) * a ** 2)
    # in the SPM scaling the peak wave's surface drift is 0.34 % of U_A at every stage of growth
    for x in (100.0, 5000.0, ss.X_FULL):
        h, t = ss.height_period(x, 12.0)
        assert ss.stokes_drift(h, t) == pytest.approx(0.0034 * 12.0, rel=0.01)
    k, d = 0.5, 0.8
    assert ss.depth_mean(k, d, 2.0) == pytest.approx((1 - np.exp(-2 * k * d)) / (2 * k * d))
    assert ss.depth_mean(k, 0.0, 2.0) == 1.0 and ss.depth_mean(k, 10.0, 2.0) < 0.11


def test_the_slab_rings_clockwise_at_the_inertial_frequency_after_a_change_of_wind_and_decays():
    f, dt, days = 1.0e-4, 300.0, 4.0
    n = 2000
    forcing = np.zeros((n, 2))
    forcing[1:] = [0.1, 0.0]                      # the steady state jumps at the first step
    z = wind_driven(forcing, dt, f, days)
    r = 1 / (days * 86400.0)
    decay = np.exp(-(r + 1j * f) * dt)
    # Z_n = Z_ss + (Z_1 - Z_ss) exp(-(r + i f)(n - 1) dt); the first step sees the jump's mean, 0.05
    zz = 0.1 + (0.05 * (1 - decay) - 0.1) * np.exp(-(r + 1j * f) * np.arange(n - 1) * dt)
    zc = z[1:, 0] + 1j * z[1:, 1]
    np.testing.assert_allclose(zc, zz, rtol=0, atol=1e-12)
    ring = zc - 0.1                               # clockwise (north: f > 0) and decaying at r
    assert np.all(np.diff(np.unwrap(np.angle(ring)))[:100] < 0)
    assert abs(ring[-1]) / abs(ring[0]) == pytest.approx(np.exp(-r * (n - 2) * dt))
    assert np.array_equal(wind_driven(forcing, dt, f, None), forcing)
    steady = np.tile([0.03, -0.02], (50, 1))
    np.testing.assert_allclose(wind_driven(steady, dt, f, days), steady, atol=1e-15)


def test_the_ocean_objects_drift_with_the_stokes_drift_over_their_draft_and_the_files_carry_wind_and_current_only():
    from leeway.data.catalogue import load_catalogue
    from leeway.data.drifters.simulate import epoch_seconds, simulate_track, track_file, track_streams
    from leeway.params import Ocean

    t = load_catalogue("data/ocean/catalogue.yaml", "catalogue")[0]
    runs = {}
    for stokes in (True, False):
        oc = Ocean(duration_h=24.0, outage_probability=0.0, stokes_drift=stokes)
        rng, water = track_streams(3, 0, 0, 0)
        runs[stokes] = simulate_track(rng, t, (1.0, 1.0, 0.1, 0.5), oc, epoch_seconds(oc.start_utc), water)
    truth, fixes = runs[True]
    speed = np.linalg.norm(truth["wind"], axis=1)
    s = truth["stokes"]
    # along the wind, 0.34 % of U_A at most (the surface value; the draft takes a little off)
    np.testing.assert_allclose(s[:, 0] * truth["wind"][:, 1] - s[:, 1] * truth["wind"][:, 0], 0, atol=1e-12)
    assert (np.linalg.norm(s, axis=1) <= 0.0035 * ss.adjusted_wind(speed)).all()
    assert (np.linalg.norm(s, axis=1) > 0.002 * ss.adjusted_wind(speed)).all()
    assert not runs[False][0]["stokes"].any()
    np.testing.assert_allclose(truth["velocity"], truth["current"] + s + truth["leeway"], atol=1e-12)
    assert set(track_file(fixes, t.id, "x").data_vars) == {"lat", "lon", "u10", "v10", "uo", "vo", "trajectory"}
