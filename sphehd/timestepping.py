"""The projection step: fixed, named stages in one place (DESIGN principles 3 and 13; SPEC 5).

0. ghosts and neighbours; density and volume from positions (Hu & Adams 2006),
   correction matrices, ghost velocities                       [``prepare``]
1. geometry   the terms' ``geometry_stage`` (interface geometry)   [``prepare``]
2. heat       the terms' ``heat_stage`` (T^(n+1) into ``ctx.pending``)
3. potential  the terms' ``potential_stage`` (E, q and the electric force)
4. forces     v* = v^n + dt sum(term accelerations)
5. implicit   the terms' ``implicit_step`` on v* (backward-Euler viscosity)
6. PPE        div(grad p / rho) = div v* / dt, with the terms' uniform body
              acceleration at the walls                         [physics.pressure]
   corrector  v^(n+1) = v* - dt G(p; 1/rho)
7. move       x^(n+1) = x^n + dt (v^n + v^(n+1)) / 2 + dr, dr = Xu shift plus the terms'
              ``shift``; the velocity, the pressure and the terms' ``carried_fields`` are
              corrected to the shifted positions              [physics.shifting]
8. post-step  clock advanced, then the terms' ``post_step``

Every hook is called on every term of ``model.terms`` in that order
(:class:`sphehd.physics.base.Term` declares them, with no-op defaults).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import operators as ops
from .boundaries import Ghosts, make_ghosts
from .errors import SimulationError
from .neighbors import NeighborList, build_neighbors
from .physics import pressure, shifting


@dataclass
class StepInfo:
    step: int
    t: float
    dt: float
    limiter: str
    solves: list
    max_speed: float


@dataclass(eq=False, slots=True)
class StepContext:
    """Arrays shared by the stages of one step (extended = fluid followed by ghosts;
    n fluid particles, n_all with the ghosts)."""
    ghosts: Ghosts
    x_all: np.ndarray           # (n_all, dim) positions
    src_all: np.ndarray         # (n_all,) fluid particle each entry copies
    nl: NeighborList
    vol_all: np.ndarray         # (n_all,) volumes
    rho_all: np.ndarray         # (n_all,) densities
    mu_all: np.ndarray          # (n_all,) viscosities
    Linv: np.ndarray            # (n, dim, dim) Bonet-Lok correction matrices
    vsign: np.ndarray           # (ng, dim) velocity ghost map: sign ...
    voff: np.ndarray            # (ng, dim) ... and offset
    v_all: np.ndarray           # (n_all, dim) velocity v^n
    dt: float = 0.0             # the step (0 outside a step)
    # new values of carried fields (name -> (n,)), committed when the step succeeds
    pending: dict = field(default_factory=dict)
    # interface geometry (physics.interface)
    C: np.ndarray | None = None          # (n,) smoothed colour
    C_all: np.ndarray | None = None      # (n_all,)
    gradC: np.ndarray | None = None      # (n, dim) colour gradient
    nhat: np.ndarray | None = None       # (n, dim) unit normal where reliable, else 0
    reliable: np.ndarray | None = None   # (n,) bool
    rel_all: np.ndarray | None = None    # (n_all,) bool
    kappa: np.ndarray | None = None      # (n,) curvature
    kappa_all: np.ndarray | None = None  # (n_all,)
    # heat stage (physics.heat): T^(n+1) on fluid particles and ghosts
    T_all: np.ndarray | None = None      # (n_all,)
    # potential stage (physics.electric)
    phi: np.ndarray | None = None        # (n,) potential
    E: np.ndarray | None = None          # (n, dim) field
    q: np.ndarray | None = None          # (n,) free charge density
    f_e: np.ndarray | None = None        # (n, dim) electric force per unit volume
    a_e: np.ndarray | None = None        # (n, dim) electric force per unit mass
    # viscosity: grad(mu)/rho of the full forms, once per step ((value,) when computed)
    grad_mu: tuple | None = None


def prepare(model) -> StepContext:
    """Stages 0 and 1 at the current positions."""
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
    for term in model.terms:
        term.geometry_stage(model, ctx)
    return ctx


def projection_step(model, dt: float, limiter: str) -> StepInfo:
    p = model.particles
    terms = model.terms
    model.ctx = None          # the last step's context (its matrix patterns) goes first
    ctx = prepare(model)      # 0-1
    model.ctx = ctx
    ctx.dt = dt
    solves = []               # the field stages' solves are logged with the PPE's
    # 2. heat
    for term in terms:
        info = term.heat_stage(model, ctx)
        if info is not None:
            solves.append(info)
    # 3. potential
    for term in terms:
        info = term.potential_stage(model, ctx)
        if info is not None:
            solves.append(info)
    # 4. forces
    with model.timer("forces"):
        acc = np.zeros_like(p.v)
        for term in terms:
            a = term.acceleration(model, ctx)
            if a is not None:
                acc += a
        v_star = p.v + dt * acc
    # 5. implicit
    for term in terms:
        v_star, infos = term.implicit_step(model, ctx, v_star, dt)
        solves.extend(infos)
    # 6. pressure Poisson equation and corrector
    with model.timer("assembly"):
        A, b, pmap_parts, _ = pressure.assemble_ppe(model, ctx, v_star, dt)
    singular = not pressure.has_dirichlet(model)
    vmax_star = ops.max_norm(v_star)
    b_scale = float(np.linalg.norm(p.vol)) * max(vmax_star, 1e-300) / (model.h * dt)
    pres, info = model.ppe.solve(A, b, nullspace_constant=singular, weights=p.vol,
                                 b_scale=b_scale)
    model.timings["amg_setup"] = model.timings.get("amg_setup", 0.0) + info.setup_s
    model.timings["solve"] = model.timings.get("solve", 0.0) + info.solve_s
    with model.timer("correct"):
        v_new = v_star + dt * pressure.pressure_acceleration(model, ctx, pres, pmap_parts)
    # 7. move
    with model.timer("move"):
        if not np.all(np.isfinite(v_new)):
            i = int(np.nonzero(~np.isfinite(v_new).all(axis=1))[0][0])
            raise SimulationError("non-finite velocity", step=model.step_count + 1,
                                  t=model.time + dt, index=i, position=p.x[i])
        x_new = p.x + 0.5 * dt * (p.v + v_new)
        vmax = ops.max_norm(v_new)
        dr = shifting.xu_shift(model, ctx, vmax, dt)
        for term in terms:
            dr = term.shift(model, ctx, dr)
        if dr is not None:
            v_all = ctx.ghosts.extend(v_new, ctx.vsign, ctx.voff)
            p_all = ctx.ghosts.extend(pres, *pmap_parts)
            carried = {}
            for term in terms:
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
    # 8. post-step
    model.time += dt
    model.step_count += 1
    info_step = StepInfo(step=model.step_count, t=model.time, dt=dt, limiter=limiter,
                         solves=solves + [info], max_speed=vmax)
    model.last_info = info_step
    ctx.nl.patterns.clear()   # per-step matrix patterns: not needed after the step
    for term in terms:
        term.post_step(model, ctx)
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
