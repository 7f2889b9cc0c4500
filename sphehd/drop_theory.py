"""The theory a leaky-dielectric drop in a uniform field is compared with, in one dict.

* Unbounded fluid: the 2D small-deformation D_2D (SPEC V3), Taylor's (1966) D and
  surface velocity for a sphere, the Stokes circulation's surface velocity (SPEC V4) and
  its direction (the sign of R - S), the capillary period T2 (Lamb 1932).
* In the square box of the ehd_drop case (no-slip walls, electrodes top and bottom,
  insulating sides; :mod:`sphehd.box_theory`, exact to 1e-5): the same small-deformation
  theory's D and surface velocity, and the box's circulation and tangential electric
  stress over their unbounded values.
* An estimate of the box's effect on the circulation from no-slip circles of radius L/2
  and L/sqrt(2), which bracket the square's walls, with the electrodes' first image.
"""
from __future__ import annotations

import numpy as np

from . import analytical as an
from .box_theory import drop_in_box_linear
from .circulation import sharp_tangential_stress


def drop_reference(S, R, M, eps_b, E0, a, mu_b, gamma, rho_d, rho_b, L_over_R, dim=2):
    """Theory values of a drop of radius ``a`` (ratios S, R, M drop over bulk) in a field
    ``E0`` at the centre of a box of side ``L_over_R`` a. Keys: D_2D, D_taylor_3d, Ca_E,
    circulation, u_theta_45 (the surface velocity at 45 degrees: 2D Stokes, or Taylor's
    sphere with ``dim`` = 3), oscillation_period, u_theta_45_box_range, D_2D_box,
    u_theta_45_box, box_circulation_factor, box_tangential_stress_factor (NaN in 3D:
    the box theory is 2D)."""
    ca = an.ca_e(eps_b, E0, a, gamma)
    out = {"D_2D": an.D_2D(S, R, ca), "D_taylor_3d": an.D_taylor_3d(S, R, M, ca),
           "Ca_E": ca, "circulation": an.circulation_direction(S, R),
           "u_theta_45": -an.circulation_U(eps_b, E0, a, mu_b, S, R, M),
           "oscillation_period": an.capillary_period(rho_d, rho_b, a, gamma)}
    L = L_over_R * a
    image = an.inclusion_interior_field_box(1.0, R, a, L) / an.inclusion_interior_field(1.0, R)
    out["u_theta_45_box_range"] = [
        out["u_theta_45"] * image**2 * an.circulation_confinement(b / a, M)
        for b in (L / 2, L / np.sqrt(2))]
    box = drop_in_box_linear(S, R, M, L_over_R)
    out["D_2D_box"] = box["D_extents"] * ca
    out["u_theta_45_box"] = box["u_theta_45"] * eps_b * E0**2 * a / mu_b
    T = sharp_tangential_stress(1.0, 1.0, S, R)
    out["box_circulation_factor"] = out["u_theta_45_box"] / out["u_theta_45"] \
        if out["u_theta_45"] else np.nan
    out["box_tangential_stress_factor"] = box["f_t2"] / T if T else np.nan
    if dim == 3:
        out["u_theta_45"] = an.surface_velocity_taylor_3d(eps_b, E0, a, mu_b, S, R, M)
        for k in ("D_2D_box", "u_theta_45_box", "box_circulation_factor",
                  "box_tangential_stress_factor"):
            out[k] = np.nan
        out["u_theta_45_box_range"] = [np.nan, np.nan]
    return out
