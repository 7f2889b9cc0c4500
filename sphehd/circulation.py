"""The circulation of a leaky-dielectric drop: its surface velocity, the velocity
profiles of SPEC V4 against the Stokes flow, and the tangential electric stress that
drives it.

Taylor (1966) and Melcher & Taylor (1969): a drop in a uniform field E0 carries a
surface charge whose tangential stress q_s E_theta = T sin 2 theta (2D, theta from the
field) drives a circulation from the equator to the poles when R > S and the other way
when R < S (R = cond_d / cond_b, S = eps_d / eps_b). SPEC V4 gives the 2D Stokes flow
(:func:`sphehd.analytical.circulation_velocity`); in 3D the surface velocity is
:func:`sphehd.analytical.surface_velocity_taylor_3d`. The functions here measure the
same quantities on the particles.
"""
from __future__ import annotations

import numpy as np

from .analytical import circulation_velocity
from .diagnostics import shepard_at


def surface_u_theta(model, center, a):
    """Coefficient c of the least-squares fit u_theta = c sin 2 theta over particles within
    dx of r = a (theta from the vertical field axis; u_theta > 0 toward the equator; in
    3D, in the meridian plane of each particle)."""
    x = model.particles.x - center
    if x.shape[1] == 3:
        v = model.particles.v
        rvec = x.copy()
        rvec[:, 1] = 0.0
        rho = np.linalg.norm(rvec, axis=1)
        sel = (np.abs(np.hypot(rho, x[:, 1]) - a) < model.dx) & (rho > 0)
        th = np.arctan2(rho[sel], x[sel, 1])
        v_rho = (v[sel] * rvec[sel]).sum(axis=1) / rho[sel]
        ut = v_rho * np.cos(th) - v[sel, 1] * np.sin(th)
        s2 = np.sin(2 * th)
        den = float(np.dot(s2, s2))
        return float(np.dot(ut, s2) / den) if den > 0 else 0.0
    r = np.hypot(x[:, 0], x[:, 1])
    sel = np.abs(r - a) < model.dx
    th = np.arctan2(x[sel, 0], x[sel, 1])
    v = model.particles.v[sel]
    ut = v[:, 0] * np.cos(th) - v[:, 1] * np.sin(th)
    s2 = np.sin(2 * th)
    den = float(np.dot(s2, s2))
    return float(np.dot(ut, s2) / den) if den > 0 else 0.0


def circulation_profiles(x, v, center, a, h, U, rho_max=1.5, n=31):
    """SPEC V4's profiles from particle positions ``x`` and velocities ``v``: v_r along
    theta = 0 (the field axis) and v_theta along theta = 45 degrees, for r/a = rho in
    (0, ``rho_max``], interpolated by a Shepard average with the Wendland C2 kernel
    (support 2h). The four rays theta + k pi/2 are averaged with the signs of cos 2 theta
    (v_r) and sin 2 theta (v_theta), which the 2D circulation has. Also v_theta at 0 and
    v_r at 45 degrees, zero in theory, and the Stokes values of SPEC V4
    (:func:`sphehd.analytical.circulation_velocity`, velocity scale ``U``).

    The interface smears the tangential electric stress over the kernel support, and
    the Stokes profile has a kink at r = a (v_theta falls with slope 5U inside and 3U
    outside), so the interpolated surface value converges to U as h/a -> 0 only from
    below."""
    x = np.asarray(x, float) - np.asarray(center, float)
    rho = np.linspace(rho_max / n, rho_max, n)
    out = {"rho": rho}
    for name, theta0 in (("0", 0.0), ("45", np.pi / 4)):
        vr = np.zeros(n)
        vt = np.zeros(n)
        for k in range(4):
            th = theta0 + k * np.pi / 2
            er = np.array([np.sin(th), np.cos(th)])     # theta from the vertical field axis
            et = np.array([np.cos(th), -np.sin(th)])    # toward the equator
            pts = rho[:, None] * a * er[None, :]
            vs = shepard_at(x, v, pts, h)
            c2, s2 = np.cos(2 * th), np.sin(2 * th)
            sr = c2 if abs(c2) > 0.5 else s2    # fold each ray onto theta0's signs
            st = s2 if abs(s2) > 0.5 else c2
            vr += sr * (vs @ er) / 4.0
            vt += st * (vs @ et) / 4.0
        thr, tht = circulation_velocity(rho, theta0, U)
        out[f"vr_{name}"] = vr
        out[f"vt_{name}"] = vt
        out[f"vr_{name}_stokes"] = np.asarray(thr, float)
        out[f"vt_{name}_stokes"] = np.asarray(tht, float)
    return out


