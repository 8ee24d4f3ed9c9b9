"""Grid-convergence study: observed order and Richardson extrapolation (Roache 1998, Celik et al. 2008).

Three solutions f1 (finest), f2, f3 (coarsest) on meshes refined by a constant ratio r give the
observed order p = ln((f3 - f2) / (f2 - f1)) / ln r, the extrapolated value
f_ext = f1 + (f1 - f2) / (r^p - 1) and the fine-grid convergence index GCI = 1.25 |e21| / (r^p - 1).
Oscillatory convergence (the two differences of opposite sign) has no observed order: the formal
order of the scheme is used instead and the row says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Richardson:
    values: tuple[float, ...]     # coarsest ... finest
    ratio: float
    order: float                  # observed (or formal when not monotone)
    monotone: bool
    extrapolated: float
    gci_fine: float               # relative

    def error_of(self, value: float) -> float:
        """Relative discretisation error of ``value`` (a solution on one of the meshes)."""
        return (value - self.extrapolated) / self.extrapolated


def richardson(values, ratio: float, formal_order: float = 2.0, max_order: float = 4.0) -> Richardson:
    """From the solutions on the three finest meshes of ``values`` (coarsest first)."""
    if len(values) < 3:
        raise ValueError(f"a grid study needs three meshes, got {len(values)}")
    f3, f2, f1 = (float(v) for v in values[-3:])
    e32, e21 = f3 - f2, f2 - f1
    monotone = e32 * e21 > 0 and e21 != 0
    p = math.log(e32 / e21) / math.log(ratio) if monotone else formal_order
    p = min(max(p, 0.5), max_order) if monotone else p
    rp = ratio ** p - 1.0
    ext = f1 + (f1 - f2) / rp
    gci = 1.25 * abs((f1 - f2) / f1) / rp if f1 else math.nan
    return Richardson(tuple(float(v) for v in values), ratio, p, monotone, ext, gci)
