"""The published leeway coefficients (Allen & Plourde 1999; Breivik et al.) as OpenDrift ships them.

``OBJECTPROP.DAT`` (in the ``opendrift`` wheel, GPL-2.0, read as data, not imported) holds, per
object category, the downwind leeway (DWL) and the crosswind leeway to the right and the left
of downwind (CWR, CWL) as linear functions of the 10 m wind speed: slope (%), offset (cm/s) and
the standard deviation (cm/s) of the regression residual.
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
