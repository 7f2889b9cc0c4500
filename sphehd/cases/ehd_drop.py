"""Leaky-dielectric drop in a uniform field (Comput. Math. Appl. 2019 5.3,
Energies 2022 Tables 3-4).

Setup: drop of radius ``R_drop`` = 0.5 at the centre of a square box of side L = 8 R
(``L_over_R``), rho = 1000 and mu = 1 in both phases, field E0 = 1 V/m along the vertical
(phi = E0 L on the top electrode, 0 on the bottom one, insulating sides), no-slip walls,
pressure all-Neumann with the mean removed (``pressure_bc = "mean_zero"``, SPEC 11; the
thesis's Dirichlet top is ``"dirichlet_top"``). Particles on rings around the drop.
Reference length: the box side (``resolution`` particles across it; 240 is SPEC's size).

Materials: ``preset`` sd1...sd5 sets (eps_d, cond_d, eps_b, cond_b, gamma) of SPEC V3 and
section 9 (gamma = 1 N/m for SD1-SD4, 3 N/m for SD5); explicit ``eps_d``, ``cond_d``,
``eps_b``, ``cond_b``, ``gamma`` (> 0) override the preset (the override is logged), or
``S`` and ``R_ratio`` give the drop's values from the bulk ones (giving them together with
``eps_d``/``cond_d`` is an error). A material value left unset comes from the preset.

``ramp_periods`` > 0 switches the field on gradually: E0^2 rises linearly over that many
T2 (the default 0 is the step field of SPEC V3 and Basilisk). Measured on SD1 at 240:
with a ramp of one T2 the peak-to-peak of D over the second and third
periods (t = 42-83 s and 83-124 s) falls from 0.0327 and 0.0122 to 0.0084 and 0.0066,
but what is left decays only by a factor 0.8 per period, so the steady test is not
passed sooner. (The step field's ringing is physical: Basilisk's SD1 series rings the
same way and is steady by the test only from about t = 220 s.) The
steady test starts at the later of 3 T2 and the ramp's end plus 2 T2.

Runs until D is steady by SPEC V3's test (t >= 3 T2, T2 = 2 pi sqrt((rho_d + rho_b) a^3 /
(6 gamma)); the mean of D over the last period within 1 % of the mean over the period
before; peak-to-peak over the last period <= 2 % of |D|; centroid within 0.02 a of the
centre) or until ``t_end`` (300 s), in which case ``steady`` is false.

Metrics: ``D`` (mean over the last T2 of the C = 0.5 contour extents, SPEC 7; signed,
> 0 prolate along the field), ``D_moments`` (second moments), ``D_interface`` (the
same extents of a Fourier curve fitted to the midpoints of the pairs of the drop's and
the bulk's first rows: the phase boundary itself; pairs of any gap up to 3 dx,
:func:`sphehd.diagnostics.deformation_interface`), ``D_2D`` (theory,
unbounded fluid), ``D_over_D2D``, ``D_2D_box`` and ``D_over_D2D_box`` (the same
small-deformation theory in this box, :func:`sphehd.box_theory.drop_in_box_linear`: the
limit D / Ca_E approaches as E0 falls; 0.990 D_2D for SD1 and 0.764 D_2D for SD4 at
L/R = 8), ``Ca_E``, ``D_rel_error`` against the Basilisk reference of the preset,
``t_steady``, ``centroid_drift`` (/a), ``area_drift``, ``u_theta_45`` (surface tangential
velocity at 45 degrees from the field: the coefficient c of a least-squares fit
u_theta = c sin 2 theta over the particles within dx of r = a), ``u_theta_45_theory``
(= -U of SPEC V4, unbounded), ``u_theta_45_box`` (Stokes theory in this box: 0.982 of it
for SD1, 0.871 for SD4), ``circulation`` ("equator_to_pole" when c < 0),
``oscillation_period`` (mean time between maxima of D; reference T2), ``t_drift``,
``u_theta_45_before_drift`` and ``D_before_drift`` (the means of u_theta_45 and D over
the last T2 before the centroid first drifts half a radius: the R < S drops drift
sideways, SPEC V3; ``circulation`` is then read before the drift),
``circulation_inner_ratio``
(the circulation inside the drop against SPEC V4's Stokes flow, away from the smeared
interface: :func:`_profile_metrics`), ``tangential_stress_ratio`` (the electric force's
tangential moment against the sharp-interface stress,
:func:`sphehd.circulation.tangential_stress_ratio`);
``gap_pole`` and ``gap_equator`` (the final radial gap, in dx, between the drop's and the
bulk's first rows at the poles and at the equator: 1 at t = 0; how far a circulation
has strained the arrangement at the interface, :func:`sphehd.diagnostics.first_row_gaps`);
SPEC V4's profiles of the final state (v_r along theta = 0, v_theta along 45 degrees,
with the Stokes values) go to profiles.csv. ``E0 = 0`` with an
initial deformation ``D0`` (area-preserving ellipse) is the free capillary oscillation. The series D(t),
D_moments(t), D_interface(t), centroid, u_theta_45(t) and the two gaps go to series.csv.

Numerical override (declared, SPEC 12): ``shift_alpha = 0.2``, ``void_relax = 0.2``
(``numerics_overrides`` says
why: slow flow under the capillary time step).

``relay_every`` (experimental, :mod:`sphehd.physics.relay`) re-lays the interface band
on rows parallel to the fitted boundary every so many seconds, spread over
``relay_steps`` steps (0: 80 % of the interval) and with the density around the band
evened by ``relay_relax`` Fickian iterations. It keeps the first rows' gaps near 1 dx
in the Stokes regime (mu = 10, resolution 160, E0 = 0.25: D / D_2D_box 0.966 / 1.011 for
SD1 and 0.993 / 1.027 for SD4, contour / moments); it cannot keep up
with the presets' mu = 1 circulations (SD4 re-laid every second: D -12 %).

Tolerances (SD1 defaults; the D reference and bound follow the preset: 7 % for SD1-SD3,
15 % for SD4-SD5 at resolution 240):

{TOLERANCES}
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import analytical as an
from .. import diagnostics as dg
from ..circulation import (circulation_inner_ratio, circulation_profiles,
                           sharp_tangential_stress, surface_u_theta, tangential_stress_ratio)
from ..box_theory import drop_in_box_linear
from ..materials import Fluid
from ..params import ConfigError, param
from ..physics.ghost_fluid import star_levelset
from ..physics.relay import Relay
from ..simulation import Simulation
from .. import problem as pb
from ..layout import Sphere
from ._common import (SLOW_FLOW_SHIFT, SLOW_FLOW_SHIFT_REASON, SYMMETRY, SYMMETRY_DOC,
                      Tolerance, drop_particles, symmetric_domain, symmetry_axes,
                      tolerance_table_doc)

NAME = "ehd_drop"
REFERENCE_LENGTH = "box side L"
TIME_DEPENDENT = True

# (eps_d, cond_d, eps_b, cond_b, gamma): SPEC V3 (S, R) with the bulk values that follow
PRESETS = {
    "sd1": (0.3, 40.0, 0.6, 20.0, 1.0),
    "sd2": (0.5, 40.0, 1.0, 20.0, 1.0),
    "sd3": (0.5, 150.0, 1.0, 50.0, 1.0),
    "sd4": (0.5, 1.0, 1.0, 20.0, 1.0),
    "sd5": (3.0, 10.0, 0.6, 20.0, 3.0),
}
# Basilisk 2D VOF at 64 cells per diameter (SPEC V3) and the thesis's D_N (not a target)
D_BASILISK = {"sd1": 0.0631, "sd2": 0.1096, "sd3": 0.1418, "sd4": -0.066, "sd5": -0.219}
D_THESIS = {"sd1": 0.077, "sd2": 0.121, "sd3": 0.157, "sd4": -0.040, "sd5": -0.097}
D_BOUND = {"sd1": 0.07, "sd2": 0.07, "sd3": 0.07, "sd4": 0.15, "sd5": 0.15}


@dataclass(frozen=True)
class Params:
    preset: str = param("sd1", choices=("sd1", "sd2", "sd3", "sd4", "sd5", "none"),
                        doc="material set of SPEC V3 ('none': give all values)")
    eps_d: float | None = param(None, unit="F/m", low=0.0, low_open=True, kind=float,
                                doc="drop permittivity (unset: the preset's)")
    cond_d: float | None = param(None, unit="S/m", low=0.0, kind=float,
                                 doc="drop conductivity (unset: the preset's)")
    eps_b: float | None = param(None, unit="F/m", low=0.0, low_open=True, kind=float,
                                doc="bulk permittivity (unset: the preset's)")
    cond_b: float | None = param(None, unit="S/m", low=0.0, kind=float,
                                 doc="bulk conductivity (unset: the preset's)")
    S: float | None = param(None, low=0.0, low_open=True, kind=float,
                            doc="eps_d/eps_b (unset: from eps_d)")
    R_ratio: float | None = param(None, low=0.0, kind=float,
                                  doc="cond_d/cond_b (unset: from cond_d)")
    gamma: float | None = param(None, unit="N/m", low=0.0, low_open=True, kind=float,
                                doc="surface tension (unset: the preset's)")
    E0: float = param(1.0, unit="V/m", low=0.0, doc="applied field (0: none, a capillary "
                                                     "oscillation test with D0)")
    ramp_periods: float = param(0.0, low=0.0, high=20.0,
                                doc="switch-on time of the field in capillary periods T2: "
                                    "E0^2 rises linearly over it (0: at t = 0, SPEC V3)")
    D0: float = param(0.0, low=-0.5, high=0.5, doc="initial deformation (area-preserving "
                                                    "ellipse, > 0 along the field)")
    mu_d: float = param(1.0, unit="Pa s", low=0.0, low_open=True, doc="drop viscosity")
    mu_b: float = param(1.0, unit="Pa s", low=0.0, low_open=True, doc="bulk viscosity")
    rho_d: float = param(1000.0, unit="kg/m^3", low=0.0, low_open=True, doc="drop density")
    rho_b: float = param(1000.0, unit="kg/m^3", low=0.0, low_open=True, doc="bulk density")
    R_drop: float = param(0.5, unit="m", low=0.0, low_open=True, doc="drop radius a")
    L_over_R: float = param(8.0, low=3.0, high=100.0, doc="box side over R_drop")
    resolution: int = param(240, low=16, high=8000, doc="particles across the box side")
    t_end: float = param(300.0, unit="s", low=0.0, low_open=True,
                         doc="end time (the steady-state test may stop earlier)")
    steady_stop: bool = param(True, doc="stop when D is steady (SPEC V3 test)")
    pressure_bc: str = param("mean_zero", choices=("mean_zero", "dirichlet_top"),
                             doc="pressure condition")
    mode: str = param("leaky", choices=("leaky", "perfect"), doc="dielectric model")
    layout: str = param("rings", choices=("rings", "rings_relaxed"),
                        doc="initial particles: rings around the drop out to R + 4 dx, "
                            "or rings only within 4 dx of the interface with relaxed "
                            "seams (removes SD1's t = 0 electric-force overdrive)")
    relay_every: float = param(0.0, unit="s", low=0.0,
                               doc="re-lay the interface band on rows parallel to the "
                                   "boundary every this many seconds (0: never; "
                                   "experimental, physics/relay.py)")
    relay_width: int = param(3, low=1, high=8, doc="rows each side re-laid by relay_every")
    relay_steps: int = param(0, low=0, high=100000,
                             doc="steps over which each re-lay is spread (0: 80 % of the "
                                 "steps between re-lays at the current dt; 1: at once)")
    relay_relax: int = param(40, low=0, high=1000,
                             doc="Fickian iterations evening out the density around each "
                                 "re-laid band (0: none)")
    dim: int = param(2, low=2, high=3, doc="dimensions (3: a sphere, the field along y)")
    symmetry: str = param("none", choices=SYMMETRY, doc=SYMMETRY_DOC + "; the plane y = c "
                          "is normal to the field, with phi = 0 on it")

    def validate(self):
        materials(self)
        axes = symmetry_axes(self.dim, self.symmetry)
        if self.dim == 3 or axes:
            what = f"dim = {self.dim}, symmetry = {self.symmetry!r}"
            if self.D0 != 0.0:
                raise ConfigError(f"parameter 'D0' = {self.D0!r}: an initial deformation "
                                  f"needs dim = 2 without symmetry ({what}); use D0 = 0")
            if self.relay_every > 0:
                raise ConfigError(f"parameter 'relay_every' needs dim = 2 without symmetry "
                                  f"({what}); use 0")
            if self.pressure_bc == "dirichlet_top" and 1 in axes:
                raise ConfigError("parameter 'pressure_bc' = 'dirichlet_top' needs the top "
                                  "side, which the symmetry plane y removes; use mean_zero")
            if self.layout != "rings":
                raise ConfigError(f"parameter 'layout' = {self.layout!r}: with {what} the "
                                  "drop is laid on relaxed shells; leave layout = 'rings'")
            if self.resolution % 2:
                raise ConfigError(f"parameter 'resolution' = {self.resolution}: with {what}"
                                  " it must be even (the centre planes between particles)")
        if self.resolution / self.L_over_R < 4:
            raise ConfigError(f"parameter 'resolution': the drop radius must span at least "
                              f"4 particles (resolution / L_over_R = "
                              f"{self.resolution / self.L_over_R:.3g})")


RATIO_RANGE = (1e-6, 1e6)


def materials(p: Params):
    """(eps_d, cond_d, eps_b, cond_b, gamma, overridden keys) from preset and overrides
    (SPEC 11); ConfigError when the combination is incomplete or contradictory."""
    base = PRESETS.get(p.preset, (None,) * 5)
    names = ("eps_d", "cond_d", "eps_b", "cond_b", "gamma")
    vals = dict(zip(names, base))
    overridden = []
    for k in ("eps_b", "cond_b", "gamma"):
        if getattr(p, k) is not None:
            vals[k] = getattr(p, k)
            overridden.append(k)
    ratio = p.S is not None or p.R_ratio is not None
    if ratio:
        if p.S is None or p.R_ratio is None:
            raise ConfigError("parameters 'S' and 'R_ratio' go together: give both "
                              f"or neither (S = {p.S!r}, R_ratio = {p.R_ratio!r})")
        if p.eps_d is not None or p.cond_d is not None:
            raise ConfigError("give either 'S' and 'R_ratio' or 'eps_d' and 'cond_d', not "
                              "both (SPEC 11)")
        vals["eps_d"] = p.S * vals["eps_b"]
        vals["cond_d"] = p.R_ratio * vals["cond_b"]
        overridden += ["S", "R_ratio"]
    else:
        for k in ("eps_d", "cond_d"):
            if getattr(p, k) is not None:
                vals[k] = getattr(p, k)
                overridden.append(k)
    missing = [k for k in names if vals[k] is None]
    if missing:
        raise ConfigError(f"preset {p.preset!r}: parameter(s) {', '.join(missing)} must be "
                          "given (or choose a preset sd1...sd5)")
    if p.mode == "leaky":
        for k in ("cond_d", "cond_b"):
            if vals[k] <= 0:
                raise ConfigError(f"parameter {k!r} = {vals[k]!r} S/m: a leaky dielectric "
                                  "needs a conductivity > 0; for perfect dielectrics (no "
                                  "conduction) use mode=perfect")
    # property ratios the linear systems can carry in double precision (the fuzzing drew
    # cond_b = 2e-232 against cond_d = 0.46; the potential matrix then lost its coarse
    # diagonals to underflow); a perfect dielectric's conductivities do not enter
    pairs = [("eps_d", "eps_b", "S = eps_d/eps_b")]
    if p.mode == "leaky":
        pairs.insert(0, ("cond_d", "cond_b", "R = cond_d/cond_b"))
    for a, b, what in pairs:
        ratio = vals[a] / vals[b]
        if not (RATIO_RANGE[0] <= ratio <= RATIO_RANGE[1]):
            raise ConfigError(f"parameters {a!r} and {b!r}: {what} = {ratio:.3g} is outside "
                              f"the allowed range [{RATIO_RANGE[0]:g}, {RATIO_RANGE[1]:g}]")
    return (vals["eps_d"], vals["cond_d"], vals["eps_b"], vals["cond_b"], vals["gamma"],
            overridden)


def ratios(p: Params):
    """(S, R, M) of the theory: permittivity, conductivity and viscosity ratios, drop over
    bulk. A perfect dielectric's field follows the permittivities, so its R is S (no
    circulation, R - S = 0)."""
    eps_d, cond_d, eps_b, cond_b, _, _ = materials(p)
    S = eps_d / eps_b
    return S, (S if p.mode == "perfect" else cond_d / cond_b), p.mu_d / p.mu_b


def _is_pure_preset(p):
    return p.preset != "none" and not materials(p)[5]


def tolerances_3d(p: Params):
    """The sphere's rows (SPEC 13, issue 28), against Taylor's (1966) small-deformation
    theory for creeping flow in an unbounded fluid: judged when Ca_E <= 0.3 and the
    surface flow's Reynolds number rho_b |U_s| a / mu_b <= 1, at a = 10 dx (resolution
    80 in the 8a box) or finer. D within 5 % of D_T at Ca_E <= 0.1 (10 % for R < S, the
    oblate drops), within 10 % at Ca_E <= 0.3; u_theta_45 within 15 % of U_s at
    Ca_E <= 0.1; the circulation's direction at any Ca_E."""
    eps_d, cond_d, eps_b, cond_b, gamma, _ = materials(p)
    S, R, M = ratios(p)
    rows = []
    if p.mode == "leaky" and p.E0 > 0 and abs(R - S) > 1e-3 * max(R, S):
        rows.append(Tolerance("circulation", an.circulation_direction(S, R), "equals",
                              None, general=True))
    ca = an.ca_e(eps_b, p.E0, p.R_drop, gamma)
    Us = an.surface_velocity_taylor_3d(eps_b, p.E0, p.R_drop, p.mu_b, S, R, M)
    if p.E0 <= 0 or ca > 0.3 * (1 + 1e-9) or p.rho_b * abs(Us) * p.R_drop / p.mu_b > 1.0 \
            or p.L_over_R < 8.0:
        return rows
    at = {"resolution": 10 * p.L_over_R, "dim": 3}
    D_T = an.D_taylor_3d(S, R, M, ca)
    small = ca <= 0.1 * (1 + 1e-9)
    bound = (0.05 if R >= S else 0.10) if small else 0.10
    rows.append(Tolerance("D", D_T, "relative", bound, at,
                          f"Taylor 1966, Ca_E = {ca:.3g}", general=True))
    if small and p.mode == "leaky" and Us != 0.0:
        rows.append(Tolerance("u_theta_45", Us, "relative", 0.15, at,
                              "Taylor 1966 surface velocity", general=True))
    return rows


