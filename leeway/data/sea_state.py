"""The wind sea that the simulators' objects feel and the forecaster is never handed.

Two effects of real drift that the physics baselines omit and a forecaster could learn from the
wind's history (issue 36, item 4; sources and magnitudes in docs/data.md):

* **a sea state that lags the wind.**  The wind sea grows with the wind's duration and fetch by the
  deep-water growth curves of the Shore Protection Manual (SPM 1984, eqs. 3-33 to 3-36), in the
  adjusted wind speed ``U_A = 0.71 U10^1.23`` (eq. 3-28):

      g H / U_A^2 = 1.6e-3 X^(1/2),   g T / U_A = 0.2857 X^(1/3),   g t / U_A = 68.8 X^(2/3),
      X = g F / U_A^2,   capped at full development  g H / U_A^2 = 0.2433 (X = 23,123),

  with a wind that changes integrated by the equivalent-duration method (the sea keeps its height
  when the wind changes and goes on growing under the new wind; a sea above the new wind's limit
  takes that limit at once: a wind sea that outruns its wind is swell and leaves the local budget).
  At 10 m/s it takes ~19 h to develop fully (H = 3.6 m, T = 10 s); on a 3 km lake fetch at 2 m/s,
  ~1.5 h: longer than a 25-min session, so the chop there is still growing.
* **its Stokes drift**, the surface drift of a deep-water wave of the sea's energy
  (amplitude ``a = H / (2 sqrt 2)``, so ``a^2 / 2 = H^2 / 16``): ``u_s = omega k a^2 = omega^3 H^2 / (8 g)``
  at the peak frequency, along the wind.  At full development it is 0.3-0.4 % of U10 (0.041 m/s at
  10 m/s), below the 0.6-1.3 % that Ardhuin et al. (2009, JPO 39, 2820) computed from full spectra
  (the spectrum's tail, which this one-frequency sea lacks, carries the rest): a conservative
  magnitude, not a tuned one.
"""

from __future__ import annotations

import numpy as np

G = 9.80665
X_FULL = (0.2433 / 1.6e-3) ** 2          # the dimensionless fetch of a fully developed sea


def adjusted_wind(u10):
    """SPM's adjusted wind speed U_A = 0.71 U10^1.23 (m/s), kept above 0.1 m/s (a calm grows nothing)."""
    return np.maximum(0.71 * np.maximum(np.asarray(u10, float), 0.0) ** 1.23, 0.1)


def height_period(x, ua):
    """Significant height (m) and peak period (s) of a sea of dimensionless fetch ``x`` under ``U_A``."""
    return 1.6e-3 * np.sqrt(x) * ua ** 2 / G, 0.2857 * np.cbrt(x) * ua / G


def limit(ua, fetch_m):
    """The dimensionless fetch a sea reaches under ``U_A`` with unlimited duration: fetch- or fully developed."""
    return np.minimum(G * fetch_m / ua ** 2, X_FULL)


def grow(u10: np.ndarray, dt_s: float, fetch_m: float, x0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Height and period (m, s) of the wind sea along a 10 m wind speed series ``u10`` (every ``dt_s``),
    from a sea of dimensionless fetch ``x0`` under ``u10[0]`` (0: calm).  Sample i is the sea at the
    start of step i (the step from i to i + 1 grows it under ``u10[i]``)."""
    ua = adjusted_wind(u10)
    cap = limit(ua, fetch_m)
    hs = np.empty(len(ua))
    x = min(float(x0), float(cap[0]))
    h = float(height_period(x, ua[0])[0])
    for i in range(len(ua)):
        # the same height under this step's wind, as a dimensionless fetch (equivalent duration), capped
        x = min((G * h / (1.6e-3 * ua[i] ** 2)) ** 2, cap[i])
        hs[i] = h = float(height_period(x, ua[i])[0])
        tau = 68.8 * x ** (2.0 / 3.0) + G * dt_s / ua[i]
        h = float(height_period(min((tau / 68.8) ** 1.5, cap[i]), ua[i])[0])
    # the period that belongs to each height under its wind
    x = (G * hs / (1.6e-3 * ua ** 2)) ** 2
    return hs, height_period(x, ua)[1]


def spun_up(u10_before: float, duration_s: float, fetch_m: float) -> float:
    """The dimensionless fetch of a sea grown from calm by a steady ``u10_before`` for ``duration_s``."""
    ua = float(adjusted_wind(u10_before))
    return float(min((G * duration_s / ua / 68.8) ** 1.5, limit(ua, fetch_m)))


def stokes_drift(hs, tp):
    """Surface Stokes drift (m/s) of a deep-water sea of significant height ``hs`` and peak period ``tp``."""
    omega = 2 * np.pi / np.asarray(tp, float)
    return omega ** 3 * np.asarray(hs, float) ** 2 / (8 * G)


def depth_mean(k, draft_m, e_folding: float):
    """The mean of ``exp(e_folding k z)`` over ``-draft <= z <= 0``: what an object of that draft feels of a
    deep-water wave's surface value (``e_folding`` 1: the orbital velocity; 2: the Stokes drift)."""
    q = e_folding * np.asarray(k, float) * np.asarray(draft_m, float)
    return np.where(q > 1e-9, -np.expm1(-q) / np.maximum(q, 1e-300), 1.0)
