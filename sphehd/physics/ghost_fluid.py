"""Ghost-fluid operator for div(k grad phi) = 0 across a sharp jump of k (2D).

Liu, Fedkiw & Kang (2000), J. Comput. Phys. 160, 151 ("A boundary condition capturing
method for Poisson's equation on irregular domains"), carried over to the SPH pair
Laplacian of :mod:`sphehd.operators`, with second-order ghost values.

The pair operator with the harmonic mean of k (the default ``potential_operator =
"harmonic"``) is first order at a curved jump: ehd_cylinder with R = 0.05 reads 3.4 /
2.5 / 1.8 % (max of the interior field error) at 8 / 16 / 32 particles per radius. Here
each row keeps its own k_i,

    A_i phi = k_i sum_j w_ij (phi_i - phi~_j),     w_ij = -(V_i^2 + V_j^2) F_ij > 0,

and a neighbour j across the interface enters with the value phi~_j that the row's
phase P would have at x_j if its smooth solution were continued there. Let S be the
phase in which the gradient is reconstructed (the phase enclosed by the level set,
psi < 0), O the other, n the unit normal from S to O, s the signed distance (> 0 in O)
and kappa = div n. D = phi^S - phi^O continued across the interface vanishes on it, its
normal derivative is D_n = phi^S_n - phi^O_n = phi^S_n (1 - k_S / k_O) (continuity of
the normal flux k phi_n, SPEC 1), and since both phases satisfy Laplace's equation,
phi_nn = -kappa phi_n - Lap_s phi with Lap_s phi continuous, D_nn = -kappa D_n. So

    D(x_j) = D_n(y_j) (s_j - kappa s_j^2 / 2) + O(h^3),    y_j = x_j - s_j n  (foot point)
    phi~_j = phi_j + D(x_j)   (row in S),      phi~_j = phi_j - D(x_j)   (row in O),

with phi^S_n(y_j) = n . (g + H (y_j - x_l)) from a weighted least-squares quadratic fit
(gradient g and Hessian H) of phase S's values around x_l, the pair's particle in S
(l = i or j): linear in phi, so the operator is a sparse matrix, no longer symmetric
(solved by BiCGStab + AMG). The correction stays on the pairs that cross the interface.

Which phase's gradient: the enclosed one (docs/decisions.md). Measured on ehd_cylinder
(resolution 512 = 32 particles per radius): R = 0.05 (S the poorer conductor) 0.74 % max
/ 0.16 % mean, R = 3 (S the better one, |1 - k_S/k_O| = 2) 0.72 % / 0.39 %; the
exterior's gradient instead (the poorer conductor at R = 3) gives -3.3 / -5.4 % at 256 /
512: a one-sided quadratic fit on the concave side, where the field is not uniform,
leaves ghost errors about 4x larger (measured with the exact solution plugged in), and
they do not converge there. Not understood further; the enclosed phase is a choice that
holds for an inclusion or a drop in a uniform field, whose interior field is nearly
uniform.

Needs a level set: psi (signed distance, < 0 in the enclosed phase), its unit gradient
and kappa at the foot point of every particle; ``ehd_cylinder`` supplies the exact circle
(or, with ``levelset=fitted``, the drops' reconstruction, which reproduces its errors to
0.01 %), ``ehd_drop`` a Fourier curve fitted to the particles (:func:`star_levelset`).
Pairs with wall ghosts keep k_i without a correction (an interface at a wall is not
handled). 2D only.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..diagnostics import star_curve


@njit(cache=True)
def _fit_row(ptr, col, x, phase, l, side, n, h, y, nrm_y, cols_out, vals_out, start, coef):
    """Write the entries of coef * n.grad phi^S(y) (fit around x_l) from ``start``;
    returns the new end. Entries: the fit's neighbours and l itself."""
    nk = ptr[l + 1] - ptr[l]
    ms = np.empty(nk, dtype=np.int64)
    P = np.empty((nk, 5))                 # (rx, ry, rx^2/2, rx ry, ry^2/2), r = (x_m - x_l)/h
    w = np.empty(nk)
    M = np.zeros((5, 5))
    cnt = 0
    for k in range(ptr[l], ptr[l + 1]):
        m = col[k]
        if m >= n or phase[m] != side:
            continue
        rx = (x[m, 0] - x[l, 0]) / h
        ry = (x[m, 1] - x[l, 1]) / h
        q = 0.5 * np.sqrt(rx * rx + ry * ry)
        if q >= 1.0:
            continue
        ms[cnt] = m
        P[cnt, 0] = rx
        P[cnt, 1] = ry
        P[cnt, 2] = 0.5 * rx * rx
        P[cnt, 3] = rx * ry
        P[cnt, 4] = 0.5 * ry * ry
        w[cnt] = (1.0 - q) ** 4 * (1.0 + 4.0 * q)
        for a in range(5):
            for b in range(5):
                M[a, b] += w[cnt] * P[cnt, a] * P[cnt, b]
        cnt += 1
    if cnt < 5:
        return -1
    dx_ = (y[0] - x[l, 0]) / h
    dy_ = (y[1] - x[l, 1]) / h
    qv = np.empty(5)
    qv[0] = nrm_y[0]
    qv[1] = nrm_y[1]
    qv[2] = nrm_y[0] * dx_
    qv[3] = nrm_y[0] * dy_ + nrm_y[1] * dx_
    qv[4] = nrm_y[1] * dy_
    z = np.linalg.solve(M, qv) / h          # n.grad phi(y) = sum_m w_m (z . p_m) (phi_m - phi_l)
    tot = 0.0
    for a in range(cnt):
        c = coef * w[a] * (z[0] * P[a, 0] + z[1] * P[a, 1] + z[2] * P[a, 2] + z[3] * P[a, 3]
                           + z[4] * P[a, 4])
        cols_out[start + a] = ms[a]
        vals_out[start + a] = c
        tot += c
    cols_out[start + cnt] = l
    vals_out[start + cnt] = -tot
    return start + cnt + 1