def tolerances(p: Params):
    if p.dim == 3:
        return tolerances_3d(p)
    rows = []
    if _is_pure_preset(p) and p.E0 == 1.0:
        rows.append(Tolerance("D", D_BASILISK[p.preset], "relative", D_BOUND[p.preset],
                              {"resolution": 240, "t_end": 300.0, "preset": p.preset},
                              "Basilisk 2D VOF, 64 cells per diameter"))
    eps_d, cond_d, eps_b, cond_b, gamma, _ = materials(p)
    S, R, M = ratios(p)
    if _is_pure_preset(p) and p.preset == "sd1" and p.E0 == 0.5:
        # SPEC V3's small-field check, against the small-deformation theory
        rows.append(Tolerance("D", an.D_2D(S, R, an.ca_e(eps_b, 0.5, p.R_drop, gamma)),
                              "relative", 0.05,
                              {"resolution": 240, "t_end": 300.0, "preset": "sd1", "E0": 0.5},
                              "small-deformation theory D_2D"))
    if _is_pure_preset(p) and p.preset == "sd4" and p.E0 == 0.25:
        # SPEC V4: the surface velocity at 45 degrees in the Stokes regime, on V3's drop
        rows.append(Tolerance("u_theta_45",
                              -an.circulation_U(eps_b, 0.25, p.R_drop, p.mu_b, S, R, M),
                              "relative", 0.15,
                              {"resolution": 240, "t_end": 300.0, "preset": "sd4", "E0": 0.25},
                              "Stokes flow around the drop"))
    if p.mode == "leaky" and p.E0 > 0 and abs(R - S) > 1e-3 * max(R, S):
        # the sign of R - S sets the direction; at R = S (a perfect dielectric, or no
        # field) there is no circulation to judge
        rows.append(Tolerance("circulation", an.circulation_direction(S, R),
                              "equals", None, general=True,
                              note="before the sideways drift, when the drop drifts"))
    return rows


