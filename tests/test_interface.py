import numpy as np

from sphehd.cases import laplace as lp
from sphehd.params import resolve
from sphehd.physics.surface_tension import csf_balanced
from sphehd import operators as ops
from sphehd.timestepping import prepare


def geometry(npd, layout="rings", curvature="corrected"):
    from sphehd.numerics import Numerics
    sim = lp.build(resolve(lp.Params, {"resolution": 2 * npd, "layout": layout}),
                   numerics=Numerics(curvature=curvature))
    m = sim.model
    ctx = prepare(m)
    r = np.linalg.norm(m.particles.x - sim.case_data["center"], axis=1)
    return sim, m, ctx, r


def test_curvature_of_circle_converges():
    """Circle of radius R resolved by 50 / 100 / 200 particles across 2R (rings): the
    mean curvature over the interface band is +1/R (sign test) with an error that falls
    with resolution (measured 5e-4, 8e-5, 4e-5); the local error kappa_i r_i - 1 has RMS
    0.4 %, 1.0 %, 1.8 % (particle-layout noise, growing like R/dx)."""
    errs = []
    for npd in (50, 100, 200):
        sim, m, ctx, r = geometry(npd)
        band = ctx.reliable & (np.abs(r - 0.01) < m.dx)
        k = ctx.kappa[band]
        assert np.all(k > 0)                         # kappa = +1/R with n into the drop
        errs.append(abs(k.mean() * 0.01 - 1))
        local = k * r[band] - 1
        assert np.sqrt(np.mean(local**2)) < 0.027
    assert errs[0] < 1e-3 and errs[1] < errs[0] and errs[2] < errs[1] * 1.5
    assert errs[2] < 1e-4


def test_normals_point_into_drop_and_cutoff():
    sim, m, ctx, r = geometry(50)
    x = m.particles.x - sim.case_data["center"]
    rel = ctx.reliable
    cosang = -np.einsum("ij,ij->i", ctx.nhat[rel], x[rel]) / r[rel]
    assert np.all(cosang > 0.95)
    # far from the interface the colour gradient vanishes and normals are not reliable
    assert not np.any(rel & (np.abs(r - 0.01) > 3 * m.h))


def test_adami_form_biased_at_band_edges():
    """The Adami reproducing divergence, truncated to reliable neighbours, over-estimates
    the curvature at the edges of the band: its delta-weighted mean is 3.5 % high at
    R/dx = 15 where the corrected form is within 0.5 % (why 'corrected' is the default)."""
    for form, lo, hi in (("adami", 1.02, 1.06), ("corrected", 0.995, 1.005)):
        sim, m, ctx, r = geometry(30, curvature=form)
        d = np.sqrt((ctx.gradC**2).sum(1))
        rel = ctx.reliable
        wmean = np.sum(ctx.kappa[rel] * d[rel]) / np.sum(d[rel]) * 0.01
        assert lo < wmean < hi, (form, wmean)


def test_csf_is_balanced_by_pressure_of_same_operator():
    """With a constant pair curvature the CSF acceleration equals the pressure force of
    p = gamma kappa C to round-off (SPEC 2 balanced force)."""
    sim, m, ctx, r = geometry(40)
    nl = ctx.nl
    gamma, kappa = 0.01, 100.0
    kap_all = np.full(nl.n_all, kappa)
    rel_all = np.ones(nl.n_all, dtype=bool)
    a_s = csf_balanced(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.C_all, kap_all, rel_all,
                       ctx.vol_all, ctx.rho_all, np.full(nl.n_all, gamma), nl.n, ctx.Linv)
    gp = ops.weighted_gradient(nl.ptr, nl.col, nl.x_all, nl.Fij, gamma * kappa * ctx.C_all,
                               ctx.vol_all, 1.0 / ctx.rho_all, nl.n, ctx.Linv, True)
    np.testing.assert_allclose(a_s, gp, rtol=1e-12, atol=1e-12 * np.abs(gp).max())
    assert np.abs(gp).max() > 0


def jittered_lattice(dx, jitter, seed):
    """A square lattice of spacing dx over [-2, 2]^2, each particle moved by up to
    ``jitter`` dx along each axis; returns the positions and their polar angles."""
    rng = np.random.default_rng(seed)
    g = np.arange(-2 + dx / 2, 2, dx)
    X, Y = np.meshgrid(g, g)
    x = np.column_stack([X.ravel(), Y.ravel()]) \
        + rng.uniform(-jitter, jitter, (g.size**2, 2)) * dx
    return x, np.arctan2(x[:, 1], x[:, 0])


