"""The small-deformation theory of a drop in SPEC V3's box (sphehd.box_theory)."""
import numpy as np
import pytest

from sphehd import analytical as an
from sphehd import box_theory as bt


@pytest.mark.parametrize("S,R,M", [(0.5, 2.0, 1.0), (0.5, 0.05, 1.0), (5.0, 0.5, 1.0),
                                   (0.5, 3.0, 0.3), (0.5, 0.05, 10.0)])
def test_unbounded_limit_is_feng_and_spec_v4(S, R, M):
    out = bt.drop_in_box_linear(S, R, M, np.inf)
    assert out["D_moments"] == pytest.approx(an.D_2D(S, R, 1.0), rel=1e-10)
    assert out["D_extents"] == pytest.approx(an.D_2D(S, R, 1.0), rel=1e-10)
    assert out["u_theta_45"] == pytest.approx(-an.circulation_U(1, 1, 1, 1, S, R, M),
                                              rel=1e-10)


@pytest.mark.parametrize("R", [0.05, 2.0])
def test_box_field_at_the_centre_matches_the_first_image_correction(R):
    # the first-image formula is good to about 0.1 % at L/a = 16, better beyond
    for L, tol in ((16.0, 3e-4), (64.0, 1e-5)):   # measured 1.2e-4, 5e-7 (R = 0.05)
        ns, A, beta, h = bt._potential(R, L / 2, 24, 200)
        E_centre = -A[0] * (1 + beta) / h
        assert E_centre == pytest.approx(an.inclusion_interior_field_box(1.0, R, 1.0, L),
                                         rel=tol)


@pytest.mark.parametrize("n", [2, 4, 6])
def test_stokes_pressure_of_the_stream_function_terms(n):
    """grad p = lap v (mu = 1) by finite differences of psi = r^k sin n theta."""
    def psi(x, y):
        return np.hypot(x, y) ** k * np.sin(n * np.arctan2(y, x))

    e = 1e-3
    x0, y0 = 1.3, 0.7
    for k in (n + 2, 2 - n):
        P = bt._radial(n, k, 1.0)[3]

        def p(x, y):
            return P * np.hypot(x, y) ** (k - 2) * np.cos(n * np.arctan2(y, x))

        def lap_psi(x, y):
            return (psi(x + e, y) + psi(x - e, y) + psi(x, y + e) + psi(x, y - e)
                    - 4 * psi(x, y)) / e**2

        # v = (psi_y, -psi_x), so lap v = (d/dy lap psi, -d/dx lap psi)
        lap_vx = (lap_psi(x0, y0 + e) - lap_psi(x0, y0 - e)) / (2 * e)
        lap_vy = -(lap_psi(x0 + e, y0) - lap_psi(x0 - e, y0)) / (2 * e)
        px = (p(x0 + e, y0) - p(x0 - e, y0)) / (2 * e)
        py = (p(x0, y0 + e) - p(x0, y0 - e)) / (2 * e)
        scale = np.hypot(px, py)
        assert abs(px - lap_vx) < 1e-3 * scale and abs(py - lap_vy) < 1e-3 * scale, (n, k)


@pytest.mark.parametrize("beta,M", [(4.0, 1.0), (3.0, 0.2), (6.0, 5.0)])
def test_circular_wall_reproduces_the_concentric_confinement(beta, M):
    """The collocation with a no-slip circle of radius beta a gives the independent 6 x 6
    solution of analytical.circulation_confinement."""
    th = np.linspace(0, np.pi / 2, 100)
    wall = beta * np.stack([np.cos(th), np.sin(th)], 1)
    ns = np.array([2, 4])
    _, u_box, _, res = bt._stokes(ns, np.array([1.0, 0.0]), np.zeros(2), M, beta, wall)
    _, u_free, _, _ = bt._stokes(ns, np.array([1.0, 0.0]), np.zeros(2), M, np.inf, None)
    assert res < 1e-10
    assert u_box / u_free == pytest.approx(an.circulation_confinement(beta, M), rel=1e-9)


def test_square_box_converges_and_stays_between_the_bracketing_circles():
    coarse = bt.drop_in_box_linear(0.5, 0.05, 1.0, 8.0, n_modes=12, m_wall=100)
    fine = bt.drop_in_box_linear(0.5, 0.05, 1.0, 8.0, n_modes=32, m_wall=300)
    assert fine["wall_residual"] < 1e-5
    for key in ("D_moments", "D_extents", "u_theta_45"):
        assert coarse[key] == pytest.approx(fine[key], rel=1e-5)
    # SD4: the surface velocity lies between no-slip circles of radius L/2 and L/sqrt(2),
    # each times the square of the electrodes' first-image field factor
    image = an.inclusion_interior_field_box(1.0, 0.05, 1.0, 8.0) \
        / an.inclusion_interior_field(1.0, 0.05)
    u_free = -an.circulation_U(1, 1, 1, 1, 0.5, 0.05, 1.0)
    lo, hi = sorted(u_free * image**2 * an.circulation_confinement(b, 1.0)
                    for b in (4.0, 4.0 * np.sqrt(2)))
    assert lo < fine["u_theta_45"] < hi
    # and the box lowers SD4's deformation: 0.764 of D_2D at L/a = 8, 0.94 at 16
    assert fine["D_moments"] / an.D_2D(0.5, 0.05, 1.0) == pytest.approx(0.764, abs=0.002)


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="L_over_a"):
        bt.drop_in_box_linear(0.5, 2.0, 1.0, 1.5)
    with pytest.raises(ValueError, match="R = "):
        bt.drop_in_box_linear(0.5, -1.0)


def test_ehd_drop_reports_the_box_limit():
    from sphehd.cases import ehd_drop
    ref = ehd_drop.reference(ehd_drop.Params(preset="sd4", E0=0.25))
    assert ref["D_2D_box"] / ref["D_2D"] == pytest.approx(0.764, abs=0.002)
    lo, hi = sorted(ref["u_theta_45_box_range"])
    assert lo < ref["u_theta_45_box"] < hi
    # SD1's box effect is 1 %: the walls and electrodes at 4 a matter for R << 1
    ref = ehd_drop.reference(ehd_drop.Params(preset="sd1", E0=0.25))
    assert ref["D_2D_box"] / ref["D_2D"] == pytest.approx(0.990, abs=0.002)


def test_imposed_traction_circulation_in_the_box():
    # the flow alone: no field images, so only the walls lower it
    assert bt.imposed_traction_circulation(1.0, 8.0) == pytest.approx(0.9506, abs=2e-4)
    assert bt.imposed_traction_circulation(1.0, 400.0) == pytest.approx(1.0, abs=1e-4)
    # between the concentric circles of radius L/2 and L/sqrt(2)
    assert an.circulation_confinement(4.0) < bt.imposed_traction_circulation(1.0, 8.0) \
        < an.circulation_confinement(4.0 * np.sqrt(2))
