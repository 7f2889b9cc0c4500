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

``numerics.viscous_form = "full"`` adds the missing part of div(mu (grad v + grad v^T)):
div(mu grad v^T)_a = sum_b (d_a v_b)(d_b mu) + mu d_a (div v), of which the first term is
kept (div v = 0), with grad v and grad mu Bonet-Lok corrected difference gradients and
the force divided by rho_i. ``"full_weighted"`` instead divides grad mu by the pair
density (rho_i + rho_j)/2, the weighting of the pressure force: stable at density ratio
1000 where ``"full"`` is not at the viscous time step (Hysing TC2), but it under-weights
the term on the light side (TC1 rise velocity at t = 0.5: +9.5 % against +0.3 % for
``"full"`` and +15 % for ``"hu_adams"``, resolution 32). It is non-zero
only where mu varies (SPEC 2 asks to measure both on Hysing TC1).

Time-step bound (SPEC 5): dt <= 0.125 h^2 min(rho/mu) (Morris, Fox & Zhu 1997).

``numerics.viscous_implicit``: the div(mu grad v) part is taken by backward Euler, one SPD
Helmholtz system per velocity component, (V rho / dt) v* - V L(v*; mu) = (V rho / dt)
v_pred, with the velocity ghosts folded in (no-slip, free-slip and moving walls) and the
operator scaled by the median renormalisation factor of the explicit one (as the implicit
heat step); solved by CG + AMG through :func:`sphehd.linalg.solve`. It removes the viscous
bound for ``viscous_form = "hu_adams"``; the extra grad(mu).grad(v)^T term of the full
forms stays explicit and keeps its bound 0.125 h^2 min(rho)/max(mu).
"""
from __future__ import annotations

import numpy as np

from .. import operators as ops


class Viscosity:
    name = "viscous"

    def __init__(self):
        from ..linalg import LinearSolver
        self.solver = LinearSolver("viscous", method="cg", rtol=1e-8)   # implicit mode only

    def acceleration(self, model, ctx):
        nl = ctx.nl
        if model.numerics.viscous_implicit:
            acc = np.zeros((nl.n, model.dim))
        else:
            lap = ops.laplacian(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.v_all, ctx.vol_all,
                                ctx.mu_all, nl.n, model.dim, True)
            acc = lap / ctx.rho_all[: nl.n, None]
        form = model.numerics.viscous_form
        # with one viscosity in every phase grad(mu) = 0: the term is skipped
        if form in ("full", "full_weighted") and len({f.mu for f in model.fluids}) > 1:
            if form == "full":
                gmu = ops.gradient(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.mu_all,
                                   ctx.vol_all, nl.n, ctx.Linv, True) / ctx.rho_all[:nl.n, None]
            else:
                # grad(mu)/rho in the density-weighted pair form of the pressure force
                # (pair weight 2/(rho_i + rho_j)): with 1/rho_i the term on light particles
                # next to a heavy viscous phase is ~mu_b/(rho_d h^2) stiff, and Hysing TC2
                # (density ratio 1000) blew up within 0.14 s at the viscous time step.
                gmu = ops.weighted_gradient(nl.ptr, nl.col, nl.x_all, nl.Fij,
                                            ctx.mu_all, ctx.vol_all, 1.0 / ctx.rho_all, nl.n,
                                            ctx.Linv, True)
            if ops.max_norm(gmu) > 0:
                extra = np.zeros_like(acc)
                for b in range(model.dim):
                    gvb = ops.gradient(nl.ptr, nl.col, nl.x_all, nl.Fij,
                                       np.ascontiguousarray(ctx.v_all[:, b]), ctx.vol_all,
                                       nl.n, ctx.Linv, True)
                    extra += gvb * gmu[:, b:b + 1]          # (d_a v_b)(d_b mu)/rho
                acc += extra
        return acc

    def implicit_step(self, model, ctx, v_pred, dt):
        """Backward-Euler viscous step of the predicted velocity; returns (v*, [infos])."""
        p = model.particles
        diag = p.vol * p.rho / dt
        out = np.empty_like(v_pred)
        infos = []
        for c in range(model.dim):
            A, extra = ops.backward_euler_system(ctx.nl, ctx.vol_all, ctx.mu_all, ctx.src_all,
                                                 ctx.vsign[:, c], ctx.voff[:, c], diag,
                                                 model.dim)
            b = diag * v_pred[:, c] - extra
            # one solver for the components: their matrices differ only where the ghost
            # signs do (free-slip walls), so the hierarchy serves as a preconditioner of each
            x, info = self.solver.solve(A, b, x0=v_pred[:, c],
                                        b_scale=float(np.linalg.norm(b)))
            out[:, c] = x
            infos.append(info)
        return out, infos

    def max_dt(self, model):
        if model.numerics.viscous_implicit:
            if model.numerics.viscous_form == "hu_adams" or len(model.fluids) == 1:
                return np.inf, "viscous"
            return model.numerics.c_visc * model.h**2 * min(f.rho for f in model.fluids) / \
                max(f.mu for f in model.fluids), "viscous(explicit part)"
        mu = model.prop("mu")
        rho = model.particles.rho if model.particles.rho.any() else model.prop("rho")
        pos = mu > 0
        if not pos.any():
            return np.inf, "viscous"
        ratio = float(np.min(rho[pos] / mu[pos]))
        if model.numerics.viscous_form == "full" and len(model.fluids) > 1:
            # the grad(mu).grad(v)^T term divided by the light phase's density acts with the
            # heavier phase's viscosity: bound with min(rho)/max(mu) (Hysing TC1 at
            # resolution 80 blew up at t = 0.91 without it)
            ratio = min(ratio, min(f.rho for f in model.fluids) /
                        max(f.mu for f in model.fluids))
        return model.numerics.c_visc * model.h**2 * ratio, "viscous"
