"""Initial particle layouts of the drop cases (cases/_common.py)."""
import numpy as np
from scipy.spatial import cKDTree

from sphehd.cases._common import drop_particles
from sphehd.kernels import w


def _kernel_sum_density(x, dx, h_over_dx=1.5):
    """dx^2 sum_j W_ij: 1 on a uniform lattice of spacing dx."""
    h = h_over_dx * dx
    tree = cKDTree(x)
    out = np.empty(len(x))
    for i, js in enumerate(tree.query_ball_point(x, 2 * h)):
        r = np.linalg.norm(x[js] - x[i], axis=1)
        out[i] = dx * dx * np.sum(w(r, h, 2))
    return out


def test_relaxed_seam_closes_the_density_hole_of_the_plain_ring_lattice():
    # Measured (R = 10 dx, box 1 x 2 of Hysing at 40): the plain seam between the rings
    # and the lattice leaves the kernel-sum density 11 % low on average at 13-15 dx and
    # down to -20 %; the relaxed seam keeps it within -1.6 / +1.9 % of the bulk value.
    dx = 1.0 / 40
    c = np.array([0.5, 0.5])
    for relaxed, lo, hi in ((False, 0.75, 1.02), (True, 0.975, 1.025)):
        parts = drop_particles((0.0, 0.0), (1.0, 2.0), dx, c, 0.25, relaxed=relaxed)
        x = parts.x
        rad = np.linalg.norm(x - c, axis=1) / dx
        rho = _kernel_sum_density(x, dx)
        bulk = np.median(rho[(rad > 20) & (rad < 24)])
        band = rho[(rad > 2) & (rad < 18)] / bulk
        if relaxed:
            assert lo < band.min() and band.max() < hi, (band.min(), band.max())
        else:
            assert band.min() < 0.85 < hi     # the hole the relaxed seam removes
        # the particles tile the area: about one per dx^2 within 18 dx of the centre
        n_in = np.sum(rad < 18)
        assert abs(n_in / (np.pi * 18 ** 2) - 1) < 0.03