TOLERANCES = tolerances(Params())
__doc__ = __doc__.format(TOLERANCES=tolerance_table_doc(TOLERANCES))


def dimensionless(p: Params) -> dict:
    eps_d, cond_d, eps_b, cond_b, gamma, _ = materials(p)
    S, R, _ = ratios(p)
    ca = an.ca_e(eps_b, p.E0, p.R_drop, gamma)
    U = abs(an.circulation_U(eps_b, p.E0, p.R_drop, p.mu_b, S, R, p.mu_d / p.mu_b))
    return {"S": S, "R": R, "M": p.mu_d / p.mu_b, "Ca_E": ca, "D_2D": an.D_2D(S, R, ca),
            "Oh": p.mu_b / np.sqrt(p.rho_b * gamma * p.R_drop),
            "Re_circulation": p.rho_b * U * p.R_drop / p.mu_b,
            "T2": an.capillary_period(p.rho_d, p.rho_b, p.R_drop, gamma),
            "charge_relaxation_time_b": eps_b / cond_b if cond_b > 0 else float("inf")}


def _profile_metrics(sim, ref) -> dict:
    """SPEC V4's profiles of the final state about the drop's centroid (``profiles.csv``)
    and ``circulation_inner_ratio``: the least-squares factor c of v_r(theta = 0) ~ c
    v_r,Stokes over the drop's interior r < a - 2h, away from the smeared interface, so a
    measure of the circulation's strength that the interface width does not lower;
    ``circulation_inner_ratio_box`` and ``tangential_stress_ratio_box``: the same against
    the Stokes theory in this box (:mod:`sphehd.box_theory`; the interior flow's n = 2
    mode has the unbounded radial shape, so only the amplitude changes)."""
    p = sim.params
    m = sim.model
    U = -ref["u_theta_45"]
    if not U:
        return {}
    center = dg.centroid(m)
    pr = circulation_profiles(m.particles.x, m.particles.v, center, p.R_drop, m.h, U)
    sim.tables = {"profiles.csv": pr}
    out = {"circulation_inner_ratio": circulation_inner_ratio(pr, m.h, p.R_drop)}
    out["circulation_inner_ratio_box"] = out["circulation_inner_ratio"] \
        / ref["box_circulation_factor"]
    f_e = m.particles.fields.get("f_e")
    if f_e is not None:
        eps_d, cond_d, eps_b, cond_b, _, _ = materials(p)
        out["tangential_stress_ratio"] = tangential_stress_ratio(
            m.particles.x, f_e, m.particles.vol, center, p.R_drop,
            eps_b, p.E0, *ratios(p)[:2])
        out["tangential_stress_ratio_box"] = out["tangential_stress_ratio"] \
            / ref["box_tangential_stress_factor"]
    return out


