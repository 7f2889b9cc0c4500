"""Capillary force, continuum surface force (Brackbill, Kothe & Zemach 1992; SPEC 1-2):
f_s = gamma kappa n delta_s = gamma kappa grad C (normal part; the tangential Marangoni
part grad_s gamma delta_s is a separate term).

Balanced force (SPEC 2; Francois et al. 2006 in the VOF setting): the force per unit mass
is discretised with the very operator of the pressure force, G(gamma kappa C; 1/rho)
(:func:`sphehd.operators.weighted_gradient`, Bonet-Lok corrected), with the pair
curvature kappa_ij the mean of the reliable curvatures of i and j:

    a_s,i = L_i (1/V_i) sum_j (V_i^2 + V_j^2)/(rho_i + rho_j) gamma kappa_ij (C_j - C_i) grad_i W_ij.

A pressure p = p_0 + gamma kappa C then cancels it exactly, so a static drop can hold the
Laplace jump without spurious currents driven by a mismatch of discretisations. The factor
2/(rho_i + rho_j) is the density-weighted delta of Brackbill (1992), 2 rho_i/(rho_d + rho_b)
divided by rho_i, across the interface; it keeps the light phase from being
over-accelerated at density ratios near 1000.

Time-step bound (SPEC 5; Brackbill 1992): dt <= C_cap sqrt(rho_mean dx^3 / (2 pi gamma)).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .. import operators as ops
from .base import Term


@njit(cache=True, inline="always")
def _csf_row(ptr, col, x_all, Fij, C_all, kappa_all, rel_all, vol_all, rho_all, gamma_all, Linv,
             i, out, dim):
    g = ops.stack_vector(3, np.float64)
    for a in range(dim):
        g[a] = 0.0
    vi2 = vol_all[i] * vol_all[i]
    for k in range(ptr[i], ptr[i + 1]):
        j = col[k]
        dc = C_all[j] - C_all[i]
        if dc == 0.0:
            continue
        if rel_all[i] and rel_all[j]:
            kij = 0.5 * (kappa_all[i] + kappa_all[j])
        elif rel_all[i]:
            kij = kappa_all[i]
        elif rel_all[j]:
            kij = kappa_all[j]
        else:
            continue
        gij = 0.5 * (gamma_all[i] + gamma_all[j])
        f = (vi2 + vol_all[j] * vol_all[j]) / (rho_all[i] + rho_all[j]) * gij * kij \
            * dc * Fij[k]
        for a in range(dim):
            g[a] += f * (x_all[i, a] - x_all[j, a])
    for a in range(dim):
        g[a] /= vol_all[i]
    ops.apply_correction(Linv, i, g, True, out, dim)


@njit(parallel=True, cache=True)
def csf_balanced(ptr, col, x_all, Fij, C_all, kappa_all, rel_all, vol_all, rho_all, gamma_all,
                 n, Linv):
    """The balanced capillary acceleration a_s (module docstring), shape (n, dim), with the
    pair curvature from the rows of ``rel_all`` (reliable normals) and the pair surface
    tension the mean of ``gamma_all``; (n_all,) inputs."""
    dim = x_all.shape[1]
    ops.check_dim(dim)
    out = np.empty((n, dim))
    for i in prange(n):
        if dim == 2:
            _csf_row(ptr, col, x_all, Fij, C_all, kappa_all, rel_all, vol_all, rho_all,
                     gamma_all, Linv, i, out, 2)
        else:
            _csf_row(ptr, col, x_all, Fij, C_all, kappa_all, rel_all, vol_all, rho_all,
                     gamma_all, Linv, i, out, 3)
    return out


class SurfaceTension(Term):
    """Normal capillary force with surface tension ``gamma`` [N/m], or
    gamma(T) = gamma + gamma_T (T - T0) (Eotvos rule, SPEC 1) when ``gamma_T`` is given and
    the particles carry T (the pair value gamma_ij is the mean of the two particles')."""
    name = "surface_tension"

    def __init__(self, gamma, gamma_T=0.0, T0=0.0):
        self.gamma = float(gamma)
        self.gamma_T = float(gamma_T)
        self.T0 = float(T0)

    def gamma_of(self, model, ctx=None):
        """Per-particle surface tension (extended to ghosts when ``ctx`` is given)."""
        n = model.particles.n
        if self.gamma_T == 0.0:
            g = np.full(n, self.gamma)
        else:
            # T^(n+1) of this step's thermal stage when it ran, else the particles' T
            T = model.particles.fields["T"] if ctx is None else \
                ctx.pending.get("T", model.particles.fields["T"])
            g = self.gamma + self.gamma_T * (T - self.T0)
        return g[ctx.src_all] if ctx is not None else g

    def acceleration(self, model, ctx):
        nl = ctx.nl
        return csf_balanced(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.C_all, ctx.kappa_all,
                            ctx.rel_all, ctx.vol_all, ctx.rho_all, self.gamma_of(model, ctx),
                            nl.n, ctx.Linv)

    def max_dt(self, model):
        gmax = self.gamma if self.gamma_T == 0.0 else float(np.max(self.gamma_of(model)))
        if gmax <= 0:
            return np.inf, "capillary"
        rho_mean = float(np.mean([f.rho for f in model.fluids]))
        return model.numerics.c_cap * np.sqrt(rho_mean * model.dx**3 /
                                              (2 * np.pi * gmax)), "capillary"
