"""Model: particles + box + materials + active terms; advances one step.

The model knows physics and one step; the clock, stop criteria and writers belong to
:class:`sphehd.simulation.Simulation` (DESIGN principle 8). The fixed order of the stages
is in :mod:`sphehd.timestepping`.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .boundaries import Box, ScalarBC, VelocityBC
from .kernels import KERNEL_CODES, SUPPORT, kernel_w
from .linalg import LinearSolver
from .materials import Fluid, property_array
from .numerics import Numerics
from .operators import max_norm
from .state import Particles


@dataclass
class FieldBCs:
    """Per-side boundary conditions of each field (SPEC 3). Sides not given default to
    no-slip velocity and Neumann scalars."""
    velocity: dict = field(default_factory=dict)
    pressure: dict = field(default_factory=dict)
    scalars: dict = field(default_factory=dict)   # field name -> {side: ScalarBC}

    def wall_speed(self):
        s = 0.0
        for bc in self.velocity.values():
            if bc.wall_velocity:
                s = max(s, float(np.linalg.norm(bc.wall_velocity)))
        return s


@dataclass
class StepInfo:
    step: int
    t: float
    dt: float
    limiter: str
    solves: list
    max_speed: float


class Model:
    """An ISPH model.

    Parameters
    ----------
    particles : Particles
    box : Box
    dx : float
        Initial particle spacing; h = numerics.h_over_dx * dx.
    fluids : list of Fluid
        Fluid of each phase index.
    terms : list
        Momentum terms (objects with ``acceleration`` and ``max_dt``).
    bcs : FieldBCs
    numerics : Numerics
    """

    def __init__(self, particles: Particles, box: Box, dx: float, fluids, terms=(),
                 bcs: FieldBCs | None = None, numerics: Numerics | None = None,
                 geometry=None):
        self.particles = particles
        self.box = box
        self.dx = float(dx)
        self.fluids = list(fluids)
        self.terms = list(terms)
        self.geometry = geometry          # interface geometry stage (two-phase models)
        self.bcs = bcs or FieldBCs()
        self.numerics = numerics or Numerics()
        self.kind = KERNEL_CODES[self.numerics.kernel]
        self.h = self.numerics.h_over_dx * self.dx
        self.rc = SUPPORT * self.h
        self.dim = particles.dim
        self.w0 = kernel_w(self.kind, 0.0, self.h, self.dim)
        self.time = 0.0
        self.step_count = 0
        for term in self.terms + ([geometry] if geometry is not None else []):
            check = getattr(term, "check", None)   # configuration errors before any JIT
            if check is not None:
                check(self)
        self.timings: dict = {}
        self.workspace: dict = {}      # reusable neighbour-list buffers
        self.ppe = LinearSolver("ppe", method=self.numerics.ppe_method, amg=self.numerics.amg,
                                rtol=self.numerics.ppe_rtol,
                                max_age=self.numerics.amg_max_age, extrapolate=True)
        self.last_info: StepInfo | None = None
        self.ctx = None
        self._props = {}
        self.set_masses()

    # -- properties -------------------------------------------------------------------
    def prop(self, name):
        """Per-particle array of fluid property ``name``."""
        if name not in self._props or self._props[name].shape[0] != self.particles.n:
            self._props[name] = property_array(self.fluids, self.particles.phase, name)
        return self._props[name]

    def set_masses(self):
        """Mass per phase so that the initial density from positions is the phase's rho
        on average (Hu & Adams 2006: each phase keeps its own particle mass)."""
        from .timestepping import prepare
        ctx = prepare(self)
        sumw = 1.0 / self.particles.vol
        m = np.empty(self.particles.n)
        for k, fl in enumerate(self.fluids):
            sel = self.particles.phase == k
            if sel.any():
                m[sel] = fl.rho / float(np.mean(sumw[sel]))
        self.particles.m = m
        self.particles.rho = m * sumw
        ctx.rho_all = self.particles.rho[ctx.src_all]     # was computed with unit masses
        self.rho_bar0 = {}
        for k in range(len(self.fluids)):
            sel = self.particles.phase == k
            if sel.any():
                self.rho_bar0[k] = float(np.sum(m[sel]) / np.sum(self.particles.vol[sel]))
        self.ctx = ctx

    # -- time step ---------------------------------------------------------------------
    def stable_dt(self):
        """(dt, name of the active bound) = min over the CFL and every term's bound."""
        num = self.numerics
        vmax = max(float(max_norm(self.particles.v)),
                   self.bcs.wall_speed())
        bounds = [(num.cfl * self.h / vmax if vmax > 0 else np.inf, "cfl")]
        for t in self.terms:
            bounds.append(t.max_dt(self))
        if num.dt_max > 0:
            bounds.append((num.dt_max, "dt_max"))
        dt, name = min(bounds, key=lambda b: b[0])
        if not np.isfinite(dt):
            raise RuntimeError("no finite time-step bound: set numerics dt_max")
        return dt, name

    def step(self, dt=None, limiter=None):
        from .timestepping import projection_step
        if dt is None:
            dt, limiter = self.stable_dt()
        return projection_step(self, dt, limiter or "given")

    @contextmanager
    def timer(self, stage):
        t0 = time.perf_counter()
        yield
        self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - t0

    # -- checkpoint state ----------------------------------------------------------------
    def state(self) -> dict:
        """Everything the next steps read besides the particle arrays: the clock, the
        phases' reference densities, the PPE solver, a gradual re-lay under way and each
        term's state (:func:`_term_state`, keys ``term_<name>_``)."""
        st = {"time": self.time, "step_count": self.step_count,
              "rho_bar0": np.array([self.rho_bar0.get(k, np.nan) for k in range(len(self.fluids))])}
        for k, v in self.ppe.state().items():
            st["ppe_" + k] = v
        rs = getattr(self, "relay_shift", None)
        if rs is not None and rs.steps_left > 0:
            st["relay_offset"] = rs.offset
            st["relay_steps"] = rs.steps
            st["relay_steps_left"] = rs.steps_left
        for term in self.terms:
            for k, v in _term_state(term).items():
                st[f"term_{term.name}_{k}"] = v
        return st

    def set_state(self, st: dict):
        self.time = float(st["time"])
        self.step_count = int(st["step_count"])
        if "rho_bar0" in st:
            self.rho_bar0 = {k: float(v) for k, v in enumerate(np.asarray(st["rho_bar0"]))
                             if np.isfinite(v)}
        self.ppe.set_state({k[4:]: v for k, v in st.items() if k.startswith("ppe_")})
        if "relay_offset" in st:
            from .physics.relay import GradualRelay
            self.relay_shift = GradualRelay(st["relay_offset"], int(st["relay_steps"]),
                                            int(st["relay_steps_left"]))
        for term in self.terms:
            pre = f"term_{term.name}_"
            sub = {k[len(pre):]: v for k, v in st.items() if k.startswith(pre)}
            if sub:
                _set_term_state(term, sub)


def _term_state(term) -> dict:
    """What ``term`` carries across steps: its ``state()`` (a term that owns more than one
    solver, or other values a later step reads, defines ``state`` / ``set_state``), else
    the state of its ``solver`` (warm start and AMG hierarchy), else nothing."""
    own = getattr(term, "state", None)
    if own is not None:
        return own()
    solver = getattr(term, "solver", None)
    return solver.state() if solver is not None else {}


def _set_term_state(term, st: dict) -> None:
    own = getattr(term, "set_state", None)
    if own is not None:
        own(st)
    elif getattr(term, "solver", None) is not None:
        term.solver.set_state(st)


__all__ = ["Model", "FieldBCs", "StepInfo", "Fluid", "Box", "ScalarBC", "VelocityBC"]