def test_deformation_interface_reads_the_phase_boundary():
    """diagnostics.deformation_interface: D of an ellipse-like boundary r = a (1 - D cos
    2 phi) cut from a jittered lattice (a = 30 dx) within 0.003, the sign prolate along
    y; the ring-lattice drop at t = 0 reads 0 to 1e-4."""
    from types import SimpleNamespace as NS
    from sphehd import diagnostics as dg
    dx = 1.0 / 30
    x, phi = jittered_lattice(dx, 0.15, seed=1)
    for D in (0.0, 0.02, -0.06):
        phase = (np.hypot(x[:, 0], x[:, 1]) < 1.0 - D * np.cos(2 * phi)).astype(np.int8)
        m = NS(particles=NS(x=x, phase=phase, vol=np.full(len(x), dx * dx)), dx=dx)
        assert abs(dg.deformation_interface(m, axis=1) - D) < 0.003, D
        assert abs(dg.deformation_interface(m, axis=0) + D) < 0.003, D
    sim = lp.build(resolve(lp.Params, {"resolution": 60, "layout": "rings"}))
    assert abs(dg.deformation_interface(sim.model)) < 1e-4


def test_deformation_interface_where_the_first_rows_have_parted():
    """A steady circulation opens the gap between the two phases' first rows at its
    outflow stagnation points (2.3 dx at the poles of SD1 at 80, mu = 10, by t = 150 s).
    With the particles within 0.9 dx of the boundary removed on both sides over 40
    degrees around each pole (a gap of about 2.8 dx there), the boundary points still
    cover the poles and D reads within 0.003 (measured 0.0483 for 0.05); a 1.2 dx pair
    cut leaves no points there (its 4-mode fit extrapolates to the same D here, but in
    the imposed-traction run at a = 6 dx it falls from 0.0042 to 0 within 20 s as the
    poles' points drop out)."""
    from types import SimpleNamespace as NS
    from sphehd import diagnostics as dg
    dx = 1.0 / 20
    x, phi = jittered_lattice(dx, 0.1, seed=2)
    D = 0.05
    rb = 1.0 - D * np.cos(2 * phi)
    r = np.hypot(x[:, 0], x[:, 1])
    pole = np.abs(np.cos(phi)) < np.sin(np.radians(20))
    keep = ~(pole & (np.abs(r - rb) < 0.9 * dx))
    x, r, rb = x[keep], r[keep], rb[keep]
    phase = (r < rb).astype(np.int8)
    m = NS(particles=NS(x=x, phase=phase, vol=np.full(len(x), dx * dx)), dx=dx)
    pts = dg.interface_points(x, phase, dx)
    tp = np.abs(np.cos(np.arctan2(pts[:, 1], pts[:, 0]))) < 0.1
    assert tp.sum() >= 4
    assert len(dg.interface_points(x, phase, dx, pair_max=1.2)[np.abs(np.cos(np.arctan2(
        *dg.interface_points(x, phase, dx, pair_max=1.2).T[::-1]))) < 0.1]) == 0
    assert abs(dg.deformation_interface(m, axis=1) - D) < 0.003


def test_boundary_curvature_of_a_circle():
    """numerics.curvature = "boundary": a parabola through the midpoints of
    the drop-bulk pairs near each row. On the ring-lattice circle (15 / 30 / 50 particles
    per radius) its |grad C|-weighted mean is within 0.2 % of 1/R (measured -0.04 /
    +0.03 / +0.04 %) and its RMS error over the reliable rows at most 1.6 % (1.4 / 0.8 /
    0.6 %), against 19 / 9.4 / 5.8 % for the colour-gradient form."""
    for npd in (15, 30, 50):
        out = {}
        for form in ("corrected", "boundary"):
            sim, m, ctx, r = geometry(npd, curvature=form)
            d = np.sqrt((ctx.gradC**2).sum(1))
            rel = ctx.reliable
            k = ctx.kappa[rel] * 0.01
            out[form] = (np.sum(k * d[rel]) / np.sum(d[rel]), np.sqrt(np.mean((k - 1) ** 2)))
        wmean, rms = out["boundary"]
        assert abs(wmean - 1) < 2e-3 and rms < 0.016, (npd, out)
        assert rms < 0.5 * out["corrected"][1], (npd, out)


