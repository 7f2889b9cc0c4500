import numpy as np
import pytest
from scipy.special import ellipeinc, ellipkinc

from sphehd.isosurface import iso_surface_area


def _nodes(shape, h):
    h = np.broadcast_to(np.asarray(h, dtype=float), (3,))
    return np.meshgrid(*(np.arange(n) * hk for n, hk in zip(shape, h)), indexing="ij")


def _sphere_rel_error(R, centre_offset=(0.31, 0.17, 0.43)):
    """Relative area error of the sphere |x - c| = R (unit spacing, R in spacings)."""
    n = int(2 * R) + 6
    X, Y, Z = _nodes((n, n, n), 1.0)
    c = R + 3 + np.asarray(centre_offset)
    F = np.sqrt((X - c[0]) ** 2 + (Y - c[1]) ** 2 + (Z - c[2]) ** 2)
    return iso_surface_area(F, 1.0, level=R) / (4 * np.pi * R**2) - 1


def test_sphere_area_within_one_percent_and_converges():
    e10 = _sphere_rel_error(10.0)
    e20 = _sphere_rel_error(20.0)
    assert abs(e10) < 0.01
    assert abs(e20) < abs(e10)
    # second order: halving h / R divides the error by about 4
    assert abs(e20) < abs(e10) / 3


@pytest.mark.parametrize("level", [1.234, 7 * 0.3])   # between node layers, on a layer
def test_plane_area_is_the_grid_cross_section(level):
    shape, h = (11, 13, 20), (0.5, 0.7, 0.3)
    _, _, Z = _nodes(shape, h)
    area = iso_surface_area(Z, h, level=level)
    np.testing.assert_allclose(area, (10 * 0.5) * (12 * 0.7), rtol=1e-12)


def test_values_equal_to_the_level_count_as_above():
    """F = z with the level on the top node layer: those nodes are above and the layer
    below is below, so the surface is the top face; on the bottom layer every node is
    above and there is no surface."""
    shape, h = (6, 7, 5), 0.5
    _, _, Z = _nodes(shape, h)
    np.testing.assert_allclose(iso_surface_area(Z, h, level=4 * h), 2.5 * 3.0, rtol=1e-12)
    assert iso_surface_area(Z, h, level=0.0) == 0.0


def test_tilted_plane_is_exact():
    """F linear: the interpolant is exact, so is the area of the plane in the box."""
    shape, h = (15, 12, 30), (0.4, 0.5, 0.25)
    X, Y, Z = _nodes(shape, h)
    alpha, beta = 0.2, -0.15
    F = Z - alpha * X - beta * Y
    area = iso_surface_area(F, h, level=3.5)   # the plane stays inside 0 < z < 7.25
    Lx, Ly = 14 * 0.4, 11 * 0.5
    np.testing.assert_allclose(area, Lx * Ly * np.sqrt(1 + alpha**2 + beta**2),
                               rtol=1e-12)


def _ellipsoid_area_quadrature(a, b, c, n_theta=200, n_phi=400):
    """Area of the ellipsoid with semi-axes a, b, c as the integral of
    |r_theta x r_phi| over r = (a sin t cos p, b sin t sin p, c cos t): Gauss-Legendre
    in theta, the trapezoidal rule (periodic) in phi."""
    u, w = np.polynomial.legendre.leggauss(n_theta)
    t = 0.5 * np.pi * (u + 1)
    p = 2 * np.pi * np.arange(n_phi) / n_phi
    T, P = np.meshgrid(t, p, indexing="ij")
    st, ct, sp, cp = np.sin(T), np.cos(T), np.sin(P), np.cos(P)
    g = st * np.sqrt((b * c * st * cp) ** 2 + (a * c * st * sp) ** 2 + (a * b * ct) ** 2)
    return (0.5 * np.pi * w) @ g.sum(axis=1) * (2 * np.pi / n_phi)


def _ellipsoid_area_legendre(a, b, c):
    """Closed form with incomplete elliptic integrals (a >= b >= c)."""
    phi = np.arccos(c / a)
    m = a**2 * (b**2 - c**2) / (b**2 * (a**2 - c**2))
    return 2 * np.pi * c**2 + 2 * np.pi * a * b / np.sin(phi) * (
        ellipeinc(phi, m) * np.sin(phi) ** 2 + ellipkinc(phi, m) * np.cos(phi) ** 2)


def test_ellipsoid_reference_quadrature_matches_closed_form():
    for axes in [(1.0, 0.7, 0.5), (3.0, 1.0, 0.2), (1.0, 1.0, 1.0 - 1e-9)]:
        np.testing.assert_allclose(_ellipsoid_area_quadrature(*axes),
                                   _ellipsoid_area_legendre(*axes), rtol=1e-10)


def test_ellipsoid_area_within_one_percent():
    a, b, c = 1.0, 0.7, 0.5
    h = 0.05
    centre = np.array([1.2, 0.9, 0.7]) + np.array([0.31, 0.17, 0.43]) * h
    shape = tuple(int(round(2 * ck / h)) + 1 for ck in centre)
    X, Y, Z = _nodes(shape, h)
    F = np.sqrt(((X - centre[0]) / a) ** 2 + ((Y - centre[1]) / b) ** 2
                + ((Z - centre[2]) / c) ** 2)
    ref = _ellipsoid_area_quadrature(a, b, c)
    area = iso_surface_area(F, h, level=1.0)
    assert abs(area / ref - 1) < 0.01


@pytest.mark.parametrize("value", [0.0, 0.5, 1.0])   # below, equal to, above the level
def test_no_crossing_gives_zero(value):
    F = np.full((7, 8, 9), value)
    F[3, 4, 5] += 0.2 * (value - 0.5)    # not constant, still on one side
    assert iso_surface_area(F, 0.1, level=0.5) == 0.0


def test_axis_permutation_invariance():
    """The Kuhn decomposition maps onto itself under a permutation of the axes."""
    rng = np.random.default_rng(5)
    F = rng.random((9, 10, 11))
    h = (0.3, 0.5, 0.7)
    area = iso_surface_area(F, h)
    assert area > 0
    for perm in [(1, 0, 2), (2, 0, 1), (2, 1, 0)]:
        np.testing.assert_allclose(
            iso_surface_area(F.transpose(perm), tuple(h[k] for k in perm)), area,
            rtol=1e-12)


def test_rejects_non_3d_and_degenerate_grids():
    with pytest.raises(ValueError):
        iso_surface_area(np.zeros((4, 4)), 1.0)
    assert iso_surface_area(np.linspace(0, 1, 10).reshape(10, 1, 1), 1.0) == 0.0
