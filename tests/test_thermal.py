"""Heat conduction (explicit and implicit), Marangoni force, thermocapillary cases (issue 5)."""
import numpy as np
import pytest

from sphehd.boundaries import Box, ScalarBC
from sphehd.cases._common import lattice_particles
from sphehd.materials import Fluid
from sphehd.model import Model
from sphehd.physics.heat import HeatConduction
from sphehd.runner import run_case
from sphehd.timestepping import prepare


def _conduct(implicit, n=24, steps=40, layered=False):
    dx = 1.0 / n
    parts = lattice_particles((0.0, 0.0), (1.0, 1.0), dx)
    y = parts.x[:, 1]
    if layered:
        parts.phase[:] = (y > 0.5).astype(np.int32)
        parts.fields["T"] = np.zeros(parts.n)
    else:
        parts.fields["T"] = np.sin(np.pi * y)
    heat = HeatConduction({"y-": ScalarBC("dirichlet", 0.0),
                           "y+": ScalarBC("dirichlet", 1.0 if layered else 0.0)},
                          implicit=implicit)
    fluids = [Fluid(rho=1.0, mu=1.0, k=1.0, cp=1.0), Fluid(rho=1.0, mu=1.0, k=3.0, cp=1.0)]
    m = Model(parts, Box((0.0, 0.0), (1.0, 1.0)), dx, fluids, [heat])
    dt_exp = heat.max_dt(m)[0] if not implicit else None
    dt = dt_exp if dt_exp else 0.002
    if layered:
        dt = 0.02 if implicit else dt
    t = 0.0
    for _ in range(steps):
        ctx = prepare(m)
        ctx.dt = dt
        ctx.pending = {}
        heat.heat_stage(m, ctx)
        parts.fields["T"] = ctx.pending["T"]
        t += dt
    return m, t


@pytest.mark.parametrize("implicit", [False, True])
def test_sine_mode_decays_at_the_diffusion_rate(implicit):
    """T = sin(pi y) between T = 0 walls decays like exp(-pi^2 t) (alpha = 1)."""
    m, t = _conduct(implicit)
    T = m.particles.fields["T"]
    y = m.particles.x[:, 1]
    amp = float(np.dot(T, np.sin(np.pi * y)) / np.dot(np.sin(np.pi * y), np.sin(np.pi * y)))
    rate = -np.log(amp) / t
    # explicit: measured rate error 0.1 % at 24 particles; backward Euler adds its
    # first-order time error (dt = 0.002, pi^2 dt / 2 = 1 %)
    assert abs(rate / np.pi**2 - 1) < (0.003 if not implicit else 0.015), rate / np.pi**2


def test_two_layers_reach_the_series_conduction_profile():
    """Steady conduction through k = 1 | 3 layers: the flux is continuous across the
    interface (harmonic means), so the gradients are 1.5 and 0.5."""
    m, t = _conduct(True, n=20, steps=150, layered=True)
    T = m.particles.fields["T"]
    y = m.particles.x[:, 1]
    exact = np.where(y < 0.5, 1.5 * y, 0.75 + 0.5 * (y - 0.5))
    assert np.abs(T - exact).max() < 0.02


def run(case, **kw):
    res = run_case(case, kw, write=False, quiet=True)
    assert res["status"] == "ok", res["reason"]
    return res["metrics"]


def test_marangoni_static_fast():
    # lattice aligned with the interface: exact; jittered by 8 % of dx: 1.1e-3 measured
    assert run("marangoni_static", resolution=32, jitter=0.0)["rel_error"] < 1e-10
    m = run("marangoni_static", resolution=32, jitter=0.08, seeds=1)
    assert m["rel_error"] < 0.0017
    assert m["force_direction"] == "toward_cold"          # grad_s gamma points to the cold side
    assert abs(m["normal_force_per_length"]) < 1e-3 * m["force_per_length"]


def test_marangoni_static_expected_error_falls_with_resolution():
    # SPEC V6 / issue 5: the error must fall at each finer resolution. One jittered lattice
    # is one random draw; the expected error (RMS over 100 draws) measured 0.245, 0.167,
    # 0.118 % at 32, 64, 128 (200 draws); the bias (error of the mean force) about -0.05 %
    rms = []
    for r in (32, 64, 128):
        m = run("marangoni_static", resolution=r, seeds=100)
        assert m["seeds_evaluated"] == 100
        assert abs(m["rel_error_mean"]) < 0.0015
        rms.append(m["rel_error_rms"])
    assert rms[0] > 1.2 * rms[1] > 1.2**2 * rms[2], rms
    assert rms[2] < 0.0018                                   # SPEC's bound: 0.5 % at 128


def test_tc_migration_short_run_moves_toward_the_hot_wall():
    m = run("tc_migration", resolution=32, t_end=0.012)
    # the drop starts toward the hot wall at once (U/U_r 0.13 at t = 0.2 t_r measured)
    assert m["direction"] == "toward_hot"
    assert m["net_force_resting"] < NET_FORCE_32


def test_ehd_tc_runs_and_carries_all_fields(tmp_path):
    res = run_case("ehd_tc", {"resolution": 32, "t_end": 0.01}, out=tmp_path / "r",
                   quiet=True, snapshot_every=10)
    assert res["status"] == "ok", res["reason"]
    import sphehd
    snap = sphehd.load(tmp_path / "r")["final"]
    for k in ("T", "phi", "E", "q", "f_e"):
        assert k in snap, k
    assert np.all(np.isfinite(snap["T"])) and snap["T"].max() <= 300.0 + 1e-9


