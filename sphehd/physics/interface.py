"""Interface geometry from the colour function (SPEC 2).

* colour c = 1 in the drop (phase 1), 0 in the bulk; smoothed (Shepard)
  C_i = sum_j c_j W_ij / sum_j W_ij (self term included);
* normal n = grad C (Bonet-Lok corrected difference gradient), pointing into the drop;
  unit normal only where |n| > 0.01/h (reliability cut-off of Morris 2000);
* curvature by the reproducing divergence of Adami, Hu & Adams (2010), eq. 20:
  kappa_i = d sum_j (n^_i - n^_j) . grad_i W_ij V_j / sum_j r_ij |grad_i W_ij| V_j, over
  neighbours with reliable normals; kappa = -div n^ = +1/R for a drop of radius R;
  or (``numerics.curvature = "corrected"``) -tr(B^-1 grad n^) with the Bonet-Lok matrix of
  the reliable neighbours, which stays exact where the band of reliable normals cuts the
  kernel support; or (``"boundary"``, 2D) the curvature of a parabola fitted to the
  midpoints of the drop-bulk pairs near each row (:func:`boundary_curvature`);
* delta_s = |grad C|.

Ghosts: colour is Neumann (copied), the normal is reflected (SPEC 3).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .. import operators as ops
from ..kernels import kernel_consts, w_of_q
from ..params import ConfigError
from .base import Term
from .shifting import tangential_near_interface


@njit(parallel=True, cache=True)
def shepard_colour(ptr, col, x_all, c_all, n, w0, h, kind):
    """C_i = (w0 c_i + sum_j W_ij c_j) / (w0 + sum_j W_ij). A row whose neighbours all
    have its own colour gets c_i without evaluating a kernel (most rows), and W is
    computed in the loop, not read from a stored pair array: with the pair-kernel pass
    it replaces, 5.6 -> 1.7 ms on one thread and 2.8 -> 0.9 ms on two (SD1 at 240,
    57k particles)."""
    dim = x_all.shape[1]
    inv_h, cw, _ = kernel_consts(kind, h, dim)
    out = np.empty(n)
    for i in prange(n):
        ci = c_all[i]
        mixed = False
        for k in range(ptr[i], ptr[i + 1]):
            if c_all[col[k]] != ci:
                mixed = True
                break
        if not mixed:
            out[i] = ci
            continue
        s = w0 * ci
        d = w0
        for k in range(ptr[i], ptr[i + 1]):
            w = w_of_q(kind, np.sqrt(ops.pair_r2(x_all, i, col[k])) * inv_h, cw)
            s += w * c_all[col[k]]
            d += w
        out[i] = s / d
    return out


@njit(parallel=True, cache=True)
def adami_curvature(ptr, col, x_all, Fij, nhat_all, rel_all, vol_all, n):
    """Adami et al. (2010) curvature at reliable particles (0 elsewhere)."""
    dim = x_all.shape[1]
    kappa = np.zeros(n)
    for i in prange(n):
        if not rel_all[i]:
            continue
        num = 0.0
        den = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if not rel_all[j]:
                continue
            f = Fij[k]
            dot = 0.0
            for a in range(dim):
                dot += (nhat_all[i, a] - nhat_all[j, a]) * f * (x_all[i, a] - x_all[col[k], a])
            num += dot * vol_all[j]
            den += ops.pair_r2(x_all, i, j) * abs(Fij[k]) * vol_all[j]
        if den > 0.0:
            kappa[i] = dim * num / den
    return kappa


@njit(cache=True, inline="always")
def _corrected_curvature_row(ptr, col, x_all, Fij, nhat_all, rel_all, vol_all, i, kappa, dim):
    G = ops.stack_matrix(3, np.float64)
    B = ops.stack_matrix(3, np.float64)
    for a in range(dim):
        for b in range(dim):
            G[a, b] = 0.0
            B[a, b] = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        j = col[k]
        if not rel_all[j]:
            continue
        f = vol_all[j] * Fij[k]
        for a in range(dim):
            for b in range(dim):
                G[a, b] += f * (x_all[i, a] - x_all[j, a]) * (nhat_all[j, b] - nhat_all[i, b])
                B[a, b] -= f * (x_all[i, a] - x_all[j, a]) * (x_all[i, b] - x_all[j, b])
    Binv = ops.stack_matrix(3, np.float64)
    ops.invert_small(B, Binv, dim)
    s = 0.0
    for a in range(dim):
        for b in range(dim):
            s += Binv[a, b] * G[b, a]
    kappa[i] = -s


@njit(parallel=True, cache=True)
def corrected_curvature(ptr, col, x_all, Fij, nhat_all, rel_all, vol_all, n):
    """kappa_i = -tr(B_i^-1 G_i) over reliable neighbours, with
    G_ab = sum_j V_j dW_a (n^_j - n^_i)_b and B the Bonet-Lok matrix of the same truncated
    neighbourhood: exact for a linear normal field even where the band of reliable
    normals cuts the kernel support (the band edges, where the Adami form is biased).
    0 at the rows without a reliable normal; shape (n,)."""
    dim = x_all.shape[1]
    ops.check_dim(dim)
    kappa = np.zeros(n)
    for i in prange(n):
        if not rel_all[i]:
            continue
        if dim == 2:
            _corrected_curvature_row(ptr, col, x_all, Fij, nhat_all, rel_all, vol_all, i,
                                     kappa, 2)
        else:
            _corrected_curvature_row(ptr, col, x_all, Fij, nhat_all, rel_all, vol_all, i,
                                     kappa, 3)
    return kappa


@njit(parallel=True, cache=True)
def _nearest_other(ptr, col, x_all, c_all, n):
    """Distance of each real row to its nearest neighbour of the other colour (inf if
    none)."""
    out = np.full(n, np.inf)
    for i in prange(n):
        best = np.inf
        for k in range(ptr[i], ptr[i + 1]):
            if c_all[col[k]] != c_all[i]:
                best = min(best, ops.pair_r2(x_all, i, col[k]))
        out[i] = np.sqrt(best)
    return out


@njit(parallel=True, cache=True)
def _boundary_points(ptr, col, x_all, c_all, n, dmax, tol):
    """Midpoints of the pairs of particles of different colour closer than ``dmax`` and
    within ``tol`` of each member's nearest distance to the other colour (the first rows
    only: where a circulation packs the rows, a second row comes within dmax of the
    other phase's first, and its midpoints would sit inside the boundary); listed under
    each real member: offsets (n + 1,), points (m, 2) and the partner of each entry (so
    every pair appears twice when both members are real)."""
    dmin = _nearest_other(ptr, col, x_all, c_all, n)
    cnt = np.zeros(n + 1, dtype=np.int64)
    for i in prange(n):
        c = 0
        for k in range(ptr[i], ptr[i + 1]):
            if _first_row_pair(x_all, c_all, dmin, i, col[k], n, dmax, tol):
                c += 1
        cnt[i + 1] = c
    off = np.cumsum(cnt)
    pts = np.empty((off[n], 2))
    partner = np.empty(off[n], dtype=np.int64)
    for i in prange(n):
        q = off[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if _first_row_pair(x_all, c_all, dmin, i, j, n, dmax, tol):
                pts[q, 0] = 0.5 * (x_all[i, 0] + x_all[j, 0])
                pts[q, 1] = 0.5 * (x_all[i, 1] + x_all[j, 1])
                partner[q] = j
                q += 1
    return off, pts, partner


@njit(cache=True, inline="always")
def _first_row_pair(x_all, c_all, dmin, i, j, n, dmax, tol):
    if c_all[j] == c_all[i]:
        return False
    r = np.sqrt(ops.pair_r2(x_all, i, j))
    if r >= dmax or r > dmin[i] + tol:
        return False
    return j >= n or r <= dmin[j] + tol


@njit(cache=True)
def _parabola(buf, m, corr):
    """Weighted least squares eta - corr xi^4 = c0 + c1 xi + c2 xi^2 over buf[:m] = (xi,
    eta, w); returns (c1, c2, ok)."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for q in range(m):
        xi, w = buf[q, 0], buf[q, 2]
        eta = buf[q, 1] - corr * xi ** 4
        p1 = xi
        p2 = xi * xi
        A[0, 0] += w
        A[0, 1] += w * p1
        A[0, 2] += w * p2
        A[1, 1] += w * p1 * p1
        A[1, 2] += w * p1 * p2
        A[2, 2] += w * p2 * p2
        b[0] += w * eta
        b[1] += w * p1 * eta
        b[2] += w * p2 * eta
    A[1, 0] = A[0, 1]
    A[2, 0] = A[0, 2]
    A[2, 1] = A[1, 2]
    det = np.linalg.det(A)
    if not abs(det) > 1e-12 * (A[0, 0] * A[1, 1] * A[2, 2]):
        return 0.0, 0.0, False
    c = np.linalg.solve(A, b)
    return c[1], c[2], True


