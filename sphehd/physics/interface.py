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
  kernel support;
* delta_s = |grad C|.

Ghosts: colour is Neumann (copied), the normal is reflected (SPEC 3).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .. import operators as ops
from ..kernels import kernel_consts, w_of_q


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


@njit(parallel=True, cache=True)
def corrected_curvature(ptr, col, x_all, Fij, nhat_all, rel_all, vol_all, n):
    """kappa_i = -tr(B_i^-1 G_i) over reliable neighbours, with
    G_ab = sum_j V_j dW_a (n^_j - n^_i)_b and B the Bonet-Lok matrix of the same truncated
    neighbourhood: exact for a linear normal field even where the band of reliable
    normals cuts the kernel support (the band edges, where the Adami form is biased)."""
    dim = x_all.shape[1]
    kappa = np.zeros(n)
    for i in prange(n):
        if not rel_all[i]:
            continue
        G = np.zeros((dim, dim))
        B = np.zeros((dim, dim))
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if not rel_all[j]:
                continue
            f = vol_all[j] * Fij[k]
            for a in range(dim):
                for b in range(dim):
                    G[a, b] += f * (x_all[i, a] - x_all[col[k], a]) * (nhat_all[j, b] - nhat_all[i, b])
                    B[a, b] -= f * (x_all[i, a] - x_all[col[k], a]) * (x_all[i, b] - x_all[col[k], b])
        Binv = np.zeros((dim, dim))
        ops._inv_small(B, Binv)
        s = 0.0
        for a in range(dim):
            for b in range(dim):
                s += Binv[a, b] * G[b, a]
        kappa[i] = -s
    return kappa


@njit(parallel=True, cache=True)
def smooth_curvature(ptr, col, w, kappa_all, weight_all, rel_all, n, w0):
    """kappa~_i = sum_j kappa_j d_j W_ij / sum_j d_j W_ij over reliable j (self included),
    d = |grad C|: a delta-weighted Shepard average that damps the particle-scale noise of
    the curvature on disordered interfaces (it grows like R/dx)."""
    out = np.zeros(n)
    for i in prange(n):
        if not rel_all[i]:
            continue
        s = w0 * weight_all[i] * kappa_all[i]
        d = w0 * weight_all[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if rel_all[j]:
                s += w[k] * weight_all[j] * kappa_all[j]
                d += w[k] * weight_all[j]
        out[i] = s / d if d > 0.0 else kappa_all[i]
    return out


class InterfaceGeometry:
    """Computes ``C``, ``gradC``, ``nhat``, ``reliable`` and ``kappa`` into the step context."""
    name = "interface"

    def __call__(self, model, ctx):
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
        if model.numerics.curvature_smoothing:
            kappa = smooth_curvature(nl.ptr, nl.col, nl.w, kappa[ctx.src_all],
                                     mag[ctx.src_all], rel_all, n, model.w0)
        ctx.C = C
        ctx.C_all = C_all
        ctx.gradC = gradC
        ctx.nhat = nhat
        ctx.reliable = reliable
        ctx.kappa = kappa
        ctx.kappa_all = kappa[ctx.src_all]
        ctx.rel_all = rel_all
