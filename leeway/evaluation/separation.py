"""Scores of the drifter forecasts at SAR horizons: separation and the Liu-Weisberg skill score.

* **separation** d_i: the geodesic (WGS84) distance in km between the forecast and the observed
  position at lead i, both taken from the segment's east/north frame back to latitude/longitude;
* **Liu-Weisberg skill** (Liu & Weisberg 2011, JGR 116, C09013) at lead n: s = sum_{i<=n} d_i /
  sum_{i<=n} l_i, l_i the length of the observed track from the origin to lead i; skill
  ss = max(0, 1 - s / n_tol) with n_tol = 1, per forecast, averaged over forecasts;
* **intervals**: :class:`leeway.evaluation.bootstrap.Bootstrap` over *tracks* (all forecasts of a
  resampled track go together: a track's forecasts share its weather and are not independent).
"""

from __future__ import annotations

import numpy as np
from pyproj import Geod

from leeway.geo import LocalFrame

GEOD = Geod(ellps="WGS84")


def to_lonlat(en: np.ndarray, seg: np.ndarray, lat0: np.ndarray, lon0: np.ndarray):
    """(..., 2) east/north metres of segment ``seg`` (per window, broadcast over the rest) -> lon, lat."""
    lon, lat = np.zeros(en.shape[:-1]), np.zeros(en.shape[:-1])
    for s in np.unique(seg):
        m = seg == s
        la, lo, _ = LocalFrame(float(lat0[s]), float(lon0[s])).to_geodetic(en[m][..., 0], en[m][..., 1])
        lat[m], lon[m] = la, lo
    return lon, lat


def separation_km(pred_en, truth_en, seg, lat0, lon0) -> np.ndarray:
    """(W, L) geodesic distance (km) between forecasts and truth (W, L, 2) of segment frames."""
    plon, plat = to_lonlat(pred_en, seg, lat0, lon0)
    tlon, tlat = to_lonlat(truth_en, seg, lat0, lon0)
    return GEOD.inv(plon, plat, tlon, tlat)[2] / 1e3


def path_length_km(origin_en, truth_en, seg, lat0, lon0) -> np.ndarray:
    """(W, L) length of the observed track from the origin to each lead (km)."""
    pts = np.concatenate([origin_en[:, None], truth_en], axis=1)
    lon, lat = to_lonlat(pts, seg, lat0, lon0)
    step = GEOD.inv(lon[:, :-1], lat[:, :-1], lon[:, 1:], lat[:, 1:])[2] / 1e3
    return np.cumsum(step, axis=1)


def liu_weisberg(sep_km: np.ndarray, path_km: np.ndarray, n_tol: float = 1.0) -> np.ndarray:
    """(W, L) skill score per forecast and lead (1 perfect, 0 no skill)."""
    s = np.cumsum(sep_km, axis=1) / np.maximum(np.cumsum(path_km, axis=1), 1e-9)
    return np.maximum(0.0, 1.0 - s / n_tol)
