"""Heat conduction rho cp DT/Dt = div(k grad T) (SPEC 1; no viscous heating, no phase change).

The particles carry T (``particles.fields["T"]``); conduction uses the Laplacian-type
operator of :mod:`sphehd.operators` with the harmonic inter-particle mean of k (Cleary &
Monaghan 1999; Hu & Adams 2006), so the heat flux is continuous across the interface, and
mirror ghosts for the walls (SPEC 3): Dirichlet temperature (a value that varies linearly
along a wall included, e.g. a linear profile on insulated-wall problems' heated sides) or
Neumann (insulated).

* Explicit (default): T^(n+1) = T^n + dt L(T^n; k)/(rho cp) with the renormalised operator
  (exact for quadratic fields on a lattice), stable for dt <= c_visc h^2 min(rho cp / k)
  (SPEC 5, the thermal bound).
* Implicit (``implicit=True``): backward Euler, (V rho cp / dt) T^(n+1) - V L(T^(n+1)) =
  (V rho cp / dt) T^n with the operator renormalised row by row as the explicit one
  (each row divided by its factor keeps the matrix symmetric:
  :func:`sphehd.operators.backward_euler_system`; without it the diffusion is 0.8 %
  slow), an SPD Helmholtz system solved by CG + AMG through
  :func:`sphehd.linalg.solve` (SPEC 5: in V7-V8 the thermal bound can sit below the
  capillary one); no time-step bound.

This is the thermal stage of the step (SPEC 5 step 2); it runs before the electric stage
and the predictor, so the Marangoni force sees T^(n+1).
"""
from __future__ import annotations

import numpy as np

from .. import operators as ops
from ..errors import SimulationError
from ..linalg import LinearSolver
from .base import Term


class HeatConduction(Term):
    """The thermal stage. ``bcs``: side -> ScalarBC for T (sides not given: insulated).
    The particles carry T, which the shift corrects."""
    name = "heat"

    def __init__(self, bcs: dict, implicit=False, rtol=1e-8):
        self.bcs = dict(bcs)
        self.implicit = bool(implicit)
        self.solver = LinearSolver("heat", method="cg", rtol=rtol) if implicit else None

    def ghost_map(self, model, ctx):
        return ctx.ghosts.scalar_map(model.particles.x, self.bcs)

    def extended(self, model, ctx, T=None):
        """T on fluid particles and ghosts."""
        T = model.particles.fields["T"] if T is None else T
        return ctx.ghosts.extend(T, *self.ghost_map(model, ctx))

    def heat_stage(self, model, ctx):
        p = model.particles
        nl = ctx.nl
        n = nl.n
        dt = ctx.dt
        T = p.fields["T"]
        k_all = model.prop("k")[ctx.src_all]
        rhocp = p.rho * model.prop("cp")
        info = None
        with model.timer("heat"):
            sgn, off = self.ghost_map(model, ctx)
            if not self.implicit:
                T_all = ctx.ghosts.extend(T, sgn, off)
                lap = ops.laplacian(nl.ptr, nl.col, nl.x_all, nl.Fij, T_all[:, None], ctx.vol_all,
                                    k_all, n, model.dim, True)[:, 0]
                T_new = T + dt * lap / rhocp
            else:
                diag = p.vol * rhocp / dt
                A, extra, d = ops.backward_euler_system(nl, ctx.vol_all, k_all, ctx.src_all,
                                                        sgn, off, diag, model.dim)
                b = d * T - extra
                T_new, info = self.solver.solve(A, b, x0=T, b_scale=float(np.linalg.norm(b)))
        if not np.all(np.isfinite(T_new)):
            i = int(np.nonzero(~np.isfinite(T_new))[0][0])
            raise SimulationError("non-finite temperature", step=model.step_count + 1,
                                  t=model.time + dt, index=i, position=p.x[i])
        ctx.pending["T"] = T_new          # committed at the end of a successful step
        ctx.T_all = ctx.ghosts.extend(T_new, sgn, off)
        return info

    def carried_fields(self, model, ctx):
        """Fields that shifting must correct (name -> extended array): T^(n+1) of the
        heat stage."""
        return {"T": ctx.T_all if ctx.T_all is not None else self.extended(model, ctx)}

    def max_dt(self, model):
        if self.implicit:
            return np.inf, "thermal"
        k = model.prop("k")
        rho = model.particles.rho if model.particles.rho.any() else model.prop("rho")
        pos = k > 0
        if not pos.any():
            return np.inf, "thermal"
        ratio = float(np.min(rho[pos] * model.prop("cp")[pos] / k[pos]))
        return model.numerics.c_visc * model.h**2 * ratio, "thermal"

    # -- checkpoint state -------------------------------------------------------------
    def state(self) -> dict:
        """The implicit solver's state (warm start and AMG hierarchy); none when explicit."""
        return self.solver.state() if self.solver is not None else {}

    def set_state(self, st: dict) -> None:
        if self.solver is not None:
            self.solver.set_state(st)