GHOST_FLUID_WARNING = (
    "numerics.potential_operator = 'ghost_fluid' on ehd_drop is experimental: its potential "
    "is more accurate (interior field of SD4 at t = 0, resolution 80: -0.8 % against "
    "+2.1 % with the harmonic mean), but the Maxwell-stress force, computed from the "
    "full-support E across the interface, then falls short, so the drops deform less: "
    "SD1 at 80 D = 0.0564 (harmonic 0.0614, Basilisk 0.0631), SD4 about -0.035 (harmonic "
    "-0.0639, Basilisk -0.066); with electric_force = 'traction' SD1 is 0.0640 but SD4 "
    "deforms at half the rate and drifts")


def _drop_levelset(model, ctx):
    """Level set of the drop for ``potential_operator = "ghost_fluid"``: a Fourier curve
    fitted to the particles (:func:`sphehd.physics.ghost_fluid.star_levelset`).
    Experimental (:data:`GHOST_FLUID_WARNING`)."""
    return star_levelset(model.particles.x, model.particles.phase, ctx.nl, model.dx)


def numerics_overrides(p: Params) -> dict:
    return {**SLOW_FLOW_SHIFT, "void_relax": 0.2}


numerics_overrides.__doc__ = SLOW_FLOW_SHIFT_REASON + """

For ``ehd_drop`` the density term is 0.2 instead of 0.05. With 0.05, SD5 at resolution
80 fails at t = 245 s every time: the drop drifts sideways (as in Basilisk, SPEC V3)
until its circulation reaches a bottom corner, where a particle 0.2-0.3 dx from the side
wall sits at a pressure 1 Pa below its neighbours and the velocity there grows by e every
second. With 0.2 SD5 runs to t = 300 s. Going from 0.05 to 0.2 moves D at resolution 80
by -0.7 % (SD1), +1.3 % (SD2) and -1.2 % (SD4). The SD1, SD2 and SD4 runs at 240 in
docs/status.md use 0.05."""


