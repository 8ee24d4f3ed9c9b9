"""OpenDrift's Leeway as a baseline: each window's elements see that window's forcing (both modes)."""

import numpy as np
import pytest

pytest.importorskip("opendrift")


def test_each_window_drifts_downwind_with_its_own_forcing_and_the_modes_differ():
    from leeway.opendrift_leeway import category_names, leeway_forecasts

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
