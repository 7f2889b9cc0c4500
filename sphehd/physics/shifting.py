"""Particle shifting (Xu, Stansby & Laurence 2009; thesis; SPEC 6).

dr_i = alpha sum_j (r_ij / r_ij^3) r0^2 v_max dt, alpha = 0.05, r0 the initial spacing
dx, summed over fluid neighbours and ghosts (so walls repel). Shifting moves particles,
not the fluid: the fields they carry are corrected to the new positions by
psi += dr . grad psi (Xu et al. 2009). The interface-aware form (two phases): particles
with a reliable interface normal keep only the tangential part (I - n n) dr, so that
shifting does not carry particles across the interface (SPEC 6).
"""
from __future__ import annotations

import numpy as np

from .. import operators as ops


def xu_shift(model, ctx, vmax, dt):
    """Shift vectors dr, shape (n, dim)."""
    a = model.numerics.shift_alpha
    if a == 0.0 or vmax == 0.0:
        return None
    nl = ctx.nl
    s = ops.xu_shift_sum(nl.ptr, nl.col, nl.dx, nl.r, nl.n)
    return a * model.dx**2 * vmax * dt * s


def correct_fields(model, ctx, dr, fields_all):
    """psi_i += dr_i . grad psi_i for each (n_all,) array of ``fields_all``; returns them."""
    nl = ctx.nl
    out = []
    for f_all in fields_all:
        g = ops.gradient(nl.ptr, nl.col, nl.dx, nl.r, nl.dwdr, f_all, ctx.vol_all, nl.n,
                         ctx.Linv, True)
        out.append(f_all[: nl.n] + np.einsum("ij,ij->i", dr, g))
    return out


def tangential_near_interface(ctx, dr):
    """(I - n n) dr where the interface normal is reliable."""
    rel = ctx.reliable
    nh = ctx.nhat[rel]
    d = dr[rel]
    dr = dr.copy()
    dr[rel] = d - np.einsum("ij,ij->i", d, nh)[:, None] * nh
    return dr
