"""Particle shifting (Xu, Stansby & Laurence 2009; thesis; SPEC 6).

dr_i = alpha sum_j (r_ij / r_ij^3) r0^2 v_max dt, alpha = 0.05, r0 the initial spacing
dx, summed over fluid neighbours and ghosts (so walls repel). Shifting moves particles,
not the fluid: the fields they carry are corrected to the new positions by
psi += dr . grad psi (Xu et al. 2009). The interface-aware form (two phases): particles
that could be carried across the interface keep only the tangential part (I - n n) dr
(SPEC 6). By default these are only the particles with a particle of the other phase
within 1.5 dx (``interface_shift_band = "contact"``); making the whole band of reliable
normals (2h each side) tangential-only let voids open inside the Hysing bubble, which
blew up at t = 1.0-1.3 (resolutions 48 and 80), while with the contact band resolution 48
reaches t = 1.5 with the centroid within 0.04 % of Basilisk.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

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


@njit(parallel=True, cache=True)
def next_to_other_phase(ptr, col, r, phase_all, n, dist):
    """True for particles with a particle of the other phase closer than ``dist``."""
    out = np.zeros(n, dtype=np.bool_)
    for i in prange(n):
        for k in range(ptr[i], ptr[i + 1]):
            if r[k] < dist and phase_all[col[k]] != phase_all[i]:
                out[i] = True
                break
    return out


def tangential_near_interface(ctx, dr, model=None):
    """(I - n n) dr for the particles that could cross the interface: those with a reliable
    normal (``interface_shift_band = "reliable"``, the band of 2h each side) or only those
    with a particle of the other phase within ``interface_contact`` dx (``"contact"``)."""
    rel = ctx.reliable
    if model is not None and model.numerics.interface_shift_band == "contact":
        nl = ctx.nl
        near = next_to_other_phase(nl.ptr, nl.col, nl.r, model.particles.phase[ctx.src_all],
                                   nl.n, model.numerics.interface_contact * model.dx)
        rel = rel & near
    nh = ctx.nhat[rel]
    d = dr[rel]
    dr = dr.copy()
    dr[rel] = d - np.einsum("ij,ij->i", d, nh)[:, None] * nh
    return dr
