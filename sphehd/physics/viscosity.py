"""Viscous force, Hu & Adams (2006) inter-particle form (SPEC 2).

a_i = (1/m_i) sum_j (V_i^2 + V_j^2) mu~_ij (v_i - v_j) (1/r_ij) dW/dr,
mu~_ij = 2 mu_i mu_j / (mu_i + mu_j) (harmonic mean).

This equals (1/rho_i) L_i(v; mu) of :func:`sphehd.operators.laplacian` and models
div(mu grad v): the term grad mu . grad v^T, non-zero only where the viscosity jumps,
is dropped (exact for a single fluid, where div(grad v^T) = grad div v = 0).
Ghost velocities (no-slip, free-slip, moving wall) come from the mirror rules of SPEC 3.

The operator is renormalised by its discrete second moment (see
:func:`sphehd.operators.laplacian`): without it the kernel-sum error at h = 1.5 dx makes the
Poiseuille centre-line speed 0.8 % too high at every resolution.

Time-step bound (SPEC 5): dt <= 0.125 h^2 min(rho/mu) (Morris, Fox & Zhu 1997).
"""
from __future__ import annotations

import numpy as np

from .. import operators as ops


class Viscosity:
    name = "viscous"

    def acceleration(self, model, ctx):
        nl = ctx.nl
        lap = ops.laplacian(nl.ptr, nl.col, nl.r, nl.dwdr, ctx.v_all, ctx.vol_all,
                            ctx.mu_all, nl.n, model.dim, True)
        return lap / ctx.rho_all[: nl.n, None]

    def max_dt(self, model):
        mu = model.prop("mu")
        rho = model.particles.rho if model.particles.rho.any() else model.prop("rho")
        pos = mu > 0
        if not pos.any():
            return np.inf, "viscous"
        return model.numerics.c_visc * model.h**2 * float(np.min(rho[pos] / mu[pos])), "viscous"