@njit(parallel=True, cache=True)
def _boundary_fit(ptr, col, x_all, c_all, nhat, rel, kappa_c, n, off, pts, partner, rfit, rc):
    """Per reliable row: weighted least-squares parabola eta = c0 + c1 xi + c2 xi^2 of the
    boundary points within ``rfit`` in the frame of the row (xi along the tangent, eta
    along the normal n^, which points into the drop), weights (1 - d^2/rfit^2)^2;
    kappa = 2 c2 / (1 + c1^2)^(3/2) (+1/R for a drop of radius R), refitted once with
    the circle's quartic term kappa^3 xi^4 / 8 taken out (at a = 7.5 dx the parabola
    alone reads the circle 3 % high). The points are those of the row and of its
    neighbours. Rows with fewer than six points or a degenerate fit are marked
    unfitted (``kappa_c`` kept; see :func:`_fill_unfitted`)."""
    out = kappa_c.copy()
    fitted = np.zeros(n, dtype=np.bool_)
    r2max = rfit * rfit
    for i in prange(n):
        if not rel[i]:
            continue
        nx = nhat[i, 0]
        ny = nhat[i, 1]
        cap = 0
        for kk in range(ptr[i], ptr[i + 1] + 1):
            k = i if kk == ptr[i + 1] else col[kk]
            if k < n:
                cap += off[k + 1] - off[k]
        buf = np.empty((max(cap, 1), 3))
        m = 0
        for kk in range(ptr[i], ptr[i + 1] + 1):
            k = i if kk == ptr[i + 1] else col[kk]     # the neighbours, then the row itself
            if k >= n:
                continue
            for q in range(off[k], off[k + 1]):
                j = partner[q]
                # each pair once: under its drop member, or under its bulk member when
                # the drop member is a ghost or outside the row's neighbour list
                if c_all[k] != 1.0 and j < n and (j == i or ops.pair_r2(x_all, i, j) < rc * rc):
                    continue
                ex = pts[q, 0] - x_all[i, 0]
                ey = pts[q, 1] - x_all[i, 1]
                d2 = ex * ex + ey * ey
                if d2 >= r2max:
                    continue
                buf[m, 0] = -ny * ex + nx * ey
                buf[m, 1] = nx * ex + ny * ey
                buf[m, 2] = (1.0 - d2 / r2max) ** 2
                m += 1
        if m < 6:
            continue
        c1, c2, ok = _parabola(buf, m, 0.0)
        if not ok:
            continue
        kap = 2.0 * c2
        c1, c2, ok = _parabola(buf, m, kap ** 3 / 8.0)
        if not ok:
            continue
        out[i] = 2.0 * c2 / (1.0 + c1 * c1) ** 1.5
        fitted[i] = True
    return out, fitted


