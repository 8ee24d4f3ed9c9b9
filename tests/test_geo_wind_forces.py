import numpy as np
import pytest
from pyproj import Geod

from leeway.drag import drag, lift, submersion_rate
from leeway.geo import LocalFrame, bearing_to_vector, vector_to_bearing
from leeway.wind import power_law

DOCK = LocalFrame(33.1130767, -96.9735092, 159.0)


@pytest.mark.parametrize("azimuth", [0.0, 37.0, 90.0, 145.0, 222.0, 300.0])
def test_enu_distance_matches_geodesic_over_1km(azimuth):
    # Geod measures on the ellipsoid (h = 0); at the lake's 159 m the same fixes are
    # 159 m / 6371 km = 2.5 cm per km further apart, so compare on the ellipsoid.
    frame = LocalFrame(DOCK.lat_deg, DOCK.lon_deg, 0.0)
    geod = Geod(ellps="WGS84")
    lon2, lat2, _ = geod.fwd(DOCK.lon_deg, DOCK.lat_deg, azimuth, 1000.0)
    e, n, _ = frame.to_enu(lat2, lon2)
    assert abs(np.hypot(e, n) - 1000.0) < 0.01
    # and the bearing in the plane is the geodesic azimuth
    assert abs(np.rad2deg(np.arctan2(e, n)) % 360 - azimuth % 360) < 1e-3


def test_enu_roundtrip_and_origin():
    e, n, u = DOCK.to_enu(DOCK.lat_deg, DOCK.lon_deg)
    assert abs(e) < 1e-6 and abs(n) < 1e-6 and abs(u) < 1e-6
    lat, lon, _ = DOCK.to_geodetic(np.array([120.0, -333.3]), np.array([-45.0, 250.0]))
    e2, n2, _ = DOCK.to_enu(lat, lon)
    np.testing.assert_allclose(e2, [120.0, -333.3], atol=1e-4)
    np.testing.assert_allclose(n2, [-45.0, 250.0], atol=1e-4)


def test_power_law_eq1():
    assert power_law(1.0, 2.0066, 10.0, 0.10) == pytest.approx((10 / 2.0066) ** 0.1)
    assert power_law(1.0, 2.0066, 10.0, 0.10) == pytest.approx(1.17423, abs=1e-5)
    assert power_law(2.5, 10.0, 10.0, 0.3) == pytest.approx(2.5)
    with pytest.raises(ValueError):
        power_law(1.0, 0.0)


def test_bearings():
    e, n = bearing_to_vector(2.0, 90.0)
    assert e == pytest.approx(2.0) and n == pytest.approx(0.0, abs=1e-12)
    s, b = vector_to_bearing(-1.0, -1.0)
    assert s == pytest.approx(np.sqrt(2)) and b == pytest.approx(225.0)


def test_drag_and_lift_hand_computed():
    # relative flow 3 m/s east, 4 m/s north: |v| = 5
    dx, dy = drag(1025.0, 0.8, 0.5, 3.0, 4.0)
    k = 0.5 * 1025.0 * 0.8 * 0.5 * 5.0
    assert (dx, dy) == (pytest.approx(3 * k), pytest.approx(4 * k))
    lx, ly = lift(1025.0, 0.8, 0.5, 3.0, 4.0)
    assert (lx, ly) == (pytest.approx(-4 * k), pytest.approx(3 * k))
    assert lx * 3.0 + ly * 4.0 == pytest.approx(0.0)  # perpendicular to the flow
    assert np.hypot(dx, dy) == pytest.approx(0.5 * 1025 * 0.8 * 0.5 * 25)
    assert submersion_rate(1.0, 9.0) == pytest.approx(0.1)