def test_boundary_curvature_is_2d_only_with_a_named_error():
    import pytest
    from sphehd.boundaries import Box
    from sphehd.materials import Fluid
    from sphehd.model import Model
    from sphehd.numerics import Numerics
    from sphehd.params import ConfigError
    from sphehd.physics.interface import InterfaceGeometry
    from sphehd.cases._common import lattice_particles
    lo, hi = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
    with pytest.raises(ConfigError, match="curvature = 'boundary' is 2D only"):
        Model(lattice_particles(lo, hi, 0.25), Box(lo, hi), 0.25, [Fluid(rho=1.0, mu=1.0)],
              [], numerics=Numerics(curvature="boundary"), geometry=InterfaceGeometry())


def test_first_row_gaps_read_the_rows_at_the_poles_and_the_equator():
    """diagnostics.first_row_gaps: 1 dx at the poles and the equator of the ring-lattice
    drop at t = 0; moving the drop's particles within 15 degrees of the poles inward by
    0.3 dx and the bulk's within 15 degrees of the equator inward by 0.4 dx reads 1.3
    and 0.6 (to 1e-4), each region on its own."""
    from sphehd import diagnostics as dg
    sim = lp.build(resolve(lp.Params, {"resolution": 60, "layout": "rings"}))
    m = sim.model
    x, ph, dx = m.particles.x.copy(), m.particles.phase, m.dx
    g0 = dg.first_row_gaps(x, ph, dx, axis=1)
    assert abs(g0["pole"] - 1) < 1e-6 and abs(g0["equator"] - 1) < 1e-6, g0
    c = x[ph == 1].mean(axis=0)
    rel = x - c
    r = np.hypot(*rel.T)
    th = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]))
    near_pole = np.abs(np.abs(th) - 90) < 15
    near_eq = (np.abs(th) < 15) | (np.abs(th) > 165)
    move = np.where((ph == 1) & near_pole, -0.3 * dx, 0.0) \
        + np.where((ph == 0) & near_eq & (r < 0.0105), -0.4 * dx, 0.0)
    x2 = c + rel * ((r + move) / r)[:, None]
    g = dg.first_row_gaps(x2, ph, dx, axis=1)
    assert abs(g["pole"] - 1.3) < 1e-4 and abs(g["equator"] - 0.6) < 1e-4, g


def _strain_first_rows(x, ph, dx, R):
    """The first rows of a drop of radius R (phase 1) moved 0.3 dx toward the interface
    within 20 degrees of the equator and 0.3 dx away from it within 20 degrees of the
    poles (gaps 0.4 and 1.6 dx), as a circulation leaves them; returns (x, centroid)."""
    c = x[ph == 1].mean(axis=0)
    rel = x - c
    r = np.hypot(*rel.T)
    th = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]))
    eq = (np.abs(th) < 20) | (np.abs(th) > 160)
    pole = np.abs(np.abs(th) - 90) < 20
    first = np.abs(np.abs(r - R) - 0.5 * dx) < 0.3 * dx
    toward = np.where(ph == 1, 1.0, -1.0)            # +: toward the interface
    move = 0.3 * dx * toward * (first & eq) - 0.3 * dx * toward * (first & pole)
    return c + rel * ((r + move) / r)[:, None], c


