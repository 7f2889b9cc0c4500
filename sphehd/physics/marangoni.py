"""Thermocapillary (Marangoni) force, the tangential part of the CSF (Brackbill, Kothe &
Zemach 1992; SPEC 1-2):

    f_M = (I - n n) grad gamma delta_s,  grad gamma = gamma_T grad T,  delta_s = |grad C|,

a separate term from the normal part gamma kappa n delta_s
(:mod:`sphehd.physics.surface_tension`). grad T is the Bonet-Lok corrected difference
gradient with the temperature's mirror ghosts (exact for a linear T field), and n, |grad C|
comes from the interface geometry stage; written as grad gamma |grad C| - (grad gamma .
grad C) grad C / |grad C| it acts wherever grad C != 0 (no reliability cut-off needed:
it vanishes with |grad C|), and is divided by rho_i. With T from the thermal stage of
the same step (T^(n+1), SPEC 5 order).
"""
from __future__ import annotations

import numpy as np

from .. import operators as ops
from .base import Term


class Marangoni(Term):
    """Thermocapillary force with gamma_T = d gamma / dT [N/(m K)]; ``heat`` is the
    model's :class:`sphehd.physics.heat.HeatConduction` (its T ghosts)."""
    name = "marangoni"

    def __init__(self, gamma_T, heat):
        self.gamma_T = float(gamma_T)
        self.conduction = heat

    def force(self, model, ctx):
        """f_M per unit volume, shape (n, dim)."""
        nl = ctx.nl
        T_all = ctx.T_all
        if T_all is None:
            T_all = self.conduction.extended(model, ctx)
        gT = ops.gradient(nl.ptr, nl.col, nl.x_all, nl.Fij, T_all, ctx.vol_all, nl.n,
                          ctx.Linv, True)
        gs = self.gamma_T * gT
        gC = ctx.gradC
        delta = np.sqrt((gC**2).sum(axis=1))
        # (I - n n) grad gamma |grad C| = grad gamma |grad C| - (grad gamma . grad C) grad C / |grad C|,
        # bounded by |grad gamma| |grad C|, so it is applied at every particle with
        # grad C != 0: the Morris cut-off of the normals would drop 0.3 % of the integral
        # of delta_s at the band edges
        safe = np.where(delta > 0, delta, 1.0)
        f = gs * delta[:, None] - (np.einsum("ij,ij->i", gs, gC) / safe)[:, None] * gC
        return f

    def acceleration(self, model, ctx):
        return self.force(model, ctx) / model.particles.rho[:, None]