def sharp_tangential_stress(eps_b, E0, S, R) -> float:
    """T = 2 eps_b E0^2 (S - R) / (1 + R)^2: the amplitude of the surface stress
    q_s E_theta = T sin 2 theta on a circular drop in an unbounded uniform field."""
    return 2.0 * eps_b * E0**2 * (S - R) / (1.0 + R) ** 2


def tangential_stress_ratio(x, f_e, vol, center, a, eps_b, E0, S, R) -> float:
    """The sin 2 theta moment of the electric force density's tangential part,
    sum_i V_i f_theta,i sin 2 theta_i / (pi a), over its 2D leaky-dielectric value
    T = 2 eps_b E0^2 (S - R) / (1 + R)^2 (the surface stress q_s E_theta = T sin 2 theta
    of a circular drop in an unbounded uniform field, theta from the field, positive
    toward the equator; the T behind SPEC V4's U = T a / (4 mu_b (1 + M))). 1 when the
    smeared force carries the sharp interface's tangential stress; the box's electrodes
    change it by about the square of the field's image factor (0.91 for SD4 at L/a = 8)."""
    r = np.asarray(x, float) - np.asarray(center, float)
    th = np.arctan2(r[:, 0], r[:, 1])
    f_t = f_e[:, 0] * np.cos(th) - f_e[:, 1] * np.sin(th)
    T = sharp_tangential_stress(eps_b, E0, S, R)
    if T == 0.0:
        return float("nan")
    return float(np.sum(vol * f_t * np.sin(2.0 * th)) / (np.pi * a) / T)


def circulation_inner_ratio(pr, h, a) -> float:
    """Least-squares c of v_r(theta = 0) ~ c v_r,Stokes over r < a - 2h of the profiles
    ``pr`` (:func:`circulation_profiles`)."""
    inner = pr["rho"] < 1.0 - 2.0 * h / a
    den = float(np.dot(pr["vr_0_stokes"][inner], pr["vr_0_stokes"][inner]))
    return float(np.dot(pr["vr_0"][inner], pr["vr_0_stokes"][inner]) / den) if den > 0 \
        else float("nan")


def profile_metrics(x, v, f_e, vol, center, a, h, U, eps_b, E0, S, R, box_circulation=np.nan,
                    box_stress=np.nan):
    """SPEC V4's profiles of a state about the drop's ``center`` and their measures:
    (profiles, metrics). ``circulation_inner_ratio`` is the least-squares factor c of
    v_r(theta = 0) ~ c v_r,Stokes over the interior r < a - 2h, away from the smeared
    interface (so a measure of the circulation's strength that the interface width does
    not lower); ``tangential_stress_ratio`` the electric force's tangential moment
    (``f_e`` per unit volume; None: not measured) against the sharp interface's; the
    ``_box`` values divide by the box theory's factors (:mod:`sphehd.drop_theory`: the
    interior flow's n = 2 mode has the unbounded radial shape, so only the amplitude
    changes)."""
    pr = circulation_profiles(x, v, center, a, h, U)
    out = {"circulation_inner_ratio": circulation_inner_ratio(pr, h, a)}
    out["circulation_inner_ratio_box"] = out["circulation_inner_ratio"] / box_circulation
    if f_e is not None:
        out["tangential_stress_ratio"] = tangential_stress_ratio(x, f_e, vol, center, a,
                                                                 eps_b, E0, S, R)
        out["tangential_stress_ratio_box"] = out["tangential_stress_ratio"] / box_stress
    return pr, out