def _fluids_physics(p: Params):
    """The two Fluids (bulk, drop), the physics by name and the capillary period T2."""
    eps_d, cond_d, eps_b, cond_b, gamma, _ = materials(p)
    fluids = [Fluid(rho=p.rho_b, mu=p.mu_b, eps=eps_b, cond=cond_b),
              Fluid(rho=p.rho_d, mu=p.mu_d, eps=eps_d, cond=cond_d)]
    physics = ["surface_tension"]
    if p.E0 > 0:
        physics.append("ehd" if p.mode == "leaky" else "ehd_perfect")
    return fluids, physics, an.capillary_period(p.rho_d, p.rho_b, p.R_drop, gamma)


def _finish(sim, p: Params, c, T2, overridden):
    """What both builds keep: the centre, T2, the initial area, the steady test."""
    sim.case_data.update(center=c, T2=T2, area0=dg.area(sim.model), t_steady=None)
    if overridden:
        sim.notes.append("preset values overridden by: " + ", ".join(overridden))
    if p.steady_stop:
        sim.stop_when = steady_test
    return sim


def _build_symmetric(p: Params, numerics) -> Simulation:
    """The drop in 3D or on part of its box (``dim``, ``symmetry``): built with the
    problem builder, the sphere (circle) on relaxed shells, the field along y; with the
    plane y = c a symmetry side, the potential is odd about it (0 there, E0 L/2 on the
    top electrode)."""
    gamma, overridden = materials(p)[4:]
    L = p.L_over_R * p.R_drop
    dx = L / p.resolution
    c = np.full(p.dim, L / 2)
    axes = symmetry_axes(p.dim, p.symmetry)
    sides = {} if p.E0 <= 0 else {"y+": pb.Side(potential=p.E0 * (L / 2 if 1 in axes
                                                                   else L))}
    if p.E0 > 0 and 1 not in axes:
        sides["y-"] = pb.Side(potential=0.0)
    if p.pressure_bc == "dirichlet_top":
        sides["y+"] = pb.Side(pressure=0.0, potential=sides.get("y+", pb.Side()).potential)
    domain = symmetric_domain((0.0,) * p.dim, (L,) * p.dim, c, axes, sides,
                              plane_potential={1: 0.0} if p.E0 > 0 else None)
    fluids, physics, T2 = _fluids_physics(p)

    def rec(s):
        m = s.model
        cen = dg.centroid(m)
        row = dict(t=m.time, D=dg.deformation_rays(m, c, axis=1),
                   D_moments=dg.deformation_moments(m, axis=1)[0], D_interface=np.nan,
                   centroid_x=cen[0], centroid_y=cen[1],
                   u_theta_45=surface_u_theta(m, c, p.R_drop), max_speed=dg.max_speed(m),
                   area_drift=dg.area(m) / s.case_data["area0"] - 1.0,
                   gap_pole=np.nan, gap_equator=np.nan)
        if p.dim == 3:
            row["centroid_z"] = cen[2]
        s.record(**row)
    sim = pb.build(domain, dx, fluids, p.t_end, shapes=[Sphere(tuple(c), p.R_drop)],
                   physics=physics, gamma=gamma, numerics=numerics, params=p,
                   record=(), field_ramp=p.ramp_periods * T2)
    sim.add_callback(rec, every_time=T2 / 40, name="series")
    return _finish(sim, p, c, T2, overridden)


