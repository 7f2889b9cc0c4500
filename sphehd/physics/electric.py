"""Leaky-dielectric electrohydrodynamics (Taylor-Melcher; Saville 1997; SPEC 1-3).

Quasi-static model: charge relaxation (time eps/cond) is taken as instantaneous against
the flow, so at every step the potential solves

    div(cond grad phi) = 0                      (leaky dielectric, ``mode="leaky"``)
    div(eps grad phi) = 0, q = 0                (perfect dielectric, ``mode="perfect"``)

with the Laplacian-type operator of :mod:`sphehd.operators` (harmonic inter-particle mean
of ``cond`` or ``eps``: an arithmetic mean makes the field depend on the interface
thickness, thesis section 2.2.1), mirror ghosts (Dirichlet potential on electrodes, a
value that varies linearly along a wall included; Neumann elsewhere; SPEC 3) folded into
their sources, and the same :func:`sphehd.linalg.solve` as the PPE (CG + AMG, tolerance
``numerics.potential_rtol`` = 1e-8 by default, SPEC 4).

* Field: E = -grad phi by the Bonet-Lok corrected difference gradient (SPEC 2; never the
  thesis's symmetric form, Energies eq. 20, which does not vanish for a constant phi on
  disordered particles). Ghosts: normal component kept and tangential flipped across a
  Dirichlet wall, the reverse across a Neumann wall (SPEC 3).
  ``numerics.electric_gradient = "phase_normal"`` (the default): on the particles within
  one kernel support of a change of eps or cond the normal component of the gradient (n
  from the colour gradient) takes only the neighbours of the particle's own phase (with
  their own correction matrix; :func:`sphehd.operators.gradient_same_phase`), so E_n
  keeps each phase's value up to the interface, where it jumps by the conductivity ratio,
  instead of averaging the two over the support; the tangential component, continuous
  across the interface, keeps the full support. The Maxwell stress then jumps within one
  kernel width, as the colour gradient of the CSF force does, rather than being smeared
  twice (once by grad phi, once by div T). Without interface geometry (no colour
  gradient) both components are one-sided. Measured on SD4 at E0 = 0.25 (Stokes regime,
  mu = 10, a = 10 dx): the tangential force's sin 2 theta moment spreads over r - a =
  -2.5 ... +2.5 dx with the full gradient ("full") and -1.5 ... +1.5 dx one-sided; the
  interior circulation goes from 0.77 to 0.95 of SPEC V4's Stokes value (0.86-0.89 is
  what the box and the field's image leave). The same tangential force imposed directly
  (T sin 2 theta |grad C|, no field) gives 0.99: the flow solver responds to a compact
  force correctly. At resolution 80 SD5's sideways drift reaches 0.5 a at t = 206 s (235
  s with "full"). Further numbers in docs/decisions.md (SD1 at 240: -0.4 % against
  Basilisk, "full" -1.8 %; SD4 at 240 -10.0 %, "full" -13.8 %; the mean error of SD1-SD5
  at 80 3.7 %, "full" 4.8 %; SPEC V4's surface velocity within 15 %, "full" 28 % low).
* Free charge: q = div(eps E) (corrected difference divergence); in the perfect mode the
  model has no free charge and q is reported as computed (round-off level in the bulk).
* Force: divergence of the Maxwell stress T = eps (E E - 1/2 |E|^2 I) (SPEC 1-2), with T
  on ghosts made from the ghost fields (for a single mirror T_g = R T_s R),
  ``numerics.electric_force = "stress"``: f_i = sum_j V_j (T_j - T_i) . B_i^-1 grad_i W_ij, exactly
  SPEC 2's form; it vanishes in a uniform field and telescopes across the interface band
  to the jump of T.n. ``"balanced"`` (default) writes the same divergence with the pair
  weight of the pressure force, f_i/rho_i = (1/V_i) sum_j (V_i^2 + V_j^2)/(rho_i + rho_j)
  (T_j - T_i) . B_i^-1 grad_i W_ij, which is the stress form on uniform volumes and equal
  densities, and is balanced against the pressure gradient of the projection the way the
  capillary force is (:mod:`sphehd.physics.surface_tension`). Either is applied only in the
  band of particles within two kernel supports (4h) of a change of eps or cond: elsewhere
  div T = q E vanishes identically (uniform eps/cond, div(cond grad phi) = 0), while its
  discretisation does not where the field is singular. In the continuum both equal
  q E - 1/2 |E|^2 grad eps (:func:`point_force`; compared in the tests away from the
  interface). ``"traction"`` (experimental): the jump [T.n] from one-sided
  fields, applied on the interface as the CSF is (:meth:`ElectricField._traction`). At
  t = 0 on SD1 (resolution 80) the balanced form's cos 2 theta normal and sin 2 theta
  tangential moments are 17 % and 34 % above the stress jump of the drop's interior
  field, the traction's within 7 %.

Time-step bound: no electric relaxation bound applies (charge relaxation is
instantaneous in this model); the force enters through the body-force bound
dt <= c_body sqrt(h / max|f_e/rho|) (SPEC 5), evaluated with the last computed force.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

import scipy.sparse as sp

from .. import operators as ops
from ..boundaries import AXES, HI, LO, ScalarBC
from ..linalg import LinearSolver, csr_from_arrays
from ..params import ConfigError
from .base import Term
from .ghost_fluid import correction_matrix
from .surface_tension import csf_balanced


@njit(parallel=True, cache=True)
def maxwell_stress(E_all, eps_all):
    """T = eps (E E - 1/2 |E|^2 I), shape (n_all, dim, dim)."""
    m, dim = E_all.shape
    out = np.empty((m, dim, dim))
    for i in prange(m):
        e2 = 0.0
        for a in range(dim):
            e2 += E_all[i, a] * E_all[i, a]
        for a in range(dim):
            for b in range(dim):
                out[i, a, b] = eps_all[i] * E_all[i, a] * E_all[i, b]
            out[i, a, a] -= 0.5 * eps_all[i] * e2
    return out


@njit(cache=True, inline="always")
def _stress_divergence_row(ptr, col, x_all, Fij, T_all, vol_all, rho_all, Linv, balanced, i,
                           out, dim):
    G = ops.stack_tensor(3, np.float64)     # G[c, a, b] = sum_j w_ij (T_j - T_i)_ab dW_c
    for c in range(dim):
        for a in range(dim):
            for b in range(dim):
                G[c, a, b] = 0.0
    ti = ops.stack_matrix(3, np.float64)
    for a in range(dim):
        for b in range(dim):
            ti[a, b] = T_all[i, a, b]
    vi2 = vol_all[i] * vol_all[i]
    for k in range(ptr[i], ptr[i + 1]):
        j = col[k]
        if balanced:
            wgt = (vi2 + vol_all[j] * vol_all[j]) / (vol_all[i] * (rho_all[i] + rho_all[j]))
        else:
            wgt = vol_all[j] / rho_all[i]
        f = wgt * Fij[k]
        for c in range(dim):
            fc = f * (x_all[i, c] - x_all[j, c])
            for a in range(dim):
                for b in range(dim):
                    G[c, a, b] += fc * (T_all[j, a, b] - ti[a, b])
    for a in range(dim):
        s = 0.0
        for b in range(dim):
            for c in range(dim):
                s += Linv[i, b, c] * G[c, a, b]
        out[i, a] = s


@njit(parallel=True, cache=True)
def stress_divergence_kernel(ptr, col, x_all, Fij, T_all, vol_all, rho_all, n, Linv, balanced,
                             rows):
    """:func:`stress_divergence` on the rows of the mask ``rows`` (0 elsewhere)."""
    dim = x_all.shape[1]
    ops.check_dim(dim)
    out = np.zeros((n, dim))
    for i in prange(n):
        if not rows[i]:
            continue
        if dim == 2:
            _stress_divergence_row(ptr, col, x_all, Fij, T_all, vol_all, rho_all, Linv,
                                   balanced, i, out, 2)
        else:
            _stress_divergence_row(ptr, col, x_all, Fij, T_all, vol_all, rho_all, Linv,
                                   balanced, i, out, 3)
    return out


def stress_divergence(ptr, col, x_all, Fij, T_all, vol_all, rho_all, n, Linv, balanced,
                      rows=None):
    """Acceleration (div T)_i / rho_i, shape (n, dim), in the stress or balanced form
    (module docstring); Bonet-Lok corrected. ``T_all`` (n_all, dim, dim); ``rows``: a
    boolean mask of the rows to compute (the others are 0), e.g. the band where the
    force is applied."""
    if rows is None:
        rows = np.ones(n, dtype=np.bool_)
    return stress_divergence_kernel(ptr, col, x_all, Fij, T_all, vol_all, rho_all, n, Linv,
                                    balanced, rows)


@njit(parallel=True, cache=True)
def property_band(ptr, col, a_all, b_all, n):
    """True for particles with a neighbour whose ``a`` or ``b`` differs from their own
    (the band where eps or cond varies)."""
    out = np.zeros(n, dtype=np.bool_)
    for i in prange(n):
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if a_all[j] != a_all[i] or b_all[j] != b_all[i]:
                out[i] = True
                break
    return out


@njit(parallel=True, cache=True)
def _side_mean(ptr, col, w, v_all, phase_all, side, rows, n):
    """Kernel-weighted mean of ``v_all`` over the neighbours of phase ``side`` (rows only)."""
    out = np.zeros((n, v_all.shape[1]))
    for i in prange(n):
        if not rows[i]:
            continue
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if phase_all[j] == side:
                s += w[k]
                for a in range(v_all.shape[1]):
                    out[i, a] += w[k] * v_all[j, a]
        if s > 0:
            for a in range(v_all.shape[1]):
                out[i, a] /= s
    return out


@njit(parallel=True, cache=True)
def dilate(ptr, col, mask_all, n):
    """mask grown by one kernel support."""
    out = np.zeros(n, dtype=np.bool_)
    for i in prange(n):
        if mask_all[i]:
            out[i] = True
            continue
        for k in range(ptr[i], ptr[i + 1]):
            if mask_all[col[k]]:
                out[i] = True
                break
    return out


def point_force(q, E, eps_grad):
    """Continuum-equivalent point form q E - 1/2 |E|^2 grad eps (SPEC 1), shape (n, dim)."""
    return q[:, None] * E - 0.5 * (E**2).sum(axis=1)[:, None] * eps_grad


class ElectricField(Term):
    """The electric stage (SPEC 5 step 3) and the electric force term.

    Parameters
    ----------
    bcs : dict side -> ScalarBC
        Potential conditions; sides not given are Neumann (insulating). At least one
        Dirichlet side is required (otherwise the field is undefined).
    mode : "leaky" or "perfect"
    force : bool
        Add f_e to the momentum equation (False for field-only cases).
    corner_value : float or None
        Potential of the corner ghosts (mirrored across two electrode walls): they take
        phi_g = 2 corner_value - phi_s instead of the composition of the two walls' rules
        (SPEC V8: the corners take the 0 V walls' value where a live electrode meets
        grounded ones).
    ramp : float
        Switch-on time in s: the electrode values are scaled by sqrt(min(t / ramp, 1)),
        so |E|^2 and the electric force rise linearly from 0 to their full value over
        ``ramp`` (0: full field from t = 0). The potential problem is linear, so the
        scaled solution is the scaled full-field solution; charge relaxation is taken as
        instantaneous throughout (SPEC 1).
    """
    name = "electric"

    def __init__(self, bcs: dict, mode="leaky", force=True, amg=None, corner_value=None,
                 ramp=0.0, levelset=None):
        if mode not in ("leaky", "perfect"):
            raise ValueError(f"electric mode {mode!r} not in ('leaky', 'perfect')")
        if not any(bc.kind == "dirichlet" for bc in bcs.values()):
            raise ValueError("electric field: at least one Dirichlet (electrode) side needed")
        self.bcs = dict(bcs)
        self.corner_value = corner_value
        self.mode = mode
        self.force = force
        if not (ramp >= 0.0 and np.isfinite(ramp)):
            raise ValueError(f"electric field: ramp = {ramp!r} must be >= 0 (s)")
        self.ramp = float(ramp)
        self.amg = amg            # None: the model's numerics.amg
        self.solver = LinearSolver("potential", method="cg", amg=amg or "rs", rtol=1e-8,
                                   extrapolate=True)
        self.last_amax = 0.0
        self.levelset = levelset  # (model, ctx) -> (psi, grad psi, kappa), ghost_fluid
        self.solver_gf = LinearSolver("potential", method="bicgstab", amg=amg or "rs",
                                      rtol=1e-8, extrapolate=True)

    def check(self, model):
        """Configuration errors, raised when the model is built (before any JIT)."""
        op = model.numerics.potential_operator
        if op == "ghost_fluid":
            if self.levelset is None:
                raise ConfigError("numerics.potential_operator = 'ghost_fluid' needs a "
                                  "level set of the interface, which only ehd_cylinder and "
                                  "ehd_drop supply (a circle, a fitted star-shaped curve); "
                                  "use 'harmonic'")
            if model.dim != 2:
                raise ConfigError("numerics.potential_operator = 'ghost_fluid' is 2D only; "
                                  "use 'harmonic'")
        if model.numerics.electric_force == "traction" and (len(model.fluids) != 2
                                                            or model.dim != 2):
            raise ConfigError("numerics.electric_force = 'traction' needs two phases in 2D "
                              f"(here {len(model.fluids)} in {model.dim}D); use 'balanced'")

    def field_scale(self, t: float) -> float:
        """Factor on the electrode values at time t (1 after the ramp)."""
        if self.ramp <= 0.0 or t >= self.ramp:
            return 1.0
        return float(np.sqrt(max(t, 0.0) / self.ramp))

    # -- stage 3 ----------------------------------------------------------------------
    def potential_stage(self, model, ctx):
        """Solve for phi at the current positions; store phi, E, q and the force in ctx.
        Returns the solve statistics."""
        nl = ctx.nl
        n = nl.n
        coef = model.prop("cond" if self.mode == "leaky" else "eps")
        if np.any(coef <= 0):
            raise ValueError(f"electric field: {'cond' if self.mode == 'leaky' else 'eps'} "
                             "must be > 0 in every phase")
        with model.timer("potential_assembly"):
            psign, poff = self.ghost_map(model, ctx)
            sign_all = np.concatenate([np.ones(n), psign])
            off_all = np.concatenate([np.zeros(n), poff])
            if model.numerics.potential_operator == "ghost_fluid":
                A, b = self._ghost_fluid_system(model, ctx, coef, sign_all, off_all)
                solver = self.solver_gf
            else:
                data, indices, indptr, extra = ops.assemble_laplacian(
                    nl.ptr, nl.col, nl.Fij, ctx.vol_all, coef[ctx.src_all], ctx.src_all,
                    sign_all, off_all, n, cache=nl.patterns)
                A = csr_from_arrays(data, indices, indptr, n)
                b = -extra
                solver = self.solver
        scale = float(np.max(np.abs(poff), initial=0.0)) * float(ops.max_abs(A.data))
        solver.rtol = model.numerics.potential_rtol
        solver.amg = self.amg or model.numerics.amg
        phi, info = solver.solve(A, b, b_scale=scale * np.sqrt(n))
        model.timings["potential_amg_setup"] = model.timings.get("potential_amg_setup", 0.0) \
            + info.setup_s
        model.timings["potential_solve"] = model.timings.get("potential_solve", 0.0) \
            + info.solve_s
        f = self.field_scale(model.time)
        with model.timer("electric_force"):
            if f == 1.0:
                self.fields(model, ctx, phi, (psign, poff))
            else:
                self.fields(model, ctx, f * phi, (psign, f * poff), scale=f)
        return info

    def _ghost_fluid_system(self, model, ctx, coef, sign_all, off_all):
        """(A, b) of the ghost-fluid operator (:mod:`sphehd.physics.ghost_fluid`): the pair
        Laplacian with k = 1 scaled row by row by k_i, plus the crossing pairs' ghost
        corrections; the walls' ghosts as in the harmonic form."""
        nl = ctx.nl
        n = nl.n
        p = model.particles
        data, indices, indptr, extra = ops.assemble_laplacian(
            nl.ptr, nl.col, nl.Fij, ctx.vol_all, np.ones(len(ctx.src_all)), ctx.src_all,
            sign_all, off_all, n, cache=nl.patterns)
        K = csr_from_arrays(data, indices, indptr, n)
        psi, nrm, kappa = self.levelset(model, ctx)
        inside = psi < 0
        if not inside.any() or inside.all():
            raise ValueError("ghost-fluid potential: the level set has no interface "
                             "among the particles")
        side = int(np.bincount(p.phase[inside]).argmax())
        C = correction_matrix(nl, p.x, ctx.vol_all, p.phase, coef, psi, nrm, kappa, side,
                              model.h)
        A = (sp.diags(coef, format="csr") @ K + C).tocsr()
        return A, -(coef * extra)

    def _corners(self, ctx):
        """Ghosts mirrored across two or more Dirichlet walls (when corner_value is set)."""
        g = ctx.ghosts
        if self.corner_value is None or g.ng == 0:
            return None
        count = np.zeros(g.ng, dtype=int)
        for d in range(g.box.dim):
            for code, side in ((LO, AXES[d] + "-"), (HI, AXES[d] + "+")):
                bc = self.bcs.get(side, ScalarBC())
                if bc.kind == "dirichlet":
                    count += g.flags[:, d] == code
        sel = count >= 2
        return sel if sel.any() else None

    def ghost_map(self, model, ctx):
        psign, poff = ctx.ghosts.scalar_map(model.particles.x, self.bcs)
        sel = self._corners(ctx)
        if sel is not None:
            psign[sel] = -1.0
            poff[sel] = 2.0 * self.corner_value
        return psign, poff

    def fields(self, model, ctx, phi, pmap, scale=1.0):
        """E, q and the electric acceleration from a potential ``phi`` (into ctx); ``pmap``
        and ``scale`` are the ghost map and the factor of the electrode values it was
        solved with."""
        nl = ctx.nl
        n = nl.n
        g = ctx.ghosts
        x = model.particles.x
        phi_all = g.extend(phi, *pmap)
        gphi = ops.gradient(nl.ptr, nl.col, nl.x_all, nl.Fij, phi_all, ctx.vol_all, n,
                            ctx.Linv, True)
        eps = model.prop("eps")
        eps_all = eps[ctx.src_all]
        band0 = property_band(nl.ptr, nl.col, eps_all, model.prop("cond")[ctx.src_all], n)
        eg = model.numerics.electric_gradient
        traction = model.numerics.electric_force == "traction"
        g1 = None
        if eg != "full" or traction:
            phase_all = model.particles.phase[ctx.src_all]
            g1 = ops.gradient_same_phase(nl.ptr, nl.col, nl.x_all, nl.Fij, phi_all,
                                         ctx.vol_all, phase_all, band0, gphi)
        if eg == "phase_normal":
            gC = ctx.gradC
            if gC is not None:
                mag = ops.row_norm(gC)
                has = mag > 0
                nrm = np.zeros_like(gC)
                nrm[has] = gC[has] / mag[has, None]
                dn = ((g1 - gphi) * nrm).sum(axis=1)
                gphi = np.where(has[:, None], gphi + dn[:, None] * nrm, g1)
            else:
                gphi = g1
        E = -gphi
        gsign, goff = g.gradient_map(x, self.bcs)
        if scale != 1.0:
            goff = scale * goff
        sel = self._corners(ctx)
        if sel is not None:      # phi_g = 2 c - phi_s(P x) with P the point reflection
            gsign[sel] = 1.0
            goff[sel] = 0.0
        E_all = g.extend(E, gsign, -goff)
        q = ops.divergence(nl.ptr, nl.col, nl.x_all, nl.Fij,
                           eps_all[:, None] * E_all, ctx.vol_all, n, ctx.Linv, True)
        if traction:
            acc = self._traction(model, ctx, g1, band0)
        else:
            T_all = maxwell_stress(E_all, eps_all)
            band = dilate(nl.ptr, nl.col, band0[ctx.src_all], n)
            acc = stress_divergence(nl.ptr, nl.col, nl.x_all, nl.Fij, T_all, ctx.vol_all,
                                    ctx.rho_all, n, ctx.Linv,
                                    model.numerics.electric_force == "balanced", rows=band)
        # where eps and cond are uniform over the kernel support, div T = q E = 0 exactly
        # (div(cond grad phi) = 0 with eps/cond uniform); the discrete stress divergence
        # is not, and where the field is singular (an electrode meeting a grounded wall at
        # a corner, E ~ 1/r) its error drove the fluid at m/s (V8): it is applied only in
        # band where eps or cond varies, grown by one kernel support (E and T are smeared
        # over that distance, and cutting the band at 2h took 80 % of the SD4 deformation);
        # only the band's rows are computed
        ctx.phi = phi
        ctx.E = E
        ctx.q = q
        ctx.f_e = acc * model.particles.rho[:, None]
        ctx.a_e = acc
        self.last_amax = ops.max_norm(acc)
        p = model.particles
        p.fields["phi"] = phi
        p.fields["E"] = E
        p.fields["q"] = q
        p.fields["f_e"] = ctx.f_e

    def _traction(self, model, ctx, g1, band0):
        """Electric force as an interface traction (``numerics.electric_force =
        "traction"``, experimental, 2D, two phases): with eps and cond uniform in each
        phase the bulk force q E - 1/2 |E|^2 grad eps vanishes and div T is the jump
        [T.n] = (T_O - T_S).n on the interface (n from the drop S = phase 1 into the bulk
        O = phase 0). The drop side's field E_S comes from the one-sided gradient ``g1``
        (:func:`sphehd.operators.gradient_same_phase`; on bulk particles the kernel
        mean of their drop neighbours' E_S), the bulk side's from the jump conditions
        (E_t continuous; cond_S E_n,S = cond_O E_n,O, or eps for the perfect mode):

            tau_n = eps_O (E_n,O^2 - E_t^2)/2 - eps_S (E_n,S^2 - E_t^2)/2,
            tau_t = (eps_O E_n,O - eps_S E_n,S) E_t.

        The normal part is applied as the balanced CSF is, the pair form of the pressure
        force with -tau_n in place of gamma kappa (:func:`surface_tension.csf_balanced`),
        so a uniform tau_n is held by a pressure jump; the tangential part as the
        Marangoni force, tau_t t |grad C| / rho."""
        nl = ctx.nl
        n = nl.n
        p = model.particles
        phase_all = p.phase[ctx.src_all]
        gC = ctx.gradC
        mag = ops.row_norm(gC)
        rows = band0 & (mag > 0)
        ES = np.where((p.phase == 1)[:, None], -g1, 0.0)
        g = ctx.ghosts
        ES_all = np.concatenate([ES, g.reflection_signs() * ES[g.src]])   # vectors: R E
        ES = np.where((p.phase == 1)[:, None], ES,
                      _side_mean(nl.ptr, nl.col, nl.w, ES_all, phase_all, 1, rows, n))
        nS = np.zeros_like(gC)
        nS[rows] = -gC[rows] / mag[rows, None]
        fS, fO = model.fluids[1], model.fluids[0]
        ratio = fS.cond / fO.cond if self.mode == "leaky" else fS.eps / fO.eps
        EnS = (ES * nS).sum(axis=1)
        Et_vec = ES - EnS[:, None] * nS
        Et2 = (Et_vec ** 2).sum(axis=1)
        EnO = ratio * EnS
        tau_n = 0.5 * fO.eps * (EnO ** 2 - Et2) - 0.5 * fS.eps * (EnS ** 2 - Et2)
        tau_n = np.where(rows, tau_n, 0.0)
        an = csf_balanced(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.C_all, (-tau_n)[ctx.src_all],
                          rows[ctx.src_all], ctx.vol_all, ctx.rho_all,
                          np.ones(len(ctx.src_all)), n, ctx.Linv)
        ft = ((fO.eps * EnO - fS.eps * EnS) * mag)[:, None] * Et_vec
        ft[~rows] = 0.0
        return an + ft / p.rho[:, None]

    # -- momentum term ----------------------------------------------------------------
    def acceleration(self, model, ctx):
        return ctx.a_e if self.force else None

    def max_dt(self, model):
        if not self.force or self.last_amax <= 0:
            return None
        return model.numerics.c_body * np.sqrt(model.h / self.last_amax), "electric"

    # -- checkpoint state -------------------------------------------------------------
    def state(self) -> dict:
        """What the next steps read: both potential solvers' states (the harmonic
        form's keys unprefixed, the ghost-fluid form's with ``gf_``) and the last force's
        maximum, which sets the next step's bound (:meth:`max_dt`)."""
        st = dict(self.solver.state())
        st.update({"gf_" + k: v for k, v in self.solver_gf.state().items()})
        st["last_amax"] = self.last_amax
        return st

    def set_state(self, st: dict) -> None:
        gf = {k[3:]: v for k, v in st.items() if k.startswith("gf_")}
        self.solver.set_state({k: v for k, v in st.items()
                               if not k.startswith("gf_") and k != "last_amax"})
        if gf:
            self.solver_gf.set_state(gf)
        self.last_amax = float(st.get("last_amax", 0.0))
