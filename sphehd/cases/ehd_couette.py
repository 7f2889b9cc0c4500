"""Leaky-dielectric drop in Couette flow with a field across the walls (Comput. Math. Appl.
2019 5.4).

Setup: box 16 r x 4 r (r = 0.01 m), periodic in x, walls at y = 0 and 4 r moving at
-U0/2 and +U0/2 (U0 = 0.02 m/s), rho = 1000, mu = 0.2 in both phases, gamma = 0.02 N/m,
field E0 = 1 V/m perpendicular to the walls (phi = 0 on the bottom wall, E0 4 r on the
top one), eps_b from the electric number Ei = rho U0^2 / (eps_b E0^2) (50), eps_d = S eps_b,
cond_b = 1 S/m (not given by the thesis; the quasi-static model does not depend on it
except through R), cond_d = R cond_b. ``E0 = 0`` runs the same case without a field.
The drop starts at rest at the centre in the fully developed linear Couette profile.
Pressure all-Neumann with the mean removed. Reference length: the gap 4 r (400 x 100 is
resolution 100). Default end: t* = t U0 / r = 2.

Metrics: ``D_final`` and ``tilt_final`` (degrees from the flow direction) at t* = 1, from
second moments (D unsigned, (L_max - L_min)/(L_max + L_min), thesis eq. 33); ``D_end`` and
``tilt_end`` at the end; ``D_2D`` the small-deformation value of the pair (S, R) in the
field alone (SPEC V5: -0.013, -0.008, -0.027 for (5, 0.2), (5, 0.5), (10, 0.2) at Ei = 50),
``Ca_E`` and ``Ca_shear`` = mu (U0 / 4 r) r / gamma, ``area_drift``. The D(t*) and tilt
series go to series.csv. Runs must stay stable to t* >= 1 (the one tolerance here);
comparing D with and without the field is a matter of several runs (validate, tests).

Numerical override (declared, SPEC 12): ``shift_alpha = 0.2``, ``void_relax = 0.05``
(``numerics_overrides`` says
why: slow flow under the capillary time step).

Tolerances:

{TOLERANCES}
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import analytical as an
from .. import diagnostics as dg
from .. import problem as pb
from ..materials import Fluid
from ..params import param
from ..simulation import Simulation
from ._common import (SLOW_FLOW_SHIFT, SLOW_FLOW_SHIFT_REASON, Tolerance, drop_particles,
                      tolerance_table_doc)

NAME = "ehd_couette"
REFERENCE_LENGTH = "gap 4 r"
TIME_DEPENDENT = True


@dataclass(frozen=True)
class Params:
    S: float = param(5.0, low=0.0, low_open=True, doc="eps_d / eps_b")
    R_ratio: float = param(0.2, low=0.0, low_open=True, doc="cond_d / cond_b")
    Ei: float = param(50.0, low=0.0, low_open=True, doc="rho U0^2 / (eps_b E0^2)")
    E0: float = param(1.0, unit="V/m", low=0.0, doc="applied field (0: no field)")
    r: float = param(0.01, unit="m", low=0.0, low_open=True, doc="drop radius")
    U0: float = param(0.02, unit="m/s", low=0.0, low_open=True, doc="relative wall speed")
    rho: float = param(1000.0, unit="kg/m^3", low=0.0, low_open=True, doc="density (both)")
    mu: float = param(0.2, unit="Pa s", low=0.0, low_open=True, doc="viscosity (both)")
    gamma: float = param(0.02, unit="N/m", low=0.0, low_open=True, doc="surface tension")
    cond_b: float = param(1.0, unit="S/m", low=0.0, low_open=True, doc="bulk conductivity")
    resolution: int = param(100, low=16, high=4000, doc="particles across the gap 4 r")
    t_end: float = param(1.0, unit="s", low=0.0, low_open=True, doc="end time (t* = 2)")


TOLERANCES = [
    Tolerance("t_star_reached", 1.0, "interval", (1.0, np.inf), {"t_end": 0.5}, "stable to t* >= 1"),
]
__doc__ = __doc__.format(TOLERANCES=tolerance_table_doc(TOLERANCES))


def eps_b(p: Params):
    return p.rho * p.U0**2 / (p.Ei * p.E0**2) if p.E0 > 0 else 1.0


def dimensionless(p: Params) -> dict:
    ca_e = an.ca_e(eps_b(p), p.E0, p.r, p.gamma) if p.E0 > 0 else 0.0
    return {"Re": p.rho * p.U0 * p.r / p.mu, "Ca_shear": p.mu * p.U0 / (4 * p.r) * p.r / p.gamma,
            "Ca_E": ca_e, "D_2D": an.D_2D(p.S, p.R_ratio, ca_e)}


def numerics_overrides(p: Params) -> dict:
    return dict(SLOW_FLOW_SHIFT)


numerics_overrides.__doc__ = SLOW_FLOW_SHIFT_REASON


def build(p: Params, numerics=None) -> Simulation:
    H = 4 * p.r
    W = 16 * p.r
    dx = H / p.resolution
    c = np.array([W / 2, H / 2])
    parts = drop_particles((0.0, 0.0), (W, H), dx, c, p.r)
    parts.v[:, 0] = p.U0 * (parts.x[:, 1] / H - 0.5)
    on = p.E0 > 0
    domain = pb.Domain((0.0, 0.0), (W, H), {
        "x-": "periodic", "x+": "periodic",
        "y-": pb.Side("no_slip", wall_velocity=(-p.U0 / 2, 0.0),
                      potential=0.0 if on else None),
        "y+": pb.Side("no_slip", wall_velocity=(p.U0 / 2, 0.0),
                      potential=p.E0 * H if on else None)})
    eb = eps_b(p)
    fluids = [Fluid(rho=p.rho, mu=p.mu, eps=eb, cond=p.cond_b),
              Fluid(rho=p.rho, mu=p.mu, eps=p.S * eb, cond=p.R_ratio * p.cond_b)]

    def rec(s):
        m = s.model
        D, ang = dg.deformation_moments(m, axis=0)
        tilt = (np.degrees(ang) + 90.0) % 180.0 - 90.0
        return dict(t_star=m.time * p.U0 / p.r, D=abs(D), tilt=tilt,
                    area_drift=dg.area(m) / s.case_data["area0"] - 1.0,
                    max_speed=dg.max_speed(m))
    sim = pb.build(domain, dx, fluids, p.t_end, layout=parts,
                   physics=["surface_tension", "ehd"] if on else ["surface_tension"],
                   gamma=p.gamma, numerics=numerics, params=p, record=(rec,),
                   record_dt=0.02 * p.r / p.U0)
    sim.case_data["area0"] = dg.area(sim.model)
    return sim


def reference(p: Params) -> dict:
    d = dimensionless(p)
    return {"D_2D": d["D_2D"], "Ca_E": d["Ca_E"], "Ca_shear": d["Ca_shear"],
            "t_star_reached": 1.0}


def measure(sim) -> dict:
    s = sim.series_arrays()
    ts = s["t_star"]
    out = {"t_star_reached": float(ts[-1]),
           "D_end": float(s["D"][-1]), "tilt_end": float(s["tilt"][-1]),
           "area_drift": float(s["area_drift"][-1])}
    if ts[-1] >= 1.0 - 1e-9:
        out["D_final"] = float(np.interp(1.0, ts, s["D"]))
        out["tilt_final"] = float(np.interp(1.0, ts, s["tilt"]))
    out.update({k: v for k, v in reference(sim.params).items() if k != "t_star_reached"})
    return out