def build(p: Params, numerics=None) -> Simulation:
    if p.dim == 3 or p.symmetry != "none":
        return _build_symmetric(p, numerics)
    if numerics is not None and numerics.potential_operator == "ghost_fluid" and p.E0 > 0:
        import warnings
        warnings.warn(GHOST_FLUID_WARNING, stacklevel=2)
    gamma, overridden = materials(p)[4:]
    L = p.L_over_R * p.R_drop
    dx = L / p.resolution
    c = np.array([L / 2, L / 2])
    k = np.sqrt((1 + p.D0) / (1 - p.D0))      # semi-axes a/k across, a k along the field

    def ellipse(x):
        rel = x - c
        return (rel[:, 0] * k / p.R_drop) ** 2 + (rel[:, 1] / (k * p.R_drop)) ** 2 < 1.0
    parts = drop_particles((0.0, 0.0), (L, L), dx, c, p.R_drop, inside=ellipse,
                           relaxed=p.layout == "rings_relaxed")
    sides = {"y-": pb.Side(potential=0.0 if p.E0 > 0 else None),
             "y+": pb.Side(pressure=0.0 if p.pressure_bc == "dirichlet_top" else None,
                           potential=p.E0 * L if p.E0 > 0 else None)}
    fluids, physics, T2 = _fluids_physics(p)
    relay = [Relay(p.relay_every, steps=p.relay_steps, width=p.relay_width,
                   relax=p.relay_relax)] if p.relay_every > 0 else []

    def rec(s):
        m = s.model
        cen = dg.centroid(m)
        gaps = dg.first_row_gaps(m.particles.x, m.particles.phase, m.dx, axis=1)
        return dict(D=dg.deformation_extent(m, axis=1),
                    D_moments=dg.deformation_moments(m, axis=1)[0],
                    D_interface=dg.deformation_interface(m, axis=1),
                    centroid_x=cen[0], centroid_y=cen[1],
                    u_theta_45=surface_u_theta(m, c, p.R_drop), max_speed=dg.max_speed(m),
                    area_drift=dg.area(m) / s.case_data["area0"] - 1.0,
                    gap_pole=gaps["pole"], gap_equator=gaps["equator"])
    sim = pb.build(pb.Domain((0.0, 0.0), (L, L), sides), dx, fluids, p.t_end, layout=parts,
                   physics=physics, gamma=gamma, numerics=numerics, params=p,
                   record=(rec,), record_dt=T2 / 40, field_ramp=p.ramp_periods * T2,
                   extra_terms=relay, potential_levelset=_drop_levelset)
    return _finish(sim, p, c, T2, overridden)


