"""Small-deformation theory of a leaky-dielectric drop at the centre of a square box.

SPEC V3's reference D_2D (Feng 1999) and SPEC V4's circulation are for an unbounded
fluid; SPEC V3 says to expect "the residual box effect" of its L/R = 8 box. This module
computes that effect for the case's own box, to first order in Ca_E (D << 1, Stokes
flow), so that a run's D / Ca_E at low fields has a target that contains it.

Problem (derived here, not from the thesis; a = 1, E0 = 1, eps_b = cond_b = mu_b = 1,
gamma = 1, so D is D / Ca_E and velocities are over eps_b E0^2 a / mu_b). Square box of
side L = 2 h, field along x (theta from the field), electrodes at x = +-h (phi = -+h),
insulating sides y = +-h (d phi / dn = 0), no-slip on all four walls; circular interface
r = 1; S = eps_d / eps_b, R = cond_d / cond_b, M = mu_d / mu_b.

1. Potential (quasi-static leaky dielectric, SPEC 1): div(cond grad phi) = 0 in each phase.
   With phi odd in x and even in y, phi = sum over odd n of A_n [(r/h)^n + beta r^-n h^-n]
   cos n theta outside and A_n (1 + beta) (r/h)^n cos n theta inside; beta = (1 - R)/(1 + R)
   makes phi and cond d phi / dr continuous at r = 1 mode by mode. The A_n fit the wall
   conditions by least squares at collocation points (a Trefftz method).
2. Electric traction on the interface, the jump of the Maxwell stress eps (E E - |E|^2 I / 2)
   across it: f_n = eps_b (E_rb^2 - E_t^2)/2 - eps_d (E_rd^2 - E_t^2)/2 and
   f_t = E_t (eps_b E_rb - eps_d E_rd) (Melcher & Taylor 1969), evaluated on a theta grid
   and split into modes.
3. Stokes flow (SPEC V4's problem with the box): stream function psi = f_n(r) sin n theta
   (even n; v_r = (1/r) d psi / d theta, v_theta = -d psi / dr) with f_n = c1 r^n + c2 r^(n+2)
   inside and c3 (r/h)^n + c4 (r/h)^(n+2) + c5 r^-n + c6 r^(2-n) outside. The pressure of
   r^(n+2) sin n theta is 4 mu (n + 1) r^n cos n theta, that of r^(2-n) sin n theta is
   4 mu (n - 1) r^-n cos n theta (p - i mu omega is analytic in Stokes flow), harmonic terms
   carry none. At r = 1: f = 0 on both sides (the interface at rest, to first order), f'
   continuous, and the shear stress jump balances f_t:
   mu_b tau_out - mu_d tau_in + f_t = 0, tau = -f'' + f'/r - n^2 f / r^2. The wall no-slip
   conditions are fitted by least squares in the null space of these.
4. Shape: r = 1 + sum delta_n cos n theta, whose curvature is 1 + (n^2 - 1) delta_n cos n
   theta; the normal balance gives delta_n = ([sigma_rr]_n + f_n,n) / (n^2 - 1), with
   sigma_rr = -p + 2 mu d v_r / dr. The second-moment deformation is delta_2; the extents'
   (L - B)/(L + B) is delta_2 + delta_6 + delta_10 + ...

Unbounded (``L_over_a = inf``) it reduces to D_2D and SPEC V4's U exactly; that is a test.
"""
from __future__ import annotations

import numpy as np


def _wall_points(h, m):
    """The coordinate along each wall of the ``m`` collocation points on the quarter
    boundary x = h (0 <= y <= h) and y = h (0 <= x <= h), clustered towards the corner and
    the axes (Chebyshev)."""
    return 0.5 * h * (1.0 - np.cos(np.pi * (np.arange(m) + 0.5) / m))


def _potential(R, h, n_modes, m_wall):
    """Coefficients A_n (odd n = 1, 3, ...) of the outer potential; see the module doc."""
    beta = (1.0 - R) / (1.0 + R)
    ns = 2 * np.arange(n_modes) + 1
    if not np.isfinite(h):
        return ns, np.where(ns == 1, -1.0, 0.0), beta, 1.0      # phi = -x (r^n / h^n -> r)
    s = _wall_points(h, m_wall)
    rows, rhs = [], []
    # electrode x = h: phi = -h
    x, y = np.full_like(s, h), s
    r, th = np.hypot(x, y), np.arctan2(y, x)
    cols = [((r / h) ** n + beta * r ** (-n) * h ** (-n)) * np.cos(n * th) for n in ns]
    rows.append(np.array(cols).T)
    rhs.append(np.full_like(s, -h))
    # insulating side y = h: d phi / dy = sin th d/dr + cos th / r d/dth = 0
    x, y = s, np.full_like(s, h)
    r, th = np.hypot(x, y), np.arctan2(y, x)
    cols = []
    for n in ns:
        g = (r / h) ** n + beta * r ** (-n) * h ** (-n)
        dg = n / r * ((r / h) ** n - beta * r ** (-n) * h ** (-n))
        cols.append(np.sin(th) * dg * np.cos(n * th) - np.cos(th) / r * g * n * np.sin(n * th))
    rows.append(np.array(cols).T)
    rhs.append(np.zeros_like(s))
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    scale = np.linalg.norm(A, axis=0)
    coef = np.linalg.lstsq(A / scale, b, rcond=None)[0] / scale
    return ns, coef, beta, h