@njit(parallel=True, cache=True)
def _fill_unfitted(ptr, col, rel, kappa, fitted, n):
    """Reliable rows without a fit of their own (far from the boundary: their neighbour
    list reaches too few points) take the mean of their fitted real neighbours."""
    out = kappa.copy()
    for i in prange(n):
        if not rel[i] or fitted[i]:
            continue
        s = 0.0
        c = 0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if j < n and fitted[j]:
                s += kappa[j]
                c += 1
        if c > 0:
            out[i] = s / c
    return out


#: pairs of drop and bulk particles closer than this (in dx) give the boundary points of
#: "boundary" curvature, when each member is also within dx / 2 of its nearest distance
#: to the other phase (which keeps a second row, one spacing behind the first, out). A
#: steady circulation opens the gap between the first rows at its outflow stagnation
#: points like exp(2 U t / a) (SD1 at 80, mu = 10, E0 = 1: 1.7 dx at the poles by t =
#: 150 s): 2.5 dx keeps the poles' points there, which a 1.5 dx cut loses
#: (docs/decisions.md)
BOUNDARY_PAIR = 2.5


def boundary_curvature(ptr, col, x_all, c_all, nhat, reliable, kappa_c, n, dx, support):
    """Curvature of the phase boundary itself (``numerics.curvature = "boundary"``;
    2D): the boundary points are the midpoints of the pairs of drop and bulk
    particles closer than :data:`BOUNDARY_PAIR` dx and within dx / 2 of each member's
    nearest distance to the other phase (the first rows, whatever their gap; on the
    drops' ring lattice they lie on the circle to O(dx^2 / a)), and each reliable row
    fits a parabola to those within ``support`` + 0.6 dx of it (:func:`_boundary_fit`;
    the points the neighbour list reaches), a height-function-like estimate in the row's
    frame (cf. Cummins, Francois & Kothe 2005 for VOF). The colour-function forms
    differentiate n^ = grad C / |grad C| over the band of 2h each side, so they read the
    rows behind the first ones as well: a steady circulation packs those against the
    interface at its inflow stagnation points and thins them at the outflow ones, and
    the colour curvature then sees a deformation the boundary does not have (imposed
    tangential traction at a = 6 dx: at t = 420 s a cos 2 theta curvature moment of
    -0.0014 where the drop's shape gives +0.009)."""
    off, pts, partner = _boundary_points(ptr, col, x_all, c_all, n, BOUNDARY_PAIR * dx,
                                         0.5 * dx)
    kappa, fitted = _boundary_fit(ptr, col, x_all, c_all, nhat, reliable, kappa_c, n, off,
                                  pts, partner, support + 0.6 * dx, support)
    return _fill_unfitted(ptr, col, reliable, kappa, fitted, n)


