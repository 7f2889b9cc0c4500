"""Particle shifting (Xu, Stansby & Laurence 2009; thesis; SPEC 6).

dr_i = alpha sum_j (r_ij / r_ij^3) r0^2 v_max dt, alpha = 0.05, r0 the initial spacing
dx, summed over fluid neighbours and ghosts (so walls repel). Shifting moves particles,
not the fluid: the fields they carry are corrected to the new positions by
psi += dr . grad psi (Xu et al. 2009). The interface-aware form (two phases): particles
that could be carried across the interface keep only the tangential part (I - n n) dr
(SPEC 6). These are the particles with a particle of the other phase within
``numerics.interface_contact`` = 1.5 dx: making the whole band of reliable normals (2h
each side) tangential-only let voids open inside the Hysing bubble, which blew up at
t = 1.0-1.3 (resolutions 48 and 80), while with the contact band resolution 48 reaches
t = 1.5 with the centroid within 0.04 % of Basilisk.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

from .. import operators as ops
from ..kernels import F as kernel_F


def xu_shift(model, ctx, vmax, dt):
    """Shift vectors dr, shape (n, dim)."""
    a = model.numerics.shift_alpha
    if a == 0.0 or vmax == 0.0:
        return None
    nl = ctx.nl
    s = nl.xu if nl.xu is not None else ops.xu_shift_sum(nl.ptr, nl.col, nl.x_all, nl.n)
    return a * model.dx**2 * vmax * dt * s


def fickian_relax(x, move, dx, iterations=40, h_over_dx=1.5, kernel="wendland", beta=0.1):
    """Positions with the particles ``move`` (indices) moved ``iterations`` times down the
    gradient of the kernel sum C_i = dx^2 sum_j W_ij over all particles (Fickian shifting,
    dr = -D grad C with D = ``beta`` h^2 per iteration; Lind et al. 2012, J. Comput. Phys.
    231); the others stay. Evens out the number density where an arrangement was built
    or re-laid (the ring-lattice seam of the drop cases, the edges of a re-laid interface
    band: :mod:`sphehd.physics.relay`). Plain NumPy / SciPy, for a set-up step, not for
    every time step."""
    x = np.array(x, dtype=np.float64)
    move = np.asarray(move, dtype=np.int64)
    if move.size == 0 or iterations <= 0:
        return x
    h = h_over_dx * dx
    rc = 2.0 * h
    # the particles that can reach a moved one during the iterations
    reach = cKDTree(x).query_ball_point(x[move], rc + 0.5 * iterations * beta * h + dx)
    near = np.unique(np.concatenate([np.asarray(j, dtype=np.int64) for j in reach]
                                    + [move]))
    loc = np.searchsorted(near, move)
    is_moved = np.zeros(near.size, dtype=bool)
    is_moved[loc] = True
    for _ in range(iterations):
        xn = x[near]
        pairs = cKDTree(xn).query_pairs(rc, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = xn[i] - xn[j]
        f = (kernel_F(np.linalg.norm(d, axis=1), h, x.shape[1], kernel) * dx * dx)[:, None] * d
        grad = np.stack([np.bincount(i, f[:, k], near.size) - np.bincount(j, f[:, k], near.size)
                         for k in range(x.shape[1])], axis=1)
        x[near[is_moved]] -= beta * h * h * grad[is_moved]
    return x


def correct_fields(model, ctx, dr, fields_all):
    """psi_i += dr_i . grad psi_i (corrected gradient) for each (n_all,) array of
    ``fields_all``; returns them. All fields go through one pass over the neighbour list
    (three separate gradients took twice as long at 40k particles)."""
    nl = ctx.nl
    F = np.ascontiguousarray(np.stack([np.asarray(f, dtype=np.float64) for f in fields_all]))
    kern = _shift_correct_2d if nl.x_all.shape[1] == 2 else _shift_correct
    out = kern(nl.ptr, nl.col, nl.x_all, nl.Fij, F, ctx.vol_all, nl.n, ctx.Linv,
               np.ascontiguousarray(dr))
    return [out[c] for c in range(out.shape[0])]


@njit(parallel=True, cache=True)
def _shift_correct(ptr, col, x_all, Fij, F, vol_all, n, Linv, dr):
    """out[c, i] = F[c, i] + dr_i . L_i sum_j V_j (F[c, j] - F[c, i]) dW_ij/r_ij x_ij,
    the same sums as :func:`sphehd.operators.gradient` with the correction on. The
    fields of a row are done one after the other while its neighbour data is in cache."""
    nf = F.shape[0]
    dim = x_all.shape[1]
    out = np.empty((nf, n))
    for i in prange(n):
        for c in range(nf):
            fi = F[c, i]
            g0 = 0.0
            g1 = 0.0
            g2 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = col[k]
                f = vol_all[j] * (F[c, j] - fi) * Fij[k]
                g0 += f * (x_all[i, 0] - x_all[col[k], 0])
                if dim > 1:
                    g1 += f * (x_all[i, 1] - x_all[col[k], 1])
                if dim > 2:
                    g2 += f * (x_all[i, 2] - x_all[col[k], 2])
            s = fi
            for a in range(dim):
                ga = Linv[i, a, 0] * g0
                if dim > 1:
                    ga += Linv[i, a, 1] * g1
                if dim > 2:
                    ga += Linv[i, a, 2] * g2
                s += dr[i, a] * ga
            out[c, i] = s
    return out


@njit(parallel=True, cache=True)
def _shift_correct_2d(ptr, col, x_all, Fij, F, vol_all, n, Linv, dr):
    """2D path of :func:`_shift_correct`: the pair weight once per pair, then the fields."""
    nf = F.shape[0]
    out = np.empty((nf, n))
    for i in prange(n):
        for c in range(nf):
            out[c, i] = 0.0
        for c in range(nf):
            fi = F[c, i]
            g0 = 0.0
            g1 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                f = vol_all[col[k]] * (F[c, col[k]] - fi) * Fij[k]
                g0 += f * (x_all[i, 0] - x_all[col[k], 0])
                g1 += f * (x_all[i, 1] - x_all[col[k], 1])
            out[c, i] = fi + dr[i, 0] * (Linv[i, 0, 0] * g0 + Linv[i, 0, 1] * g1) \
                + dr[i, 1] * (Linv[i, 1, 0] * g0 + Linv[i, 1, 1] * g1)
    return out


@njit(parallel=True, cache=True)
def next_to_other_phase(ptr, col, x_all, phase_all, n, dist, rows):
    """True for the particles of ``rows`` (a boolean mask) with a particle of the other
    phase closer than ``dist``; False elsewhere. The phase test comes first, so the
    distance is computed only for mixed pairs (with the mask of the reliable band: 2.4
    -> 0.07 ms against testing the distance of every pair of every row, SD1 at 240)."""
    out = np.zeros(n, dtype=np.bool_)
    d2 = dist * dist
    for i in prange(n):
        if not rows[i]:
            continue
        ph = phase_all[i]
        for k in range(ptr[i], ptr[i + 1]):
            if phase_all[col[k]] != ph and ops.pair_r2(x_all, i, col[k]) < d2:
                out[i] = True
                break
    return out


def tangential_near_interface(ctx, dr, model):
    """(I - n n) dr for the particles that could cross the interface: those with a reliable
    normal and a particle of the other phase within ``numerics.interface_contact`` dx."""
    nl = ctx.nl
    rel = next_to_other_phase(nl.ptr, nl.col, nl.x_all, model.particles.phase[ctx.src_all],
                              nl.n, model.numerics.interface_contact * model.dx,
                              ctx.reliable)
    nh = ctx.nhat[rel]
    d = dr[rel]
    dr = dr.copy()
    dr[rel] = d - np.einsum("ij,ij->i", d, nh)[:, None] * nh
    return dr
