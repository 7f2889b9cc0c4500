import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphehd.boundaries import Box, make_ghosts
from sphehd.kernels import WENDLAND_C2
from sphehd.neighbors import build_neighbors
from sphehd.state import lattice


def pairs_from_list(nl, src_all=None):
    out = set()
    for i in range(nl.n):
        for k in range(nl.ptr[i], nl.ptr[i + 1]):
            j = int(nl.col[k]) if src_all is None else int(src_all[nl.col[k]])
            out.add((min(i, j), max(i, j)))
    return out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("layout", ["random", "lattice"])
def test_pairs_match_ckdtree(dim, layout):
    rng = np.random.default_rng(3)
    if layout == "random":
        x = rng.random((1500 if dim == 2 else 2500, dim))
    else:
        x = lattice([0] * dim, [1] * dim, 1 / 20 if dim == 2 else 1 / 10)
    h = 0.04 if dim == 2 else 0.07
    nl = build_neighbors(x, x.shape[0], h, WENDLAND_C2)
    ref = cKDTree(x).query_pairs(2 * h, output_type="set")
    # cKDTree uses r <= rc, we use r < rc; lattice pairs exactly at rc are measure-zero here
    # except on lattices, so compare with the strict set
    d = {p for p in ref if np.linalg.norm(x[p[0]] - x[p[1]]) < 2 * h}
    assert pairs_from_list(nl) == d
    # cached data are consistent
    k = np.arange(nl.nnz)
    rows = np.repeat(np.arange(nl.n), np.diff(nl.ptr))
    np.testing.assert_allclose(nl.dx, x[rows] - x[nl.col[k]])
    np.testing.assert_allclose(nl.r, np.linalg.norm(nl.dx, axis=1))


@pytest.mark.parametrize("layout", ["random", "lattice"])
def test_periodic_pairs_match_ckdtree_boxsize(layout):
    rng = np.random.default_rng(5)
    L = 1.0
    x = rng.random((1200, 2)) * L if layout == "random" else lattice([0, 0], [L, L], L / 25)
    h = 0.035
    box = Box((0.0, 0.0), (L, L), {s: "periodic" for s in ("x-", "x+", "y-", "y+")})
    g = make_ghosts(x, box, 2 * h)
    nl = build_neighbors(np.concatenate([x, g.x]), x.shape[0], h, WENDLAND_C2)
    ref = cKDTree(x, boxsize=L).query_pairs(2 * h, output_type="set")

    def pdist(a, b):
        d = np.abs(x[a] - x[b])
        d = np.minimum(d, L - d)
        return np.linalg.norm(d)
    ref = {p for p in ref if pdist(*p) < 2 * h}
    assert pairs_from_list(nl, g.src_all) == ref


def test_coincident_points_and_rows_subset():
    """Extra points (not rows) that coincide with row points, and rows that are a subset of
    the points (as with ghosts): every (row, point) pair within range except the row's
    own point, zero distances included; W evaluated lazily equals the kernel of r."""
    from sphehd.kernels import kernel_w
    rng = np.random.default_rng(11)
    x = rng.random((800, 2))
    extra = np.concatenate([x[:50], rng.random((200, 2))])    # 50 exact duplicates
    x_all = np.concatenate([x, extra])
    h = 0.03
    nl = build_neighbors(x_all, x.shape[0], h, WENDLAND_C2)
    tree = cKDTree(x_all)
    for i in range(x.shape[0]):
        want = sorted(j for j in tree.query_ball_point(x[i], 2 * h)
                      if j != i and np.linalg.norm(x[i] - x_all[j]) < 2 * h)
        got = sorted(int(c) for c in nl.col[nl.ptr[i]:nl.ptr[i + 1]])
        assert got == want, i
    assert np.any(nl.r == 0.0)
    np.testing.assert_allclose(nl.w, [kernel_w(WENDLAND_C2, r, h, 2) for r in nl.r])


