"""SPEC V4 profile sampling (sphehd.circulation.circulation_profiles) on an exact Stokes field."""
import numpy as np

from sphehd import analytical as an
from sphehd import circulation
from sphehd.cases import ehd_drop
from sphehd.physics.base import Term


def _stokes_lattice(U, a=0.5, dx=0.025, half=1.0, center=(2.0, 2.0)):
    g = np.arange(-half + dx / 2, half, dx)
    X, Y = np.meshgrid(g, g)
    x = np.stack([X.ravel(), Y.ravel()], axis=1)
    r = np.hypot(x[:, 0], x[:, 1])
    th = np.arctan2(x[:, 0], x[:, 1])           # from the vertical field axis
    vr, vt = an.circulation_velocity(r / a, th, U)
    er = np.stack([np.sin(th), np.cos(th)], axis=1)
    et = np.stack([np.cos(th), -np.sin(th)], axis=1)
    v = vr[:, None] * er + vt[:, None] * et
    return x + np.asarray(center), v


def test_profiles_of_the_stokes_field_match_it():
    U, a, dx = 0.003, 0.5, 0.025
    x, v = _stokes_lattice(U, a, dx)
    h = 1.5 * dx
    pr = circulation.circulation_profiles(x, v, (2.0, 2.0), a, h, U, rho_max=1.5, n=30)
    # the Shepard average smooths the kink at r = a (v_theta's slope jumps from -5U to
    # +3U): compare away from it; the sampled rays must carry the signs of cos/sin 2 theta
    far = np.abs(pr["rho"] - 1.0) > 2 * h / a
    for key in ("vr_0", "vt_45"):
        err = np.abs(pr[key][far] - pr[key + "_stokes"][far]).max()
        assert err < 0.03 * U, (key, err)
    assert np.abs(pr["vt_0"]).max() < 1e-3 * U
    assert np.abs(pr["vr_45"]).max() < 1e-3 * U
    # the Shepard average's O(h^2) smoothing of the curved interior profile: 1.46 % at
    # h = 0.075 a, and about a quarter of that at half the spacing
    ratio = circulation.circulation_inner_ratio(pr, h, a)
    assert abs(ratio - 1.0) < 0.02, ratio
    x2, v2 = _stokes_lattice(U, a, dx / 2)
    pr_fine = circulation.circulation_profiles(x2, v2, (2.0, 2.0), a, h / 2, U, n=30)
    ratio_fine = circulation.circulation_inner_ratio(pr_fine, h / 2, a)
    assert abs(ratio_fine - 1.0) < 0.4 * abs(ratio - 1.0), (ratio, ratio_fine)
    # a reversed field reads as the reversed circulation
    pr2 = circulation.circulation_profiles(x, -v, (2.0, 2.0), a, h, U, rho_max=1.5, n=30)
    assert abs(circulation.circulation_inner_ratio(pr2, h, a) + ratio) < 1e-12


def test_circulation_confinement():
    # M = 1: the surface velocity inside a no-slip circle of radius beta a is 1 - 1/beta^2
    # of the unbounded one; a more viscous drop (M = 10) feels the wall less
    for beta in (2.0, 4.0, 8.0):
        assert abs(an.circulation_confinement(beta) - (1 - 1 / beta**2)) < 1e-12
    assert an.circulation_confinement(4.0, 10.0) > an.circulation_confinement(4.0, 1.0) \
        > an.circulation_confinement(4.0, 0.1)
    assert abs(an.circulation_confinement(1e4, 0.1) - 1.0) < 1e-6
    # the box bracket of SD4 at L/R = 8: walls (0.94-0.97) and the field's image (0.91)
    lo, hi = ehd_drop.reference(ehd_drop.Params(preset="sd4", E0=0.25))["u_theta_45_box_range"]
    U = ehd_drop.reference(ehd_drop.Params(preset="sd4", E0=0.25))["u_theta_45"]
    assert 0.85 < lo / U < hi / U < 0.89