NET_FORCE_32 = 0.0106     # measured 7.05e-3 at 32 (2.9e-3 at 48, 1.5e-3 at 64)


@pytest.mark.parametrize("implicit,theta", [(False, 1.0), (True, 1.0), (True, 0.5)])
def test_poiseuille_start_up_explicit_and_implicit_viscosity(implicit, theta):
    """The backward-Euler viscous step reproduces the Poiseuille start-up (series solution),
    at 4x the explicit step for the implicit run; measured l2 errors at t = 0.3 s 0.41 %
    (explicit, resolution 20, 427 steps) and 0.25 % (implicit, dt_max = 4 x the viscous
    bound, 107 steps; backward Euler's lag offsets part of the spatial error: Crank-
    Nicolson, closer to the explicit run in time, gives 0.37 %)."""
    over = {"resolution": 20, "t_end": 0.3}
    if implicit:
        from sphehd.cases import poiseuille
        from sphehd.params import resolve
        sim = poiseuille.build(resolve(poiseuille.Params, {"resolution": 20}))
        dt_visc = sim.model.stable_dt()[0]
        over.update(viscous_implicit=True, viscous_form="hu_adams", dt_max=4 * dt_visc,
                    viscous_theta=theta)
    res = run_case("poiseuille", over, write=False, quiet=True)
    assert res["status"] == "ok", res["reason"]
    m = res["metrics"]
    bound = POIS_EXPLICIT if not implicit else POIS_IMPLICIT if theta == 1.0 else POIS_CN
    assert m["l2_error"] < bound, m
    if implicit:
        assert res["steps"] <= 0.3 / (4 * dt_visc) + 2


POIS_EXPLICIT = 0.0062
POIS_IMPLICIT = 0.0037
POIS_CN = 0.0045      # measured 0.374 % (Crank-Nicolson, dt_max = 4 x the viscous bound)


def _viscous_drop(form, implicit, mu_d=0.5, n=24):
    from sphehd.cases._common import drop_particles
    from sphehd.numerics import Numerics
    from sphehd.physics import Viscosity
    dx = 1.0 / n
    parts = drop_particles((0.0, 0.0), (1.0, 1.0), dx, (0.5, 0.5), 0.25)
    x = parts.x
    parts.v[:] = np.c_[np.sin(np.pi * x[:, 0]) * np.cos(np.pi * x[:, 1]) + 0.3 * x[:, 1],
                       -np.cos(np.pi * x[:, 0]) * np.sin(np.pi * x[:, 1]) + 0.2 * x[:, 0] ** 2]
    term = Viscosity()
    m = Model(parts, Box((0.0, 0.0), (1.0, 1.0)), dx,
              [Fluid(rho=1.0, mu=1.0), Fluid(rho=2.0, mu=mu_d)], [term],
              numerics=Numerics(viscous_form=form, viscous_implicit=implicit))
    m.ctx = prepare(m)
    return m, term


@pytest.mark.parametrize("form", ["full", "full_weighted"])
def test_implicit_full_viscous_step_carries_the_transpose_term(form):
    """The coupled backward-Euler step of the full forms differs from the component-wise
    (hu_adams) one by dt G(v*), G the explicit grad(mu).grad(v)^T term: checked at a
    small dt (relative error O(dt)), and at 50 times the explicit full-form bound the
    step stays bounded (no growth of the velocity)."""
    m, term = _viscous_drop(form, True)
    mh, termh = _viscous_drop("hu_adams", True)
    G = term.transpose_term(m, m.ctx, m.ctx.v_all, term.grad_mu(m, m.ctx))
    assert np.abs(G).max() > 0.1
    v = m.particles.v
    term.solver.rtol = termh.solver.rtol = 1e-12     # the difference is O(dt) of v
    err = {}
    for dt in (1e-5, 1e-6):
        v_full, infos = term.implicit_step(m, m.ctx, v.copy(), dt)
        v_hu, _ = termh.implicit_step(mh, mh.ctx, v.copy(), dt)
        assert infos[0].iterations < 30
        err[dt] = np.abs((v_full - v_hu) / dt - G).max()
    # measured 0.061 and 0.0061 against max |G| = 11.5 (first order in dt)
    assert err[1e-6] < 2e-3 * np.abs(G).max()
    assert err[1e-6] < 0.2 * err[1e-5]
    # explicit bound of the full form: 0.125 h^2 min(rho)/max(mu)
    me, terme = _viscous_drop(form, False)
    dt_e = terme.max_dt(me)[0]
    assert term.max_dt(m)[0] == np.inf
    term.solver.rtol = 1e-8
    v_big, _ = term.implicit_step(m, m.ctx, v.copy(), 50 * dt_e)
    assert np.all(np.isfinite(v_big))
    assert np.abs(v_big).max() <= np.abs(v).max()


def test_resting_force_of_a_half_drop_is_the_whole_drops():
    """tc_migration's net_force_resting on the half box (symmetry plane x = 0) unfolds the
    half drop across the plane (sphehd.diagnostics.net_force): the force across the plane
    cancels with the mirror image's, so it reads as on the whole box (0.00705 at 32;
    without the unfolding the half drop's capillary force across the plane reads 4.95)."""
    from sphehd.cases import tc_migration as tm
    from sphehd.params import resolve
    full, half = (tm.build(resolve(tm.Params, {"resolution": 32, "symmetry": s}))
                  .case_data["net_force_resting"] for s in ("none", "half"))
    assert full < 0.01 and abs(half / full - 1) < 0.05, (full, half)
