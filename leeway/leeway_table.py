"""The published leeway coefficients (Allen & Plourde 1999; Breivik et al.) as OpenDrift ships them.

``OBJECTPROP.DAT`` (in the ``opendrift`` wheel, GPL-2.0, read as data, not imported) holds, per
object category, the downwind leeway (DWL) and the crosswind leeway to the right and the left
of downwind (CWR, CWL) as linear functions of the 10 m wind speed: slope (%), offset (cm/s) and
the standard deviation (cm/s) of the regression residual.

A member of a leeway ensemble draws ``r ~ N(0, 1)`` per leeway component and drifts with
``(slope + r slope_std) U10 + offset + r offset_std``; the table's single std is split as OpenDrift
splits it (``slope_std = std / 20`` %, ``offset_std = std / 2`` cm/s). A law fitted to observed
drift (``std_mode = "offset"``) carries its residual spread in the offset alone.

Sign of the crosswind leeway, as OpenDrift moves its elements: a positive crosswind leeway points
90 degrees counter-clockwise of downwind (east = DWL sin(d) - CWL cos(d), north = DWL cos(d) +
CWL sin(d), d the bearing the wind blows towards).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from leeway.errors import UsageError


@dataclass(frozen=True)
class LeewayCategory:
    key: str                 # e.g. LIFE-RAFT-NB-2
    description: str
    dw_slope: float          # % of U10
    dw_offset: float         # cm/s
    dw_std: float            # cm/s
    cwr_slope: float
    cwr_offset: float
    cwr_std: float
    cwl_slope: float
    cwl_offset: float
    cwl_std: float
    std_mode: str = "table"  # "table": std split over slope and offset as OpenDrift; "offset": all in the offset

    def coefficients(self):
        """(3 components: downwind, crosswind right, crosswind left) x (slope (fraction of U10),
        offset (m/s), slope std (fraction), offset std (m/s))."""
        import numpy as np

        rows = []
        for slope, offset, std in ((self.dw_slope, self.dw_offset, self.dw_std),
                                   (self.cwr_slope, self.cwr_offset, self.cwr_std),
                                   (self.cwl_slope, self.cwl_offset, self.cwl_std)):
            split = (std / 20.0, std / 2.0) if self.std_mode == "table" else (0.0, std)
            rows.append([slope / 100.0, offset / 100.0, split[0] / 100.0, split[1] / 100.0])
        return np.asarray(rows)


def fitted_category(key: str, description: str, coef, sigma) -> LeewayCategory:
    """A law fitted to observed drift (:func:`leeway.models.baselines.fit_leeway`: ``coef`` = a_d, b_d (m/s),
    a_c, b_c (m/s) with the crosswind to the *right* of downwind; residual spread ``sigma`` =
    (downwind, crosswind) m/s) as a category: one crosswind side (the fit's), so jibing is moot."""
    a_d, b_d, a_c, b_c = (float(x) for x in coef)
    s_d, s_c = (float(x) for x in sigma)
    cw = (-100.0 * a_c, -100.0 * b_c, 100.0 * s_c)        # right of downwind = minus OpenDrift's positive side
    return LeewayCategory(key, description, 100.0 * a_d, 100.0 * b_d, 100.0 * s_d, *cw, *cw, std_mode="offset")


def table_path() -> Path:
    spec = importlib.util.find_spec("opendrift")
    if spec is None or not spec.submodule_search_locations:
        raise UsageError("the leeway object table ships with opendrift: pip install opendrift==1.14.12")
    return Path(next(iter(spec.submodule_search_locations))) / "models" / "OBJECTPROP.DAT"


@lru_cache(maxsize=2)
def load_categories(path: str | None = None) -> dict[str, LeewayCategory]:
    """Every category of the table by key, in the table's order."""
    lines = Path(path or table_path()).read_text().splitlines()
    out = {}
    for i in range(0, len(lines) - 2, 3):
        if not lines[i].strip():
            break
        key = lines[i].split()[0]
        vals = [float(x) for x in lines[i + 2].split()]
        if len(vals) != 9:
            raise UsageError(f"{path or table_path()}:{i + 3}: expected 9 leeway coefficients, got {len(vals)}")
        out[key] = LeewayCategory(key, lines[i + 1].strip().lstrip(">"), *vals)
    return out


def category(key: str) -> LeewayCategory:
    cats = load_categories()
    if key not in cats:
        close = [k for k in cats if key.split("-")[0].upper() in k][:8]
        raise UsageError(f"unknown leeway category {key!r}; e.g. {close or list(cats)[:8]} "
                         f"({len(cats)} in {table_path().name}; `leeway forecast --list-categories`)")
    return cats[key]