def _interface_field(R, h, n_modes, m_wall, theta):
    """(E_r outside, E_r inside, E_theta) at r = 1 on the grid ``theta``."""
    ns, A, beta, hs = _potential(R, h, n_modes, m_wall)
    Erb = np.zeros_like(theta)
    Erd = np.zeros_like(theta)
    Et = np.zeros_like(theta)
    for n, c in zip(ns, A):
        hn = hs ** (-float(n))
        # outside: phi = c hn (r^n + beta r^-n) cos n th; inside c hn (1 + beta) r^n cos n th
        Erb -= c * hn * n * (1.0 - beta) * np.cos(n * theta)
        Erd -= c * hn * n * (1.0 + beta) * np.cos(n * theta)
        Et += c * hn * n * (1.0 + beta) * np.sin(n * theta)
    return Erb, Erd, Et


def _radial(n, k, scale):
    """f, f', f'' at r = 1 of scale r^k, and the pressure coefficient of psi = r^k sin n th
    (p = P r^(k-2) cos n th with P = 4 (n + 1) for k = n + 2, 4 (n - 1) for k = 2 - n)."""
    P = 4.0 * (n + 1) if k == n + 2 else (4.0 * (n - 1) if k == 2 - n else 0.0)
    return scale, scale * k, scale * k * (k - 1), scale * P


def drop_in_box_linear(S, R, M=1.0, L_over_a=8.0, n_modes=24, m_wall=200, n_theta=512):
    """First-order (in Ca_E) deformation and surface velocity of a leaky-dielectric drop at
    the centre of a square box of side ``L_over_a`` drop radii: electrodes on the two walls
    normal to the field, insulating walls beside, no-slip everywhere (SPEC V3's box).
    ``L_over_a = inf`` is the unbounded fluid. See the module docstring for the method.

    Returns a dict: ``D_moments`` and ``D_extents`` (over Ca_E: the box's D_2D / Ca_E),
    ``u_theta_45`` (surface velocity at theta = 45 degrees over eps_b E0^2 a / mu_b; SPEC V4's
    -U unbounded), ``u_theta_2`` (its sin 2 theta mode: what ehd_drop's ``u_theta_45`` fit
    reads), ``delta`` (shape modes n = 2, 4, ... over Ca_E), ``f_n2`` / ``f_t2`` (the
    cos 2 theta / sin 2 theta moments of the electric traction over eps_b E0^2, the
    tangential one positive toward increasing theta) and ``wall_residual`` (the largest |v|
    on the walls over the sum of the surface modes' |v_theta|: the fit's quality)."""
    S, R, M = float(S), float(R), float(M)
    for name, v in (("S", S), ("R", R), ("M", M)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"drop_in_box_linear: {name} = {v!r} must be finite and > 0")
    L_over_a = float(L_over_a)
    if not L_over_a > 2.0:
        raise ValueError(f"drop_in_box_linear: L_over_a = {L_over_a!r} must be > 2 "
                         "(the drop inside the box)")
    h = 0.5 * L_over_a
    theta = 2 * np.pi * np.arange(n_theta) / n_theta
    Erb, Erd, Et = _interface_field(R, h, n_modes, m_wall, theta)
    fn = 0.5 * (Erb**2 - Et**2) - 0.5 * S * (Erd**2 - Et**2)
    ft = Et * (Erb - S * Erd)

    ns = 2 * np.arange(1, n_modes + 1)                 # even modes 2, 4, ...
    ft_n = np.array([2.0 / n_theta * np.sum(ft * np.sin(n * theta)) for n in ns])
    fn_n = np.array([2.0 / n_theta * np.sum(fn * np.cos(n * theta)) for n in ns])
    wall = _square_wall(h, m_wall) if np.isfinite(h) else None
    delta, u45, u_modes, wall_residual = _stokes(ns, ft_n, fn_n, M, h, wall)
    return {"D_moments": float(delta[0]), "D_extents": float(np.sum(delta[(ns % 4) == 2])),
            "u_theta_45": float(u45), "u_theta_2": float(u_modes[0]), "delta": delta,
            "f_n2": float(fn_n[0]), "f_t2": float(ft_n[0]),
            "wall_residual": float(wall_residual)}


def _square_wall(h, m_wall):
    s = _wall_points(h, m_wall)
    return np.concatenate([np.stack([np.full_like(s, h), s], 1),
                           np.stack([s, np.full_like(s, h)], 1)])


