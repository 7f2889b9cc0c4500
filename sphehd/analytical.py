"""Analytical reference solutions (each with its formula and source).

Conventions (SPEC): S = eps_d/eps_b, R = cond_d/cond_b, M = mu_d/mu_b, a the drop radius,
theta measured from the field direction, Ca_E = eps_b E0^2 a / gamma.
"""
from __future__ import annotations

import numpy as np


# --- leaky-dielectric drop ------------------------------------------------------------

def ca_e(eps_b, E0, a, gamma):
    """Electric capillary number Ca_E = eps_b E0^2 a / gamma."""
    return eps_b * E0**2 * a / gamma


def D_2D(S, R, Ca_E):
    """Small-deformation 2D (circular cylinder) drop deformation in a uniform field,
    D = Ca_E (R^2 + R + 1 - 3 S) / (3 (1 + R)^2), positive for a prolate drop
    (SPEC V3; Feng 1999, the 'Feng' formula of Almasi 2022 with eps_d/S = eps_b).
    Valid for D << 1 in Stokes flow."""
    return Ca_E * (R**2 + R + 1.0 - 3.0 * S) / (3.0 * (1.0 + R) ** 2)


def D_taylor_3d(S, R, M, Ca_E):
    """Taylor's 3D small-deformation result (Taylor 1966; SPEC 9):
    D = (9/16) Ca_E Phi / (2 + R)^2, Phi = R^2 + 1 - 2 S + 3 (R - S)(2 + 3 M)/(5 (1 + M)).
    The form of Feng (1999) and Lac & Homsy (2007) in the ratios S = eps_d/eps_b and
    R = cond_d/cond_b (SPEC 13); the reference of the 3D drop (``ehd_drop`` with
    ``dim = 3``)."""
    phi = R**2 + 1.0 - 2.0 * S + 3.0 * (R - S) * (2.0 + 3.0 * M) / (5.0 * (1.0 + M))
    return 9.0 / 16.0 * Ca_E * phi / (2.0 + R) ** 2


def surface_velocity_taylor_3d(eps_b, E0, a, mu_b, S, R, M):
    """U_s of Taylor's (1966) surface velocity u_theta(a) = U_s sin 2 theta of a
    spherical leaky-dielectric drop in an unbounded uniform field (creeping flow;
    SPEC 13): U_s = -(9/10) (eps_b E0^2 a / mu_b) (R - S) / ((1 + M)(2 + R)^2), theta from
    the field axis, positive toward the equator (R > S: from the equator to the poles)."""
    return -0.9 * eps_b * E0**2 * a / mu_b * (R - S) / ((1.0 + M) * (2.0 + R) ** 2)


def circulation_U(eps_b, E0, a, mu_b, S, R, M):
    """Velocity scale of the 2D Stokes EHD circulation (Energies 2022 eq. 39; SPEC V4):
    U = (eps_b E0^2 a / mu_b) (R - S) / (2 (1 + M) (1 + R)^2)."""
    return eps_b * E0**2 * a / mu_b * (R - S) / (2.0 * (1.0 + M) * (1.0 + R) ** 2)


def circulation_velocity(rho, theta, U):
    """(v_r, v_theta) of the 2D Stokes circulation at r/a = ``rho`` (Energies 2022
    eqs. 35-38; SPEC V4):
    inside  v_r = U (rho^3 - rho) cos 2 theta,  v_theta = U (rho - 2 rho^3) sin 2 theta;
    outside v_r = U (1/rho - 1/rho^3) cos 2 theta,  v_theta = -U sin 2 theta / rho^3.
    At the surface v_theta = -U sin 2 theta: for R > S (U > 0) the surface flow runs from
    the equator to the poles."""
    rho = np.asarray(rho, float)
    theta = np.asarray(theta, float)
    c2, s2 = np.cos(2 * theta), np.sin(2 * theta)
    inside = rho <= 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        vr = np.where(inside, U * (rho**3 - rho) * c2, U * (1 / rho - 1 / rho**3) * c2)
        vt = np.where(inside, U * (rho - 2 * rho**3) * s2, -U * s2 / rho**3)
    return vr, vt


