"""Conventions every forecast output shares: longitudes in -180..180 and areas in km2 and NM2."""

from __future__ import annotations

import numpy as np

KM2_PER_NM2 = 1.852 ** 2


def wrap_lon(lon):
    """Longitudes in [-180, 180)."""
    return np.mod(np.asarray(lon, float) + 180.0, 360.0) - 180.0