def test_one_sided_field_gradient_restores_the_sd4_circulation():
    """SPEC V4 (SD4, E0 = 0.25, Stokes regime with mu = 10, a = 6 dx): the full-support
    gradient averages E across the interface, which spreads the tangential electric
    force over +/- 2.5 dx and leaves the interior circulation at 0.62 of Stokes
    (measured); the gradient one-sided in its normal component (numerics.electric_gradient
    = "phase_normal") keeps the force within +/- 1.5 dx: 0.893 measured, against 0.871 of
    the Stokes theory in the L = 8a box with the field's images (box_theory; +2.5 %)."""
    from sphehd.runner import run_case
    kw = dict(preset="sd4", E0=0.25, resolution=48, mu_d=10.0, mu_b=10.0, t_end=100.0,
              steady_stop=False)
    full = run_case("ehd_drop", {**kw, "electric_gradient": "full"}, write=False,
                    quiet=True)["metrics"]
    normal = run_case("ehd_drop", {**kw, "electric_gradient": "phase_normal"}, write=False,
                      quiet=True)["metrics"]
    assert normal["circulation"] == full["circulation"] == "pole_to_equator"
    assert full["circulation_inner_ratio"] < 0.7
    assert 0.8 < normal["circulation_inner_ratio"] < 1.0
    assert abs(normal["tangential_stress_ratio"] - 1.0) < 0.06


class _ImposedTangentialStress(Term):
    """T sin 2 theta |grad C| e_theta: the sharp-interface tangential electric stress of a
    circular drop imposed as a force, without a field."""
    name = "imposed_tangential_stress"

    def __init__(self, T, center):
        self.T, self.center = T, np.asarray(center, float)

    def acceleration(self, model, ctx):
        x = model.particles.x - self.center
        th = np.arctan2(x[:, 0], x[:, 1])
        delta = np.sqrt((ctx.gradC**2).sum(axis=1))
        e_t = np.stack([np.cos(th), -np.sin(th)], axis=1)
        f = (self.T * np.sin(2 * th) * delta)[:, None] * e_t
        model.particles.fields["f_e"] = f
        return f / model.particles.rho[:, None]


def test_flow_solver_answers_an_imposed_tangential_stress_with_the_stokes_circulation(
        monkeypatch):
    """The flow half of SPEC V4: SD4's drop (a = 6 dx, mu = 10, L = 8a) driven by the
    sharp tangential stress as a force circulates at 0.952 of the unbounded Stokes value
    inside (measured), against 0.9506 of the Stokes flow in the no-slip box
    (box_theory.imposed_traction_circulation): +0.15 %. So a circulation shortfall with
    the field comes from the electric force's shape, not from the projection or the
    viscous term."""
    from sphehd.box_theory import imposed_traction_circulation
    from sphehd.physics.electric import ElectricField
    from sphehd.runner import run_case
    build = ehd_drop.build

    def imposed(p, numerics=None):
        sim = build(p, numerics)
        eps_d, cond_d, eps_b, cond_b, _, _ = ehd_drop.materials(p)
        S, R = eps_d / eps_b, cond_d / cond_b
        T = 2 * eps_b * p.E0**2 * (S - R) / (1 + R) ** 2
        m = sim.model
        m.terms = [t for t in m.terms if not isinstance(t, ElectricField)]
        m.terms.append(_ImposedTangentialStress(T, sim.case_data["center"]))
        return sim
    monkeypatch.setattr(ehd_drop, "build", imposed)
    m = run_case("ehd_drop", dict(preset="sd4", E0=0.25, resolution=48, mu_d=10.0,
                                  mu_b=10.0, t_end=100.0, steady_stop=False),
                 write=False, quiet=True)["metrics"]
    assert abs(m["tangential_stress_ratio"] - 1.0) < 0.04
    box = imposed_traction_circulation(1.0, 8.0)
    assert abs(m["circulation_inner_ratio"] / box - 1.0) < 0.02, \
        (m["circulation_inner_ratio"], box)


def test_relaxed_ring_seam_removes_the_t0_electric_force_overdrive():
    """The electric force's tangential moment at t = 0 against the Stokes-box theory
    (box_theory): with the default rings out to R + 4 dx, the void annulus at their seam
    with the lattice carries a spurious force 2-4 dx outside the interface (SD1 at 80:
    1.295 of the theory, measured); with rings only near the interface and relaxed seams
    it is 1.013 (SD1 at 80, measured; 0.997 at 160, SD4 1.048 / 1.027)."""
    from sphehd.runner import run_case
    kw = dict(preset="sd1", resolution=80, E0=0.25, mu_d=10.0, mu_b=10.0, t_end=0.02,
              steady_stop=False)
    rings = run_case("ehd_drop", kw, write=False, quiet=True)["metrics"]
    relaxed = run_case("ehd_drop", {**kw, "layout": "rings_relaxed"}, write=False,
                       quiet=True)["metrics"]
    assert rings["tangential_stress_ratio_box"] > 1.2
    assert abs(relaxed["tangential_stress_ratio_box"] - 1.0) < 0.03
