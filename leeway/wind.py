"""Wind at a reference height (paper Eq. 1)."""

from __future__ import annotations

import numpy as np


def power_law(v_ref, z_ref_m: float, z_m: float = 10.0, beta: float = 0.10):
    """Eq. (1): v_a = v_ref (z / z_ref)^beta; beta = 0.10 for open water, near-neutral."""
    if z_ref_m <= 0 or z_m <= 0:
        raise ValueError(f"heights must be positive, got z_ref={z_ref_m}, z={z_m}")
    return np.asarray(v_ref) * (z_m / z_ref_m) ** beta