@njit(cache=True)
def _count(ptr, col, phase, side, n):
    """Upper bound of the correction's entries: per crossing pair, l's neighbours + 1."""
    tot = 0
    for i in range(n):
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if j >= n or phase[j] == phase[i]:
                continue
            l = i if phase[i] == side else j
            tot += ptr[l + 1] - ptr[l] + 1
    return tot


@njit(cache=True)
def _correction(ptr, col, x, Fij, vol_all, phase, kcoef, psi, nrm, kappa, side, h, n,
                rows, cols, vals):
    e = 0
    for i in range(n):
        sig = 1.0 if phase[i] == side else -1.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if j >= n or phase[j] == phase[i]:
                continue
            kS = kcoef[i] if phase[i] == side else kcoef[j]
            kO = kcoef[j] if phase[i] == side else kcoef[i]
            sj = psi[j]
            f = (1.0 - kS / kO) * (sj - 0.5 * kappa[j] * sj * sj)
            if f == 0.0:
                continue
            w = -(vol_all[i] * vol_all[i] + vol_all[j] * vol_all[j]) * Fij[k]
            l = i if phase[i] == side else j
            y = np.empty(2)
            y[0] = x[j, 0] - sj * nrm[j, 0]
            y[1] = x[j, 1] - sj * nrm[j, 1]
            # A_i phi gains -k_i w sig D(x_j), D(x_j) = f n.grad phi^S(y)
            e2 = _fit_row(ptr, col, x, phase, l, side, n, h, y, nrm[j], cols, vals, e,
                          -kcoef[i] * w * sig * f)
            if e2 < 0:
                return -1 - i
            for a in range(e, e2):
                rows[a] = i
            e = e2
    return e


def correction_matrix(nl, x, vol_all, phase, kcoef, psi, nrm, kappa, side, h):
    """Sparse (n, n) matrix C such that diag(k) K + C is the ghost-fluid operator, K the
    pair Laplacian with k = 1 (:func:`sphehd.operators.assemble_laplacian`).

    ``phase``, ``kcoef``, ``psi``, ``nrm`` and ``kappa`` are per real particle; ``side`` is
    the phase index of the enclosed phase S (psi < 0)."""
    import scipy.sparse as sp
    n = nl.n
    if x.shape[1] != 2:
        raise ValueError("potential_operator = 'ghost_fluid' is 2D only")
    phase = np.ascontiguousarray(phase, dtype=np.int64)
    m = _count(nl.ptr, nl.col, phase, int(side), n)
    rows = np.empty(m, dtype=np.int64)
    cols = np.empty(m, dtype=np.int64)
    vals = np.empty(m)
    e = _correction(nl.ptr, nl.col, np.ascontiguousarray(x), nl.Fij, vol_all, phase,
                    np.ascontiguousarray(kcoef, dtype=np.float64), psi, nrm, kappa,
                    int(side), float(h), n, rows, cols, vals)
    if e < 0:
        i = -1 - e
        raise ValueError(f"ghost-fluid potential: particle {i} at {x[i].tolist()} has "
                         "fewer than 5 neighbours of the enclosed phase for its fit")
    return sp.csr_matrix((vals[:e], (rows[:e], cols[:e])), shape=(n, n))