def test_ghost_walk_replay_gives_the_maps_of_a_fresh_walk():
    """Ghosts.walk records its masks; a second map of the same step replays them and
    must equal the map computed on fresh ghosts (corners: two reflections)."""
    from sphehd.boundaries import Box, ScalarBC, VelocityBC, make_ghosts
    rng = np.random.default_rng(5)
    x = rng.random((400, 2))
    box = Box(lo=(0.0, 0.0), hi=(1.0, 1.0))
    vbcs = {"y+": VelocityBC(wall_velocity=(1.0, 0.0))}
    sbcs = {"x-": ScalarBC(kind="dirichlet", value=1.0)}
    g1 = make_ghosts(x, box, 0.1)
    first = [g1.vector_map(x, vbcs), g1.scalar_map(x, sbcs), g1.gradient_map(x, sbcs)]
    again = [g1.vector_map(x, vbcs), g1.scalar_map(x, sbcs), g1.gradient_map(x, sbcs)]
    g2 = make_ghosts(x, box, 0.1)
    fresh = [g2.gradient_map(x, sbcs), g2.scalar_map(x, sbcs), g2.vector_map(x, vbcs)][::-1]
    assert g1._walks and g1.ng > 0
    for a, b, c in zip(first, again, fresh):
        for u, v, w in zip(a, b, c):
            np.testing.assert_array_equal(u, v)
            np.testing.assert_array_equal(u, w)


@pytest.mark.parametrize("dim", [2, 3])
def test_fill_pair_factor_density_and_shift_sums(dim):
    """What the fill pass computes besides the columns, in 2D and 3D: F_ij = (dW/dr)/r,
    the density sum w0 + sum_j W_ij and the Xu sum sum_j x_ij / r_ij^3."""
    from sphehd.kernels import dwdr, w
    rng = np.random.default_rng(11)
    x = rng.random((1200 if dim == 2 else 2000, dim))
    h = 0.04 if dim == 2 else 0.07
    w0 = float(w(0.0, h, dim))
    nl = build_neighbors(x, x.shape[0], h, WENDLAND_C2, w0=w0, shift_sums=True)
    rows = np.repeat(np.arange(nl.n), np.diff(nl.ptr))
    d = x[rows] - x[nl.col.astype(np.int64)]
    r = np.linalg.norm(d, axis=1)
    np.testing.assert_allclose(nl.Fij, dwdr(r, h, dim) / r, rtol=1e-10)
    np.testing.assert_allclose(nl.sumw, w0 + np.bincount(rows, w(r, h, dim), minlength=nl.n),
                               rtol=1e-12)
    xu = np.stack([np.bincount(rows, d[:, a] / r**3, minlength=nl.n) for a in range(dim)], 1)
    np.testing.assert_allclose(nl.xu, xu, rtol=1e-9, atol=1e-9 * np.abs(xu).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_neighbors_of_points_match_ckdtree(dim):
    """The search for points that are not among the binned ones, some of them outside the
    cloud: every point of x closer than rc, and nothing else."""
    from sphehd.neighbors import neighbors_of_points
    rng = np.random.default_rng(4)
    x = rng.random((2000, dim))
    pts = np.concatenate([rng.uniform(-0.2, 1.2, (400, dim)), x[:100]])
    rc = 0.08 if dim == 2 else 0.15
    ptr, col = neighbors_of_points(pts, x, rc)
    assert ptr.shape == (len(pts) + 1,) and col.shape == (ptr[-1],)
    tree = cKDTree(x)
    for q in range(len(pts)):
        want = sorted(j for j in tree.query_ball_point(pts[q], rc)
                      if np.linalg.norm(pts[q] - x[j]) < rc)
        assert sorted(col[ptr[q]:ptr[q + 1]].tolist()) == want, q
    assert all(q - 400 in col[ptr[q]:ptr[q + 1]] for q in range(400, 500))   # finds itself


def test_one_dimensional_positions_are_a_named_error():
    x = np.linspace(0, 1, 50)[:, None]
    with pytest.raises(ValueError, match="2D or 3D"):
        build_neighbors(x, 50, 0.03, WENDLAND_C2)