def imposed_traction_circulation(M=1.0, L_over_a=8.0, n_modes=24, m_wall=200):
    """Surface velocity (its sin 2 theta mode) of the Stokes flow that a tangential
    traction T sin 2 theta on the circle drives in the square no-slip box, over its
    unbounded value T a / (4 mu_b (1 + M)) (steps 3-4 of the module docstring without the
    field): the box's effect on the flow alone. 0.9506 for M = 1, L/a = 8."""
    h = 0.5 * float(L_over_a)
    if not h > 1.0:
        raise ValueError(f"imposed_traction_circulation: L_over_a = {L_over_a!r} must be > 2")
    ns = 2 * np.arange(1, n_modes + 1)
    ft = np.zeros(n_modes)
    ft[0] = 1.0
    _, _, u_box, _ = _stokes(ns, ft, np.zeros(n_modes), float(M), h, _square_wall(h, m_wall))
    _, _, u_free, _ = _stokes(ns, ft, np.zeros(n_modes), float(M), np.inf, None)
    return float(u_box[0] / u_free[0])


def _stokes(ns, ft_n, fn_n, M, h, wall):
    """Steps 3-4 of the module docstring: the shape modes delta_n, the surface velocity at
    45 degrees, and the fit's wall residual (largest |v| on the walls over the sum of the
    surface modes' |v_theta|) for tangential traction modes ``ft_n`` (sin n theta) and
    normal ones ``fn_n`` (cos n theta) of the even modes ``ns``. ``wall``: no-slip
    collocation points (None: unbounded fluid); ``h``: the scale of the growing terms."""
    def terms(n):
        # inside c1 r^n, c2 r^(n+2); outside c3 (r/h)^n, c4 (r/h)^(n+2), c5 r^-n, c6 r^(2-n)
        hn = h ** (-float(n)) if wall is not None else 0.0
        hn2 = h ** (-float(n + 2)) if wall is not None else 0.0
        return [(n, 1.0), (n + 2, 1.0), (n, hn), (n + 2, hn2), (-n, 1.0), (2 - n, 1.0)]

    nm = len(ns)
    C = np.zeros((4 * nm, 6 * nm))
    d = np.zeros(4 * nm)
    for i, n in enumerate(ns):
        rad = [_radial(n, k, sc) for k, sc in terms(n)]
        j = 6 * i
        for q in range(6):
            f, f1, f2, _ = rad[q]
            tau = -f2 + f1 - n * n * f
            C[4 * i + (0 if q < 2 else 1), j + q] = f          # f(1) = 0 on each side
            C[4 * i + 2, j + q] = f1 if q < 2 else -f1          # f' continuous
            C[4 * i + 3, j + q] = -M * tau if q < 2 else tau    # shear balance
        d[4 * i + 3] = -ft_n[i]

    if wall is not None:
        r, th = np.hypot(wall[:, 0], wall[:, 1]), np.arctan2(wall[:, 1], wall[:, 0])
        ux = np.zeros((len(r), 6 * nm))
        uy = np.zeros((len(r), 6 * nm))
        for i, n in enumerate(ns):
            for q, (k, sc) in enumerate(terms(n)):
                if q < 2:
                    continue                            # inside terms do not reach the wall
                vr = n * sc * r ** (k - 1) * np.cos(n * th)
                vt = -sc * k * r ** (k - 1) * np.sin(n * th)
                ux[:, 6 * i + q] = vr * np.cos(th) - vt * np.sin(th)
                uy[:, 6 * i + q] = vr * np.sin(th) + vt * np.cos(th)
        W = np.vstack([ux, uy])
        # c = c_p + Z y with C c_p = d; minimise |W c| over y
        c_p = np.linalg.lstsq(C, d, rcond=None)[0]
        _, sv, vt_ = np.linalg.svd(C)
        Z = vt_[np.sum(sv > 1e-12 * sv[0]):].T
        WZ = W @ Z
        scale = np.linalg.norm(WZ, axis=0)
        scale[scale == 0] = 1.0
        y = np.linalg.lstsq(WZ / scale, -W @ c_p, rcond=None)[0] / scale
        c = c_p + Z @ y
        wall_v = np.abs(W @ c).max()
    else:
        keep = np.ones(6 * nm, bool)
        keep[2::6] = keep[3::6] = False
        c = np.zeros(6 * nm)
        c[keep] = np.linalg.solve(C[:, keep], d)
        wall_v = 0.0

    delta = np.zeros(nm)
    u45 = 0.0
    u_modes = np.zeros(nm)
    for i, n in enumerate(ns):
        rad = [_radial(n, k, sc) for k, sc in terms(n)]
        cc = c[6 * i:6 * i + 6]
        f1_in = sum(cc[q] * rad[q][1] for q in range(2))
        u45 += -f1_in * np.sin(n * np.pi / 4)
        u_modes[i] = -f1_in
        # sigma_rr = -p + 2 mu n (f'/r - f/r^2) cos n th, at r = 1 where f = 0
        s_in = sum(cc[q] * (-M * rad[q][3] + 2 * M * n * rad[q][1]) for q in range(2))
        s_out = sum(cc[q] * (-rad[q][3] + 2 * n * rad[q][1]) for q in range(2, 6))
        delta[i] = (s_out - s_in + fn_n[i]) / (n * n - 1.0)
    vsum = np.abs(u_modes).sum()
    return delta, u45, u_modes, (wall_v / vsum if vsum > 0 else 0.0)