def _periods(sim):
    s = sim.series_arrays()
    t = s["t"]
    if len(t) < 10:
        return None
    T2 = sim.case_data["T2"]
    last = t > t[-1] - T2
    prev = (t > t[-1] - 2 * T2) & ~last
    return s, last, prev


DRIFT_LIMIT = 0.5    # centroid drift (in drop radii) after which D is taken as disturbed


def _before_drift(sim, s) -> dict:
    """D averaged over the last T2 before the centroid first drifts DRIFT_LIMIT radii.

    The R < S drops (SD4, SD5) carry a growing symmetry-breaking sideways drift (SPEC
    V3; Basilisk's harmonic-mean SD5 run drifts too). Once the drop has drifted a
    radius or two it meets a wall and the final-period D measures the wall contact,
    not the drop. ``t_drift`` is the first time the drift exceeds the limit (NaN if it
    never does; ``D_before_drift`` is then the final-period mean, like ``D``)."""
    t = s["t"]
    c = sim.case_data["center"]
    drift = np.hypot(s["centroid_x"] - c[0], s["centroid_y"] - c[1]) / sim.params.R_drop
    over = np.nonzero(drift > DRIFT_LIMIT)[0]
    t_d = float(t[over[0]]) if over.size else np.nan
    t_end = t_d if over.size else float(t[-1])
    sel = (t > t_end - sim.case_data["T2"]) & ((t < t_end) if over.size else (t <= t_end))
    if not sel.any():
        return {"t_drift": t_d, "D_before_drift": np.nan, "u_theta_45_before_drift": np.nan}
    return {"t_drift": t_d, "D_before_drift": float(np.mean(s["D"][sel])),
            "u_theta_45_before_drift": float(np.mean(s["u_theta_45"][sel]))}


def steady_test(sim) -> bool:
    """SPEC V3's steady-state test, evaluated on the recorded D series."""
    p = sim.params
    if sim.model.time < max(3.0, p.ramp_periods + 2.0) * sim.case_data["T2"]:
        return False
    got = _periods(sim)
    if got is None:
        return False
    s, last, prev = got
    if not last.any() or not prev.any():
        return False
    m_last, m_prev = np.mean(s["D"][last]), np.mean(s["D"][prev])
    p2p = np.ptp(s["D"][last])
    c = sim.case_data["center"]
    drift = np.hypot(s["centroid_x"][-1] - c[0], s["centroid_y"][-1] - c[1]) / p.R_drop
    ok = (abs(m_last - m_prev) <= 0.01 * abs(m_last) and p2p <= 0.02 * abs(m_last)
          and drift <= 0.02)
    if ok and sim.case_data["t_steady"] is None:
        sim.case_data["t_steady"] = sim.model.time
    return ok