def circulation_confinement(beta, M=1.0):
    """Surface velocity of the 2D Stokes EHD circulation inside a concentric no-slip
    circular wall of radius b = ``beta`` a, over its unbounded value (SPEC V4's U).

    Derived here (not from the thesis): with the stream function psi = f(r) sin 2 theta
    (v_r = (2/r) f cos 2 theta, v_theta = -f' sin 2 theta), Stokes flow gives f = A r^4 +
    B r^2 + C + D r^-2, inside f = A_d r^4 + B_d r^2 (regular at 0), and the shear stress
    is mu (-f'' + f'/r - 4 f/r^2) sin 2 theta. Six conditions fix the six coefficients:
    f = 0 on both sides of r = a (a circular interface at rest), f' continuous there, the
    jump of the shear stress equal to the electric tangential stress T sin 2 theta, and
    f = f' = 0 at r = b. The ratio does not depend on T; for M = mu_d/mu_b = 1 it is
    1 - 1/beta^2 (0.9375 at beta = 4). The unbounded limit (A = B = 0 outside) gives
    U (1 + M) = T a / (4 mu_b), the (1 + M) of SPEC V4. A square box of side L lies
    between the circles of radius L/2 and L/sqrt(2) about its centre."""
    def solve(b):
        def rows(r):
            return (np.array([r**4, r**2, 1.0, r**-2]),
                    np.array([4 * r**3, 2 * r, 0.0, -2 * r**-3]),
                    np.array([12 * r**2, 2.0, 0.0, 6 * r**-4]))
        f, f1, f2 = rows(1.0)
        stress = -f2 + f1                   # at r = a, where f = 0
        A = np.zeros((6, 6))
        rhs = np.zeros(6)
        A[0, :2] = f[:2]
        A[1, 2:] = f
        A[2, :2], A[2, 2:] = f1[:2], -f1
        A[3, :2], A[3, 2:] = -M * stress[:2], stress
        rhs[3] = -1.0
        if np.isfinite(b):
            fb, f1b, _ = rows(b)
            A[4, 2:], A[5, 2:] = fb, f1b
        else:
            A[4, 2], A[5, 3] = 1.0, 1.0
        x = np.linalg.solve(A, rhs)
        return -float(f1[:2] @ x[:2])
    beta = float(beta)
    if not beta > 1.0:
        raise ValueError(f"circulation_confinement: beta = {beta!r} must be > 1")
    return solve(beta) / solve(np.inf)


def circulation_direction(S, R):
    """"equator_to_pole" for R > S, "pole_to_equator" for R < S (SPEC V3)."""
    return "equator_to_pole" if R > S else "pole_to_equator"


def capillary_period(rho_d, rho_b, a, gamma):
    """Period of the n = 2 capillary oscillation of a 2D drop,
    T2 = 2 pi sqrt((rho_d + rho_b) a^3 / (6 gamma)) (Lamb 1932, cylinder; SPEC V3)."""
    return 2.0 * np.pi * np.sqrt((rho_d + rho_b) * a**3 / (6.0 * gamma))


# --- reference fields -------------------------------------------------------------------

def layer_fields(h1, h2, cond1, cond2, V):
    """Fields of two planar layers in series between electrodes at potential difference V
    (SPEC 10): cond1 E1 = cond2 E2, E1 h1 + E2 h2 = V. Returns (E1, E2)."""
    E1 = V / (h1 + h2 * cond1 / cond2)
    return E1, E1 * cond1 / cond2


def layer_surface_charge(eps1, E1, eps2, E2):
    """Free surface charge per unit area at the layer interface, eps2 E2 - eps1 E1 (Gauss;
    E the normal field component from layer 1 to 2; SPEC 10)."""
    return eps2 * E2 - eps1 * E1


def inclusion_interior_field(E0, R):
    """Uniform interior field of a circular inclusion of conductivity ratio R in an
    unbounded uniform field E0 (2D): 2 E0 / (1 + R) (SPEC 10; e.g. Jackson, Classical
    Electrodynamics, 4.4 for the dielectric cylinder)."""
    return 2.0 * E0 / (1.0 + R)


def inclusion_interior_field_box(E0, R, a, L):
    """Interior field with the first image correction of electrodes at distance L/2
    (issue 4): 2 E0/(1 + R) [1 + pi (R - 1) a^2 / (4 (R + 1) (L/2)^2)]."""
    return inclusion_interior_field(E0, R) * (1.0 + np.pi * (R - 1.0) * a**2
                                               / (4.0 * (R + 1.0) * (L / 2.0) ** 2))


def inclusion_potential(x, y, E0, a, R):
    """Potential of the inclusion problem, field E0 along +y at infinity, centre at 0:
    outside phi = -E0 cos(theta) (r - a^2 (R - 1)/((R + 1) r)), inside
    phi = -2 E0 r cos(theta)/(1 + R), theta from the y axis (SPEC 10)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    r = np.hypot(x, y)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -E0 * y * (1.0 - a**2 * (R - 1.0) / ((R + 1.0) * r**2))
    return np.where(r < a, -2.0 * E0 * y / (1.0 + R), out)


# --- thermocapillary migration ------------------------------------------------------------

def tc_migration_2d(M, k_r):
    """Terminal U/U_r of a 2D drop in unbounded creeping thermocapillary flow,
    1 / (2 (1 + M) (1 + k_r)) (SPEC V7), U_r = -gamma_T |grad T| a / mu_b."""
    return 1.0 / (2.0 * (1.0 + M) * (1.0 + k_r))


def u_ygb(mu_r, k_r):
    """U / U_r of the Young, Goldstein & Block (1959) sphere in creeping flow without
    convection, unbounded: 2 / ((2 + 3 mu_r)(2 + k_r)), U_r = -gamma_T |grad T| a / mu_b
    (SPEC 13)."""
    return 2.0 / ((2.0 + 3.0 * mu_r) * (2.0 + k_r))