class InterfaceGeometry(Term):
    """Computes ``C``, ``gradC``, ``nhat``, ``reliable`` and ``kappa`` into the step context
    (the geometry stage), and keeps the particle shift from carrying particles across the
    interface (the move stage: :func:`sphehd.physics.shifting.tangential_near_interface`)."""
    name = "interface"

    def check(self, model):
        if model.numerics.curvature == "boundary" and model.dim != 2:
            raise ConfigError(f"numerics.curvature = 'boundary' is 2D only (this model is "
                              f"{model.dim}D); allowed here: 'corrected' (the default) "
                              f"or 'adami'")

    def geometry_stage(self, model, ctx):
        with model.timer("interface"):
            self._geometry(model, ctx)

    def shift(self, model, ctx, dr):
        return tangential_near_interface(ctx, dr, model) if dr is not None else None

    def _geometry(self, model, ctx):
        nl = ctx.nl
        n = nl.n
        g = ctx.ghosts
        c = (model.particles.phase == 1).astype(np.float64)
        C = shepard_colour(nl.ptr, nl.col, nl.x_all, c[ctx.src_all], n, model.w0, model.h,
                           model.kind)
        C_all = C[ctx.src_all]
        gradC = ops.gradient(nl.ptr, nl.col, nl.x_all, nl.Fij, C_all, ctx.vol_all, n,
                             ctx.Linv, True)
        mag = ops.row_norm(gradC)
        reliable = mag > 0.01 / model.h
        nhat = np.zeros_like(gradC)
        nhat[reliable] = gradC[reliable] / mag[reliable, None]
        R = g.reflection_signs()
        nhat_all = np.concatenate([nhat, R * nhat[g.src]])
        rel_all = reliable[ctx.src_all]
        form = adami_curvature if model.numerics.curvature == "adami" else corrected_curvature
        kappa = form(nl.ptr, nl.col, nl.x_all, nl.Fij, nhat_all, rel_all, ctx.vol_all, n)
        if model.numerics.curvature == "boundary":
            kappa = boundary_curvature(nl.ptr, nl.col, nl.x_all, c[ctx.src_all], nhat,
                                       reliable, kappa, n, model.dx, 2.0 * model.h)
        ctx.C = C
        ctx.C_all = C_all
        ctx.gradC = gradC
        ctx.nhat = nhat
        ctx.reliable = reliable
        ctx.kappa = kappa
        ctx.kappa_all = kappa[ctx.src_all]
        ctx.rel_all = rel_all
