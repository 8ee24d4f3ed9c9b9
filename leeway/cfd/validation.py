"""Published values for the flow past a circular cylinder (validation of the solver)."""

from __future__ import annotations

# (Re) -> {quantity: (low, high, source)}
LITERATURE = {
    20.0: {"cd_mean": (2.05, 2.09, "Dennis & Chang (1970) 2.05; Tritton (1959) 2.09")},
    40.0: {"cd_mean": (1.52, 1.57, "Dennis & Chang (1970) 1.52; Tritton (1959) 1.57")},
    100.0: {"cd_mean": (1.32, 1.35, "Park et al. (1998) 1.33; Liu et al. (1998) 1.35"),
            "strouhal": (0.164, 0.165, "Williamson (1996) 0.164; Park et al. (1998) 0.165"),
            "cl_amplitude": (0.33, 0.34, "Park et al. (1998) 0.33; Liu et al. (1998) 0.34")},
    150.0: {"cd_mean": (1.32, 1.34, "Inoue & Hatakeyama (2002) 1.32; Cagnone et al. (2013) 1.34"),
            "strouhal": (0.18, 0.185, "Williamson (1996) 0.183; Inoue & Hatakeyama (2002) 0.183")},
}

# the bands the default profile must meet (issue: Cd within 5 % at Re 40 and 100, St at Re 100)
REQUIRED = {(40.0, "cd_mean"): 0.05, (100.0, "cd_mean"): 0.05, (100.0, "strouhal"): 0.05}


def relative_error(value: float, low: float, high: float) -> float:
    """Distance from the published band relative to its nearest edge (0 inside the band)."""
    if value < low:
        return (value - low) / low
    if value > high:
        return (value - high) / high
    return 0.0
