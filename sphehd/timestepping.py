"""The projection step: fixed, named stages in one place (DESIGN principle 3; SPEC 5).

1. ghosts and neighbours; density and volume from positions (Hu & Adams 2006),
   correction matrices, ghost velocities                       [``prepare``]
2-3. field stages: terms with a ``stage(model, ctx)`` method, in the order of
   ``model.terms`` (heat conduction of :mod:`sphehd.physics.heat` first, then the
   potential solve of :mod:`sphehd.physics.electric`); ``ctx.dt`` is the step
4. predictor  v* = v^n + dt sum(active term accelerations)
5. PPE        div(grad p / rho) = div v* / dt                   [physics.pressure]
6. corrector  v^(n+1) = v* - dt G(p; 1/rho)
   move       x^(n+1) = x^n + dt (v^n + v^(n+1)) / 2 + dr      [physics.shifting]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import operators as ops
from .boundaries import Ghosts, make_ghosts
from .errors import SimulationError
from .model import StepInfo
from .neighbors import NeighborList, build_neighbors
from .physics import pressure, shifting


@dataclass(eq=False)
class StepContext:
    """Arrays shared by the stages of one step (extended = fluid followed by ghosts)."""
    ghosts: Ghosts
    x_all: np.ndarray
    src_all: np.ndarray
    nl: NeighborList
    vol_all: np.ndarray
    rho_all: np.ndarray
    mu_all: np.ndarray
    Linv: np.ndarray
    vsign: np.ndarray
    voff: np.ndarray
    v_all: np.ndarray


def prepare(model) -> StepContext:
    """Stage 1 at the current positions."""
    p = model.particles
    n = p.n
    with model.timer("ghosts"):
        ghosts = make_ghosts(p.x, model.box, model.rc)
        x_all = np.concatenate([p.x, ghosts.x])
        src_all = ghosts.src_all
    with model.timer("neighbours"):
        nl = build_neighbors(x_all, n, model.h, model.kind, model.rc, model.workspace,
                             w0=model.w0, shift_sums=model.numerics.shift_alpha != 0.0)
    with model.timer("properties"):
        sumw = nl.sumw
        p.vol = 1.0 / sumw
        p.rho = p.m * sumw
        vol_all = p.vol[src_all]
        rho_all = p.rho[src_all]
        mu_all = model.prop("mu")[src_all]
        Linv = ops.correction_matrices(nl.ptr, nl.col, nl.x_all, nl.Fij, vol_all, n)
        vsign, voff = ghosts.vector_map(p.x, model.bcs.velocity)
        v_all = ghosts.extend(p.v, vsign, voff)
    ctx = StepContext(ghosts=ghosts, x_all=x_all, src_all=src_all, nl=nl, vol_all=vol_all,
                      rho_all=rho_all, mu_all=mu_all, Linv=Linv, vsign=vsign, voff=voff,
                      v_all=v_all)
    if model.geometry is not None:
        with model.timer("interface"):
            model.geometry(model, ctx)
    return ctx


def projection_step(model, dt: float, limiter: str) -> StepInfo:
    p = model.particles
    model.ctx = None          # the last step's context (its matrix patterns) goes first
    ctx = prepare(model)
    model.ctx = ctx
    ctx.dt = dt
    ctx.pending = {}      # new values of carried fields, committed when the step succeeds
    solves = []
    # 2-3. field stages (their solves are logged with the PPE's)
    for term in model.terms:
        stage = getattr(term, "stage", None)
        if stage is not None:
            info_stage = stage(model, ctx)
            if info_stage is not None:
                solves.append(info_stage)
    # 4. predictor
    with model.timer("forces"):
        acc = np.zeros_like(p.v)
        for term in model.terms:
            if hasattr(term, "acceleration"):
                acc += term.acceleration(model, ctx)
        v_star = p.v + dt * acc
    for term in model.terms:
        if model.numerics.viscous_implicit and hasattr(term, "implicit_step"):
            with model.timer("viscous_implicit"):
                v_star, infos = term.implicit_step(model, ctx, v_star, dt)
            solves.extend(infos)
    # 5. pressure Poisson equation
    with model.timer("assembly"):
        A, b, pmap_parts, _ = pressure.assemble_ppe(model, ctx, v_star, dt)
    singular = not pressure.has_dirichlet(model)
    vmax_star = ops.max_norm(v_star)
    b_scale = float(np.linalg.norm(p.vol)) * max(vmax_star, 1e-300) / (model.h * dt)
    pres, info = model.ppe.solve(A, b, nullspace_constant=singular, weights=p.vol,
                                 b_scale=b_scale)
    model.timings["amg_setup"] = model.timings.get("amg_setup", 0.0) + info.setup_s
    model.timings["solve"] = model.timings.get("solve", 0.0) + info.solve_s
    # 6. corrector and move
    with model.timer("correct"):
        v_new = v_star + dt * pressure.pressure_acceleration(model, ctx, pres, pmap_parts)
    with model.timer("move"):
        if not np.all(np.isfinite(v_new)):
            i = int(np.nonzero(~np.isfinite(v_new).all(axis=1))[0][0])
            raise SimulationError("non-finite velocity", step=model.step_count + 1,
                                  t=model.time + dt, index=i, position=p.x[i])
        x_new = p.x + 0.5 * dt * (p.v + v_new)
        vmax = ops.max_norm(v_new)
        dr = shifting.xu_shift(model, ctx, vmax, dt)
        if dr is not None and model.geometry is not None:
            dr = shifting.tangential_near_interface(ctx, dr, model)
        relay = getattr(model, "relay_shift", None)
        if relay is not None:
            dr = relay.shift(model, dr)
        if dr is not None:
            v_all = ctx.ghosts.extend(v_new, ctx.vsign, ctx.voff)
            p_all = ctx.ghosts.extend(pres, *pmap_parts)
            carried = {}
            for term in model.terms:
                if hasattr(term, "carried_fields"):
                    carried.update(term.carried_fields(model, ctx))
            fields = [np.ascontiguousarray(v_all[:, c]) for c in range(p.dim)] + [p_all] \
                + list(carried.values())
            corrected = shifting.correct_fields(model, ctx, dr, fields)
            v_new = np.stack(corrected[: p.dim], axis=1)
            pres = corrected[p.dim]
            for name, f in zip(carried, corrected[p.dim + 1:]):
                ctx.pending[name] = f
            x_new += dr
        model.box.wrap(x_new)
        _check_walls(model, x_new, dt)
        p.x = x_new
        p.v = v_new
        p.p = pres
        p.fields.update(ctx.pending)
    model.time += dt
    model.step_count += 1
    info_step = StepInfo(step=model.step_count, t=model.time, dt=dt, limiter=limiter,
                         solves=solves + [info], max_speed=vmax)
    model.last_info = info_step
    ctx.nl.patterns.clear()   # per-step matrix patterns: not needed after the step
    return info_step


def _check_walls(model, x, dt):
    box = model.box
    lo = np.asarray(box.lo, float)
    hi = np.asarray(box.hi, float)
    for d in range(box.dim):
        if box.periodic(d):
            continue
        bad = (x[:, d] < lo[d]) | (x[:, d] > hi[d])
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            raise SimulationError(f"particle crossed a wall on axis {'xyz'[d]}",
                                  step=model.step_count + 1, t=model.time + dt, index=i,
                                  position=x[i])
