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

``numerics.viscous_implicit``: the viscous term is taken by backward Euler (or the theta
scheme, ``numerics.viscous_theta``; 0.5 is Crank-Nicolson), one SPD Helmholtz system
per velocity component, (V rho / dt) v* - V L(v*; mu) = (V rho / dt) v_pred, with the
velocity ghosts folded in (no-slip, free-slip and moving walls) and the operator
renormalised row by row as the explicit one
(:func:`sphehd.operators.backward_euler_system`, as the implicit heat step); solved by
CG + AMG through :func:`sphehd.linalg.solve`. It removes the viscous bound. With the
full forms the grad(mu).grad(v)^T term couples the components and is taken implicitly
too: one coupled system for all components, solved by GMRES with each component's
Helmholtz AMG cycle as the block preconditioner (:func:`sphehd.linalg.solve_coupled`),
so no viscous bound remains either. Measured on V8 at 40 (docs/status.md):
D at t = 1 s at the capillary step is 9 % below the explicit run with backward Euler and
3 % above it with Crank-Nicolson.
"""
from __future__ import annotations

import numpy as np

from .. import operators as ops
from ..linalg import LinearSolver, ParallelMatrix, solve_coupled
from .base import Term


class Viscosity(Term):
    name = "viscous"

    def __init__(self):
        self.solver = LinearSolver("viscous", method="cg", rtol=1e-8)   # implicit mode only

    def acceleration(self, model, ctx):
        nl = ctx.nl
        weight = 1.0
        if model.numerics.viscous_implicit:
            # implicit_step takes the weight theta at the new velocity, this the rest
            weight = 1.0 - model.numerics.viscous_theta
            if weight == 0.0:
                return None
        lap = ops.laplacian(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.v_all, ctx.vol_all,
                            ctx.mu_all, nl.n, model.dim, True)
        acc = lap / ctx.rho_all[: nl.n, None]
        gmu = self.grad_mu(model, ctx)
        if gmu is not None:
            acc += self.transpose_term(model, ctx, ctx.v_all, gmu)
        return weight * acc

    @staticmethod
    def grad_mu(model, ctx):
        """grad(mu)/rho of the full forms (None for ``hu_adams``, for one viscosity in
        every phase, where grad(mu) = 0, and where it vanishes)."""
        form = model.numerics.viscous_form
        if form not in ("full", "full_weighted") or len({f.mu for f in model.fluids}) <= 1:
            return None
        # once per step: Crank-Nicolson asks for it in acceleration and implicit_step
        if ctx.grad_mu is not None:
            return ctx.grad_mu[0]
        nl = ctx.nl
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
        gmu = gmu if ops.max_norm(gmu) > 0 else None
        ctx.grad_mu = (gmu,)
        return gmu

    @staticmethod
    def transpose_term(model, ctx, v_all, gmu):
        """sum_b (d_a v_b) gmu_b: the grad(mu).grad(v)^T part of the full forms, for the
        velocities ``v_all`` (fluid and ghost particles)."""
        nl = ctx.nl
        out = np.zeros((nl.n, model.dim))
        for b in range(model.dim):
            gvb = ops.gradient(nl.ptr, nl.col, nl.x_all, nl.Fij,
                               np.ascontiguousarray(v_all[:, b]), ctx.vol_all,
                               nl.n, ctx.Linv, True)
            out += gvb * gmu[:, b:b + 1]          # (d_a v_b)(d_b mu)/rho
        return out

    def implicit_step(self, model, ctx, v_pred, dt):
        """Backward-Euler viscous step of the predicted velocity with
        ``numerics.viscous_implicit`` (else v_pred as it is); returns (v*, [infos]).

        With ``hu_adams`` (or one viscosity) one SPD system per component. With the full
        forms the grad(mu).grad(v)^T term couples the components: the step solves
        (V rho/dt) v - V L(v) - V rho G(v) = (V rho/dt) v_pred for all components at
        once (GMRES, each component's Helmholtz AMG cycle as the preconditioner), so the
        full forms have no viscous bound either.

        With ``numerics.viscous_theta`` = theta < 1 (0.5: Crank-Nicolson) the term is
        split as theta at v* and 1 - theta at v^n (the latter in :meth:`acceleration`):
        divided by theta, the implicit part is this step with dt replaced by theta dt."""
        if not model.numerics.viscous_implicit:
            return v_pred, []
        with model.timer("viscous_implicit"):
            return self._implicit_step(model, ctx, v_pred, model.numerics.viscous_theta * dt)

    def _implicit_step(self, model, ctx, v_pred, dt):
        """:meth:`implicit_step` with the implicit weight folded into ``dt``."""
        p = model.particles
        n, dim = v_pred.shape
        diag = p.vol * p.rho / dt
        systems = [ops.backward_euler_system(ctx.nl, ctx.vol_all, ctx.mu_all, ctx.src_all,
                                             ctx.vsign[:, c], ctx.voff[:, c], diag, dim)
                   for c in range(dim)]
        gmu = self.grad_mu(model, ctx)
        if gmu is None:
            out = np.empty_like(v_pred)
            infos = []
            for c, (A, extra, d) in enumerate(systems):
                b = d * v_pred[:, c] - extra
                # one solver for the components: their matrices differ only where the
                # ghost signs do (free-slip walls), so the hierarchy serves each
                x, info = self.solver.solve(A, b, x0=v_pred[:, c],
                                            b_scale=float(np.linalg.norm(b)))
                out[:, c] = x
                infos.append(info)
            return out, infos
        g = ctx.ghosts
        # rows divided by their renormalisation factors (see ops.backward_euler_system):
        # d = diag / s, so V rho / s = d dt
        vrho = [d * dt for _, _, d in systems]
        zeros_g = np.zeros_like(ctx.voff)
        ops_A = [ParallelMatrix(A) for A, _, _ in systems]

        def ext(u, off):
            return g.extend(u, ctx.vsign, off)

        def apply(u):
            U = u.reshape(dim, n).T
            G = self.transpose_term(model, ctx, ext(np.ascontiguousarray(U), zeros_g), gmu)
            return np.concatenate([ops_A[c].matvec(np.ascontiguousarray(U[:, c]))
                                   - vrho[c] * G[:, c] for c in range(dim)])

        G0 = self.transpose_term(model, ctx, ext(np.zeros_like(v_pred), ctx.voff), gmu)
        b = np.concatenate([systems[c][2] * v_pred[:, c] - systems[c][1] + vrho[c] * G0[:, c]
                            for c in range(dim)])
        x, info = solve_coupled(apply, systems[0][0], b, v_pred.T.ravel().copy(),
                                self.solver, b_scale=float(np.linalg.norm(b)))
        return np.ascontiguousarray(x.reshape(dim, n).T), [info]

    def max_dt(self, model):
        if model.numerics.viscous_implicit:
            return np.inf, "viscous"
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

    # -- checkpoint state -------------------------------------------------------------
    def state(self) -> dict:
        """The implicit solver's state (warm start and AMG hierarchy)."""
        return self.solver.state()

    def set_state(self, st: dict) -> None:
        self.solver.set_state(st)