def test_relay_band_restores_the_rows_and_keeps_the_boundary():
    """physics.relay: a ring-lattice drop whose first rows have been pushed
    0.3 dx toward the interface near the equator and 0.3 dx away from it near the poles
    (gaps 0.4 and 1.6 dx, as a circulation leaves them) is re-laid: the gaps come back to
    1 dx within 0.1, the particles of each phase stay theirs, the boundary's D stays
    within 1e-3 of 0, and a uniform velocity and a pressure that jumps across the
    interface are carried over exactly (own-phase pressure interpolation)."""
    from types import SimpleNamespace as NS
    from sphehd import diagnostics as dg
    from sphehd.physics.relay import relay_band, relay_particles
    sim = lp.build(resolve(lp.Params, {"resolution": 80, "layout": "rings"}))
    m = sim.model
    x, ph, dx = m.particles.x.copy(), m.particles.phase.copy(), m.dx
    x, c = _strain_first_rows(x, ph, dx, 0.01)
    g = dg.first_row_gaps(x, ph, dx, axis=1)
    assert abs(g["equator"] - 0.4) < 0.01 and abs(g["pole"] - 1.6) < 0.01, g
    x_new, moved, info = relay_band(x, ph, dx, width=3, relax=0)
    g = dg.first_row_gaps(x_new, ph, dx, axis=1)
    assert abs(g["equator"] - 1) < 0.1 and abs(g["pole"] - 1) < 0.1, g
    assert info["inside"] > 0 and info["outside"] > 0 and moved.sum() == info["inside"] + info["outside"]
    mm = NS(particles=NS(x=x_new, phase=ph, vol=np.full(len(x), dx * dx)), dx=dx)
    assert abs(dg.deformation_interface(mm, axis=1)) < 1e-3
    # fields: uniform v, piecewise-constant p
    m.particles.x = x
    m.particles.v = np.tile([1.0, -2.0], (len(x), 1))
    m.particles.p = np.where(ph == 1, 3.0, 1.0)
    relay_particles(m, width=3, relax=0)
    np.testing.assert_allclose(m.particles.x, x_new)
    np.testing.assert_allclose(m.particles.v, np.tile([1.0, -2.0], (len(x), 1)), atol=1e-12)
    np.testing.assert_allclose(m.particles.p, np.where(ph == 1, 3.0, 1.0), atol=1e-12)


def test_relay_relax_evens_the_density_around_the_band():
    """relay_band's Fickian relaxation (``relax`` iterations of
    shifting.fickian_relax on the particles 1 to width + 4 dx from the curve): on the SD1
    drop at 80, its first rows strained as in the test above, the largest deviation of
    the kernel sum dx^2 sum_j W_ij from the lattice's within 1-7 dx of the interface falls
    from 0.20 (the unrelaxed seam of the ring lattice at 4 dx) to below 0.07 (measured
    0.058 with 40 iterations), while the first rows, the gaps and the boundary's D are
    those of the unrelaxed re-lay (to 1e-4, 1e-6)."""
    from types import SimpleNamespace as NS
    from scipy.spatial import cKDTree
    from sphehd import diagnostics as dg
    from sphehd.cases import ehd_drop as ed
    from sphehd.kernels import w
    from sphehd.physics.relay import relay_band
    m = ed.build(resolve(ed.Params, {"preset": "sd1", "resolution": 80})).model
    x, ph, dx, h = m.particles.x.copy(), m.particles.phase.copy(), m.dx, m.h
    x, c = _strain_first_rows(x, ph, dx, 0.5)
    lattice_sum = float(w(dx * np.hypot(*np.mgrid[-4:5, -4:5].reshape(2, -1)), h).sum()
                        * dx * dx)

    def worst(xs):
        tree = cKDTree(xs)
        ksum = np.array([w(np.linalg.norm(xs[j] - xs[i], axis=1), h).sum() * dx * dx
                         for i, j in enumerate(tree.query_ball_point(xs, 2 * h))])
        d = np.abs(np.hypot(*(xs - c).T) - 0.5) / dx
        return float(np.abs(ksum[(d >= 1) & (d < 7)] - lattice_sum).max())

    x0, moved0, _ = relay_band(x, ph, dx, width=3, relax=0, h_over_dx=h / dx)
    x1, moved1, info = relay_band(x, ph, dx, width=3, h_over_dx=h / dx)
    assert worst(x0) > 0.15 and worst(x1) < 0.07, (worst(x0), worst(x1))
    assert info["relaxed"] > 0 and moved1.sum() > moved0.sum()
    near = np.abs(np.hypot(*(x0 - c).T) - 0.5) < dx
    np.testing.assert_allclose(x1[near], x0[near], atol=1e-12)
    g0, g1 = (dg.first_row_gaps(xx, ph, dx, axis=1) for xx in (x0, x1))
    # (the gaps and D are read about the drop's centroid, which the relaxation moves)
    assert abs(g0["pole"] - g1["pole"]) < 1e-4 and abs(g0["equator"] - g1["equator"]) < 1e-4
    D0, D1 = (dg.deformation_interface(NS(particles=NS(x=xx, phase=ph, vol=np.full(len(x), dx * dx)),
                                          dx=dx), axis=1) for xx in (x0, x1))
    assert abs(D0 - D1) < 1e-6, (D0, D1)
