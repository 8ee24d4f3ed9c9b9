"""Air and water drag and lift on a floating object (paper §II-C, Eqs. drag:fa, dragforceA, lift:fa).

Sign convention (the paper's equations leave it implicit): the relative velocity is
``v_rel = v_fluid - v_object`` (the paper's ``ṽ_i = v_i - v``), and the returned forces
are the forces *on the object*:

* drag  ``D = +1/2 rho C_D A |v_rel| v_rel``  -- along the relative flow, so wind pulls
  the object downwind and water resists motion through it.  The paper's leading minus
  sign corresponds to writing the same force with the object's velocity relative to the
  fluid, ``-(v_rel)``; the magnitude ``1/2 rho C_D A |v_rel|^2`` is the paper's.
* lift  ``L = +1/2 rho C_L A |v_rel| (-v_rel_y, v_rel_x)`` -- the paper's perpendicular
  vector ``ṽ_perp``, i.e. the relative flow rotated 90 degrees counter-clockwise.
"""

from __future__ import annotations

import numpy as np

RHO_AIR = 1.225  # kg/m^3, paper §II-C
RHO_WATER = 1025.0  # kg/m^3, paper §II-C


def drag(rho, cd, area, rel_east, rel_north):
    """Eq. (dragforceA): east and north drag components [N] for relative flow [m/s]."""
    speed = np.hypot(rel_east, rel_north)
    k = 0.5 * rho * cd * area * speed
    return k * rel_east, k * rel_north


def lift(rho, cl, area, rel_east, rel_north):
    """Eq. (lift:fa): east and north lift components [N], perpendicular to the relative flow."""
    speed = np.hypot(rel_east, rel_north)
    k = 0.5 * rho * cl * area * speed
    return -k * rel_north, k * rel_east


def submersion_rate(water_area, air_area):
    """gamma = A_w / (A_w + A_a) (paper §II-C)."""
    return np.asarray(water_area) / (np.asarray(water_area) + np.asarray(air_area))
