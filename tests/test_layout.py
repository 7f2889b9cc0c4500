"""Shapes and the interface-resolving layout for any level set (sphehd.layout)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphehd.layout import Circle, Ellipse, LevelSet, Rectangle, interface_rows

DX = 1.0 / 40


def kernel_sum(x, h_over_dx=1.5):
    """C_i = dx^2 sum_j W_ij (Wendland C2, 2D): 1 on a uniform arrangement."""
    h = h_over_dx * DX
    tree = cKDTree(x)
    pairs = tree.query_pairs(2 * h, output_type="ndarray")
    q = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) / h
    a = 7.0 / (4.0 * np.pi * h * h)
    w = a * (1 - q / 2) ** 4 * (2 * q + 1)
    c = np.full(len(x), a)
    np.add.at(c, pairs[:, 0], w)
    np.add.at(c, pairs[:, 1], w)
    return c * DX * DX


def band(x, shape, width=6.0):
    away = np.all((x > 3 * DX) & (x < 1 - 3 * DX), axis=1)
    return away & (np.abs(shape.phi(x)) < width * DX)


@pytest.mark.parametrize("shape, area", [
    (Circle((0.5, 0.5), 10 * DX), np.pi * (10 * DX) ** 2),
    (Ellipse((0.5, 0.5), 12 * DX, 7 * DX, 0.3), np.pi * 12 * 7 * DX * DX),
    (Circle((0.5 - 8 * DX, 0.5), 6 * DX) | Circle((0.5 + 8 * DX, 0.5), 6 * DX),
     2 * np.pi * (6 * DX) ** 2),
])
def test_rows_resolve_the_interface_with_an_even_number_density(shape, area):
    x, inside = interface_rows((0, 0), (1, 1), DX, shape)
    c = kernel_sum(x)[band(x, shape)]
    # the ring lattice with its relaxed seam gives -1.1 / +2.5 % on the circle
    assert 0.96 < c.min() and c.max() < 1.04
    assert abs(c.mean() - 1.0) < 0.01
    d, _ = cKDTree(x).query(x, k=2)
    assert d[:, 1].min() > 0.6 * DX
    assert inside.sum() * DX * DX == pytest.approx(area, rel=0.015)


def test_the_first_rows_lie_half_a_spacing_from_the_interface():
    c = Circle((0.5, 0.5), 10 * DX)
    x, _ = interface_rows((0, 0), (1, 1), DX, c, relax=False)
    d = c.phi(x) / DX
    near = np.abs(d) < 1.0
    np.testing.assert_allclose(np.abs(d[near]), 0.5, atol=0.02)
    # a whole number of points on each row: the first rows hold 2 pi (R -/+ dx/2) / dx
    assert np.sum(near & (d < 0)) == round(2 * np.pi * 9.5)
    assert np.sum(near & (d > 0)) == round(2 * np.pi * 10.5)


def test_shapes_combine_by_their_level_sets():
    a = Circle((0.0, 0.0), 1.0)
    b = Rectangle((0.0, -2.0), (2.0, 2.0))
    pts = np.array([[-0.5, 0.0], [0.5, 0.0], [1.5, 0.0], [0.0, 1.5]])
    assert list((a | b).contains(pts)) == [True, True, True, False]
    assert list((a & b).contains(pts)) == [False, True, False, False]
    assert list((a - b).contains(pts)) == [True, False, False, False]
    ls = LevelSet(lambda x: x[:, 1] - 0.25)
    assert list(ls.contains(pts)) == [True, True, True, False]
    np.testing.assert_allclose(Rectangle((0, 0), (1, 1)).phi(np.array([[0.5, 0.5],
                                                                        [2.0, 0.5]])),
                               [-0.5, 1.0])


def test_relaxed_ring_seam_near_a_wall_stays_inside_the_box():
    """laplace with rings_relaxed at resolution 24 (the seam 2 dx from the walls): the
    seam's relaxation leaves the particles within 3 dx of a wall in place, so none is
    pushed through it (found by the fuzzing: 24 particles outside the box, and a PPE
    that CG could not solve)."""
    from sphehd.cases import get_case
    from sphehd.params import resolve
    mod = get_case("laplace")
    sim = mod.build(resolve(mod.Params, {"layout": "rings_relaxed", "resolution": 24}))
    x, dx = sim.model.particles.x, sim.model.dx
    L = 24 * dx
    assert np.minimum(x, L - x).min() >= 0.5 * dx - 1e-12
