"""Search-area calibration: the fitted spread recovers the spread that made the data, a calibrated
ensemble covers the truth at the nominal rate, and the members' mean is the leeway_fit forecast."""

import numpy as np
import pytest
import xarray as xr

from leeway.containment import area_m2, ellipses, inside, outline
from leeway.data.windows import FORCING_MODES, INTEGRANDS, TEST, TRAIN, integrands
from leeway.evaluation.calibration import ENSEMBLES, LEVELS, calibrate, draw, members, residual_spread
from leeway.leeway_table import category, fitted_category
from leeway.models.baselines import leeway_folds

TRUE = dict(coef=np.array([0.03, 0.02, 0.01, -0.005]), fix=0.3, sigma=(0.02, 0.015))


def synthetic_windows(n=600, leads=6, dt=5.0, seed=0) -> xr.Dataset:
    """Windows of a constant wind and current each, drift by the leeway law plus the member model's
    errors (fix error s0, leeway errors constant over the window), two folds of one category."""
    rng = np.random.default_rng(seed)
    wind = rng.normal(0, 6, (n, 2))
    cur = rng.normal(0, 0.1, (n, 2))
    tau = dt * np.arange(1, leads + 1)
    q = integrands(wind, cur)[:, None] * tau[None, :, None, None]           # (W, L, 5, 2)
    a_d, b_d, a_c, b_c = TRUE["coef"]
    drift = (q[:, :, 0] + a_d * q[:, :, 1] + b_d * q[:, :, 2] + a_c * q[:, :, 3] + b_c * q[:, :, 4])
    s_d, s_c = TRUE["sigma"]
    drift += rng.standard_normal((n, 1, 1)) * s_d * q[:, :, 2] + rng.standard_normal((n, 1, 1)) * s_c * q[:, :, 4]
    drift += TRUE["fix"] * rng.standard_normal((n, leads, 2))
    origin = rng.normal(0, 100, (n, 2))
    obj = np.arange(n) % 2
    role = np.stack([np.where(obj == k, TEST, TRAIN) for k in range(2)])
    fi = np.stack([q, q], axis=1)                                           # both modes: the forcing is known
    return xr.Dataset({"y_out": (("window", "lead", "xy"), drift), "origin": (("window", "xy"), origin),
                       "role": (("fold", "window"), role), "window_object": ("window", obj),
                       "forcing_integral": (("window", "mode", "lead", "integrand", "xy"), fi)},
                      coords={"lead": tau, "mode": list(FORCING_MODES), "integrand": list(INTEGRANDS),
                              "fold": ["a", "b"], "object": ["a", "b"]},
                      attrs={"inputs": "forecast"})


def test_residual_spread_recovers_the_spread_that_made_the_data():
    ds = synthetic_windows(n=4000)
    (c,), _, _ = zip(*[(x, None, None) for x in leeway_folds(ds)[0][:1]])
    q = ds.forcing_integral.values[:, 0]
    fit = ds.origin.values[:, None] * 0 + q[:, :, 0] + np.einsum("wltx,t->wlx", q[:, :, 1:], c)
    s = residual_spread(ds.y_out.values - fit, q[:, :, 2], q[:, :, 4])
    np.testing.assert_allclose(c, TRUE["coef"], atol=2e-3)
    np.testing.assert_allclose(s, [TRUE["fix"], *TRUE["sigma"]], rtol=0.08)


def test_the_fitted_ensembles_mean_is_the_fitted_forecast():
    ds = synthetic_windows(n=50)
    q = ds.forcing_integral.values[:, 0]
    law = fitted_category("fit", "", TRUE["coef"], (0.0, 0.0))
    coef = law.coefficients()
    x = members(ds.origin.values, q, coef, *draw(np.random.default_rng(1), 50, 8, coef))
    a_d, b_d, a_c, b_c = TRUE["coef"]
    expect = ds.origin.values[:, None] + q[:, :, 0] + a_d * q[:, :, 1] + b_d * q[:, :, 2] + a_c * q[:, :, 3] + b_c * q[:, :, 4]
    np.testing.assert_allclose(x, np.broadcast_to(expect[:, None], x.shape), atol=1e-9)


def test_areas_of_gaussian_and_bimodal_clouds_cover_new_draws_at_the_nominal_rate():
    import shapely

    rng = np.random.default_rng(2)
    side = lambda shape: np.where(rng.random(shape) < 0.5, -1.0, 1.0)[..., None] * np.array([4.0, 0.0])
    clouds = {"gaussian": (rng.normal(0, [3.0, 1.0], (2000, 100, 2)), rng.normal(0, [3.0, 1.0], (2000, 2))),
              "bimodal": (rng.normal(0, 1, (2000, 100, 2)) + side((2000, 100)), rng.normal(0, 1, (2000, 2)) + side((2000,)))}
    for name, (x, truth) in clouds.items():
        for q in LEVELS:
            region = ellipses(x, q)
            hit = inside(region, truth).mean()
            assert abs(hit - q) < 0.03, (name, q, hit)
    # the outline is the ellipse: its polygon area and orientation
    region = ellipses(clouds["gaussian"][0][:5], 0.9)
    poly = shapely.polygons(outline(region))
    np.testing.assert_allclose(shapely.area(poly), area_m2(region), rtol=2e-3)
    assert all(shapely.Polygon(p).exterior.is_ccw for p in outline(region))
    with pytest.raises(ValueError, match="not in"):
        ellipses(clouds["gaussian"][0][:1], 1.5)


def test_a_calibrated_ensemble_covers_the_held_out_truth_and_a_spreadless_one_does_not():
    ds = synthetic_windows(n=600)
    r = calibrate(ds, np.array([0, 0]), [category("LIFE-RAFT-NB-2")], m=100, seed=3)
    cov = r["hits"] / r["count"]
    fit = list(ENSEMBLES).index("leeway_fit")
    for v, q in enumerate(LEVELS):
        assert abs(cov[fit, 0, v].mean() - q) < 0.08, (q, cov[fit, 0, v])
    np.testing.assert_allclose(r["sigma"][0, 0], [TRUE["fix"], *TRUE["sigma"]], rtol=0.2)
    # the same law with no spread: the areas shrink to nothing and hold (almost) no truth
    ds0 = ds.copy()
    r0 = calibrate(ds0, np.array([0, 0]), [fitted_category("x", "", TRUE["coef"], (0.0, 0.0))], m=100, seed=3)
    table = list(ENSEMBLES).index("leeway_table")
    assert (r0["hits"] / r0["count"])[table].max() < 0.05