def reference(p: Params) -> dict:
    eps_d, cond_d, eps_b, cond_b, gamma, _ = materials(p)
    S, R, M = ratios(p)
    ca = an.ca_e(eps_b, p.E0, p.R_drop, gamma)
    out = {"D_2D": an.D_2D(S, R, ca), "D_taylor_3d": an.D_taylor_3d(S, R, M, ca),
           "Ca_E": ca, "circulation": an.circulation_direction(S, R),
           "u_theta_45": -an.circulation_U(eps_b, p.E0, p.R_drop, p.mu_b, S, R, M),
           "oscillation_period": an.capillary_period(p.rho_d, p.rho_b, p.R_drop, gamma)}
    # an estimate of what the box does to the Stokes circulation (SPEC V4 is unbounded):
    # no-slip circles of radius L/2 and L/sqrt(2) bracket the square's walls, and the
    # electrodes' first image changes the field at the drop by the factor of
    # inclusion_interior_field_box, so the electric stress by its square
    L = p.L_over_R * p.R_drop
    image = an.inclusion_interior_field_box(1.0, R, p.R_drop, L) \
        / an.inclusion_interior_field(1.0, R)
    out["u_theta_45_box_range"] = [
        out["u_theta_45"] * image**2 * an.circulation_confinement(b / p.R_drop, M)
        for b in (L / 2, L / np.sqrt(2))]
    # the same small-deformation theory in this box (walls no-slip, electrodes top and
    # bottom, insulating sides): sphehd.box_theory, exact to 1e-5
    box = drop_in_box_linear(S, R, M, p.L_over_R)
    out["D_2D_box"] = box["D_extents"] * ca
    out["u_theta_45_box"] = box["u_theta_45"] * eps_b * p.E0**2 * p.R_drop / p.mu_b
    # the box's circulation and tangential electric stress over their unbounded values
    T = sharp_tangential_stress(1.0, 1.0, S, R)
    out["box_circulation_factor"] = out["u_theta_45_box"] / out["u_theta_45"] \
        if out["u_theta_45"] else np.nan
    out["box_tangential_stress_factor"] = box["f_t2"] / T if T else np.nan
    if p.dim == 3:
        # a sphere: Taylor's (1966) deformation and surface velocity, unbounded (the 2D
        # box theory does not apply)
        out["u_theta_45"] = an.surface_velocity_taylor_3d(eps_b, p.E0, p.R_drop, p.mu_b,
                                                          S, R, M)
        for k in ("u_theta_45_box_range", "D_2D_box", "u_theta_45_box",
                  "box_circulation_factor", "box_tangential_stress_factor"):
            out[k] = np.nan if k != "u_theta_45_box_range" else [np.nan, np.nan]
    if _is_pure_preset(p):
        out["D_basilisk"] = D_BASILISK[p.preset] if p.E0 == 1.0 else None
        out["D_thesis"] = D_THESIS[p.preset] if p.E0 == 1.0 else None
    return out


def _finite_mean(v):
    """Mean of the finite entries (a series that began after a resume is NaN before)."""
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return float(np.mean(v)) if v.size else np.nan


def measure(sim) -> dict:
    p = sim.params
    c = sim.case_data["center"]
    t_steady = sim.case_data["t_steady"]
    ref = reference(p)
    got = _periods(sim)
    s = sim.series_arrays()
    if got is not None:
        _, last, _ = got
    else:
        last = np.ones(len(s["t"]), dtype=bool)
    D = float(np.mean(s["D"][last]))
    out = {"D": D, "D_moments": float(np.mean(s["D_moments"][last])),
           "D_interface": _finite_mean(s["D_interface"][last]) if "D_interface" in s
           else np.nan,
           "D_2D": ref["D_2D"], "D_over_D2D": D / ref["D_2D"] if ref["D_2D"] else np.nan,
           "D_2D_box": ref["D_2D_box"],
           "D_over_D2D_box": D / ref["D_2D_box"] if ref["D_2D_box"] else np.nan,
           "Ca_E": ref["Ca_E"], "D_over_Ca_E": D / ref["Ca_E"] if ref["Ca_E"] else np.nan,
           "D_peak": float(s["D"][np.argmax(np.abs(s["D"]))]),
           "D_last_p2p": float(np.ptp(s["D"][last])),
           "t_steady": t_steady if t_steady is not None else np.nan,
           "centroid_drift": float(np.hypot(s["centroid_x"][-1] - c[0],
                                            s["centroid_y"][-1] - c[1]) / p.R_drop),
           "area_drift": float(s["area_drift"][-1]),
           "u_theta_45": float(np.mean(s["u_theta_45"][last])),
           "u_theta_45_theory": ref["u_theta_45"],
           "u_theta_45_box": ref["u_theta_45_box"],
           "u_theta_45_over_E0sq": float(np.mean(s["u_theta_45"][last])) / p.E0**2
           if p.E0 > 0 else np.nan,
           "oscillation_period": dg.oscillation_period(s["t"], s["D"]),
           "max_speed": float(s["max_speed"][-1])}
    for k in ("gap_pole", "gap_equator"):     # the final state's
        out[k] = float(s[k][-1]) if k in s else np.nan
    # the re-lays so far (the relay term acts at the first step past each multiple)
    out["relay_count"] = int(sim.model.time // p.relay_every) if p.relay_every > 0 else 0
    if p.dim == 2 and p.symmetry == "none":
        out.update(_profile_metrics(sim, ref))
    if p.dim == 3:
        out["D_taylor_3d"] = ref["D_taylor_3d"]
        out["D_over_D_taylor"] = D / ref["D_taylor_3d"] if ref["D_taylor_3d"] else np.nan
        out["D_moments_over_D_taylor"] = out["D_moments"] / ref["D_taylor_3d"] \
            if ref["D_taylor_3d"] else np.nan
    out.update(_before_drift(sim, s))
    # the drop's own circulation: before its drift when it drifted (after it, the drop
    # sits against a side wall)
    u = out["u_theta_45"] if np.isnan(out["t_drift"]) else out["u_theta_45_before_drift"]
    out["circulation"] = "equator_to_pole" if u < 0 else "pole_to_equator"
    if ref.get("D_basilisk"):
        out["D_rel_error"] = D / ref["D_basilisk"] - 1.0
    out["steady"] = t_steady is not None
    return out