def star_levelset(x, phase, nl, dx, side=1, modes=None, pair_max=1.2):
    """(psi, grad psi, kappa) of a star-shaped interface around the phase ``side`` (a drop),
    reconstructed from the particles.

    Interface points: the midpoints of the pairs of particles of different phase closer
    than ``pair_max`` dx (on the drops' ring lattice these lie on the circle to
    O(dx^2 / a)); a Fourier series r(theta) = a_0 + sum_m (a_m cos m theta + b_m sin m
    theta) about the phase's centroid is fitted to them by least squares (``modes``
    terms, default min(16, points / 8)). For each particle the foot point on the curve
    (the closest point, by Newton's method in theta), the signed distance (< 0 inside),
    the outward unit normal and the curvature kappa = (r^2 + 2 r'^2 - r r'') /
    (r^2 + r'^2)^(3/2) there, for the particles of the crossing pairs (the others get
    psi = -/+ 1e30 and a zero normal). Not for shapes that are not star-shaped about the
    centroid (break-up, a drop against a wall)."""
    n = nl.n
    ins = phase == side
    if not ins.any() or ins.all():
        raise ValueError("star_levelset: no interface (one phase only)")
    cen = x[ins].mean(axis=0)
    rows = nl.rows()
    cols = nl.col[:len(rows)]
    real = cols < n
    rows, cols = rows[real], cols[real]
    keep = ins[rows] & ~ins[cols]
    rows, cols = rows[keep], cols[keep]
    band = np.zeros(n, dtype=bool)     # the particles of the crossing pairs: the only
    band[rows] = True                  # ones whose psi the ghost-fluid operator reads
    band[cols] = True
    d = np.linalg.norm(x[rows] - x[cols], axis=1)
    keep = d < pair_max * dx
    pts = 0.5 * (x[rows[keep]] + x[cols[keep]]) - cen
    if len(pts) < 16:
        raise ValueError(f"star_levelset: {len(pts)} interface points, too few to fit")
    curve = star_curve(pts, modes if modes is not None else min(16, len(pts) // 8))
    rel = x[band] - cen
    t = np.arctan2(rel[:, 1], rel[:, 0])
    for _ in range(6):       # Newton on g(t) = (P(t) - x) . P'(t) = 0
        r, r1, r2 = curve(t)
        ct, st = np.cos(t), np.sin(t)
        P = np.column_stack([r * ct, r * st])
        P1 = np.column_stack([r1 * ct - r * st, r1 * st + r * ct])
        P2 = np.column_stack([(r2 - r) * ct - 2 * r1 * st, (r2 - r) * st + 2 * r1 * ct])
        dP = P - rel
        g = (dP * P1).sum(axis=1)
        g1 = (P1 * P1).sum(axis=1) + (dP * P2).sum(axis=1)
        t = t - g / np.where(np.abs(g1) > 0, g1, 1.0)
    r, r1, r2 = curve(t)
    ct, st = np.cos(t), np.sin(t)
    P = np.column_stack([r * ct, r * st])
    q = np.sqrt(r * r + r1 * r1)
    psi = np.where(ins, -1e30, 1e30)
    nrm = np.zeros_like(x)
    kappa = np.zeros(n)
    nrm[band] = np.column_stack([r * ct + r1 * st, r * st - r1 * ct]) / q[:, None]
    psi[band] = ((rel - P) * nrm[band]).sum(axis=1)
    kappa[band] = (r * r + 2 * r1 * r1 - r * r2) / q ** 3
    return psi, nrm, kappa
