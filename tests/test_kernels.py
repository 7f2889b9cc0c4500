import numpy as np
import pytest
from scipy import integrate

from sphehd.kernels import dwdr, w


@pytest.mark.parametrize("kernel", ["wendland", "cubic"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_normalisation_and_second_moment(kernel, dim):
    h = 0.7
    area = {1: lambda r: 2.0, 2: lambda r: 2 * np.pi * r, 3: lambda r: 4 * np.pi * r * r}[dim]
    f = lambda r: float(w(r, h, dim, kernel)) * area(r)
    norm = integrate.quad(f, 0, 2 * h, points=[h])[0]
    assert norm == pytest.approx(1.0, abs=1e-10)
    # second moment: int r^2 W dV is finite, positive and scales as h^2
    m2 = integrate.quad(lambda r: r * r * f(r), 0, 2 * h, points=[h])[0]
    m2b = integrate.quad(lambda r: r * r * float(w(r, 2 * h, dim, kernel)) * area(r), 0, 4 * h,
                         points=[2 * h])[0]
    assert m2 > 0 and m2b / m2 == pytest.approx(4.0, rel=1e-8)
    # first-derivative identity int r dW/dr dV = -dim (used by the Laplacian operator)
    g = integrate.quad(lambda r: r * float(dwdr(r, h, dim, kernel)) * area(r), 0, 2 * h,
                       points=[h])[0]
    assert g == pytest.approx(-dim, rel=1e-9)


@pytest.mark.parametrize("kernel", ["wendland", "cubic"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_derivative_matches_finite_differences(kernel, dim):
    h = 0.3
    r = np.linspace(0.01, 2 * h - 0.01, 37)
    e = 1e-6
    fd = (w(r + e, h, dim, kernel) - w(r - e, h, dim, kernel)) / (2 * e)
    np.testing.assert_allclose(dwdr(r, h, dim, kernel), fd, rtol=1e-6, atol=1e-6 * abs(fd).max())


def test_wendland_value_matches_spec_formula():
    h, q = 0.5, np.array([0.0, 0.3, 1.0, 1.7, 2.0, 2.5])
    ref = 7 / (4 * np.pi) / h**2 * np.where(q <= 2, (1 - q / 2) ** 4 * (1 + 2 * q), 0.0)
    np.testing.assert_allclose(w(q * h, h, 2), ref, rtol=1e-13, atol=1e-15)
    dref = 7 / (4 * np.pi) / h**3 * np.where(q <= 2, -5 * q * (1 - q / 2) ** 3, 0.0)
    np.testing.assert_allclose(dwdr(q * h, h, 2), dref, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("kernel", ["wendland", "cubic"])
def test_pair_factor_is_dwdr_over_r(kernel):
    """kernel_F (what the neighbour list stores) equals (dW/dr)/r, finite at r = 0."""
    from sphehd.kernels import KERNEL_CODES, kernel_F
    h = 0.7
    kind = KERNEL_CODES[kernel]
    r = np.linspace(1e-3, 2.2 * h, 301)
    F = np.array([kernel_F(kind, x, h, 2) for x in r])
    np.testing.assert_allclose(F, dwdr(r, h, 2, kernel) / r, rtol=1e-12, atol=1e-14)
    assert np.isfinite(kernel_F(kind, 0.0, h, 2))
