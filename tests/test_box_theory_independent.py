"""sphehd.box_theory against an independent finite-element solution of the same problem.

box_theory solves the linear (first order in Ca_E) problem of a circular leaky-dielectric
drop (radius a = 1) at the centre of the square box of side L (electrodes phi = -+L/2 on
x = +-L/2, insulating walls y = +-L/2, no-slip on all four walls) with a Trefftz
collocation: cylindrical harmonics and biharmonic stream functions whose wall conditions
are fitted by least squares. This file solves the same problem again with no series at
all: an isoparametric P2 finite-element method on a body-fitted mesh of the square, written
here with numpy/scipy (sparse LU), and compares what box_theory uses and returns.

Method (the FEM). Quarter domain 0 <= theta <= pi/2 (phi is odd in x and even in y, the
flow's velocity has the reflection symmetries of a sin 2n theta stream function). Mesh:
radial lines at theta = k pi/(2 nq); inside the drop 3 nq/4 uniform rings (a fan of
triangles at the centre), outside nq log-polar rings r = R_sq(theta)^s from the circle
r = 1 to the square R_sq = (L/2)/max(cos, sin); each quad cut in two triangles; 6-node
triangles with all mid-edge nodes on the mapping (so the interface is a chain of quadratic
arcs through points of the circle, the walls are exact, the corner (L/2, L/2) is a node).
nq = 8, 16, 32 (P2 node spacing on the drop pi a/(4 nq); 16/32/64 for the potential).
 1. Potential: div(cond grad phi) = 0, cond = R inside and 1 outside (the interface lies on
    element edges, so the flux condition is sharp), phi = -L/2 on the electrode, phi = 0 on
    x = 0, natural zero flux on y = 0 and on the insulating wall. E = -grad phi is taken on
    each side of the interface from that side's elements, at 6 Gauss points per interface
    edge; the Maxwell-stress jump f_n = (E_rb^2 - E_tb^2)/2 - S (E_rd^2 - E_td^2)/2,
    f_t = E_tb E_rb - S E_td E_rd (each side's own E_t) gives the traction, and its
    cos 2 theta / sin 2 theta moments are box_theory's ``f_n2`` / ``f_t2``. The field at
    the centre is the mean over the centre's elements of -d phi/dx there.
 2. Stokes: Taylor-Hood (P2 velocity, P1 pressure discontinuous across the interface,
    each phase's mean pressure fixed by a Lagrange multiplier), weak form
    int 2 mu e(v):e(w) - p div w = int_interface f_t e_theta . w ds with mu = M inside,
    1 outside; v = 0 on the walls, symmetry on the axes, and at every interface node
    v . e_r = 0 (the interface at rest: the steady shape at first order). The electric
    f_t at the Gauss points of step 1 drives it (so the pipeline uses nothing of
    box_theory), or f_t = sin 2 theta for ``imposed_traction_circulation``.
    u_theta_2: the sin 2 theta moment of v_theta over the interface arcs; u_theta_45: the
    tangential velocity at the node theta = 45 deg. The normal stress: the discrete
    reaction force of the constraints v . e_r = 0 (the momentum residual's normal part at
    the interface nodes) is the force the interface must exert, lambda = -[sigma_rr], and
    its cos 2 theta moment sum_k r_k cos 2 theta_k is that of lambda. The shape mode then
    follows from the linearised Young-Laplace balance (the problem's definition, the same
    as box_theory's step 4): D = delta_2 = ([sigma_rr]_2 + f_n2) / 3.

Measured (relative error of the FEM value against box_theory's at nq = 8 / 16 / 32, for
the potential at 16 / 32 / 64; ``pytest -s`` prints the table; observed order p about 2-3,
4 for the imposed-traction circulation; box_theory's value in brackets):
  f_n2   SD4 (S, R) = (0.5, 0.05): -2.8e-3 / -3.8e-4 / -5.9e-5  [0.0055430]
         SD1 (0.5, 2):            +8.1e-4 / +1.9e-4 / +4.7e-5  [0.459884]
  f_t2   SD4: -1.9e-4 / -4.8e-5 / -1.2e-5 [0.748378];  SD1: -7.1e-5 / -1.9e-5 / -4.8e-6
         [-0.344515]
  E_x(0) SD4: -2.3e-6 / -1.5e-7 / -9e-9 [1.82377];  SD1: +8.9e-7 / +5.7e-8 / +3.6e-9
         [0.677757]
  imposed_traction_circulation, L/a = 8: M = 1: -9.6e-4 / -6.8e-5 / -4.6e-6 [0.950485];
         M = 0.3: -1.2e-3 / -8.8e-5 / -5.9e-6 [0.925802];
         M = 10: -5.3e-4 / -3.6e-5 / -2.4e-6 [0.990617]
  D      SD4 (M = 1, L/a = 8): -1.35e-3 / -2.3e-4 / -4.8e-5 [-0.103369 = 0.764 D_2D]
         SD1 (M = 1, L/a = 8): +2.4e-3 / +5.8e-4 / +1.4e-4 [0.201731 = 0.990 D_2D]
         (0.5, 3, M = 0.3, 8): +3.6e-3 / +8.6e-4 / +2.1e-4 [0.239364]
         SD1 at L/a = 4:       +3.9e-3 / +8.9e-4 / +2.1e-4 [0.189609]
  u_theta_2   SD4: -1.6e-3 / -2.6e-4 / -5.2e-5 [0.0889153]; SD1: -1.2e-3 / -1.4e-4 /
         -2.4e-5 [-0.0409321]; (0.5, 3, 0.3): -1.5e-3 / -1.8e-4 / -2.9e-5 [-0.0584722];
         SD1 L/a = 4: -1.5e-3 / -2.3e-4 / -4.4e-5 [-0.0383639]
  u_theta_45  SD4: -4.6e-3 / -8.2e-4 / -1.4e-4 [0.0889227]; SD1: -8.9e-4 / -1.5e-4 /
         -3.0e-5 [-0.0409356]; (0.5, 3, 0.3): -1.9e-3 / -2.9e-4 / -4.9e-5; SD1 L/a = 4:
         -1.6e-3 / -2.8e-4 / -5.3e-5
The Richardson extrapolates of the three grids lie within 2e-5 (relative) of box_theory
everywhere.

Tolerance: the FEM value on the finest grid must lie within tol = 3 |q_fine - q_medium| of
box_theory's (the Richardson estimate of the fine grid's error is |q_fine - q_medium| /
(2^p - 1), a third of that for p = 2, so the safety factor is about 9 on the error
estimate), floored at 2e-5 |q| (box_theory's own collocation accuracy, cf. the
coarse/fine check in test_box_theory.py); so does the Richardson extrapolate. The grids
must converge (|q_fine - q_medium| < |q_medium - q_coarse| / 2) and tol must be below
0.5 % of |q|, so that a 2 % error in box_theory fails by a factor of 4 or more (measured
tol: 2e-5 relative (the floor, E_x(0)) to 2.0e-3 (SD4's u_theta_45), 5e-4 typical).
``test_a_two_percent_error_fails`` checks that the comparison rejects references scaled by
1.02 and 0.98. Run time about 6 s (2 cores).
"""
from functools import lru_cache

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from sphehd import analytical as an
from sphehd import box_theory as bt

SAFETY, FLOOR, SENSITIVITY = 3.0, 2e-5, 0.005
NQ_STOKES = (8, 16, 32)
NQ_POTENTIAL = (16, 32, 64)

# 7-point degree-5 rule on the reference triangle (area 1/2)
_A1, _B1, _W1 = 0.059715871789770, 0.470142064105115, 0.132394152788506
_A2, _B2, _W2 = 0.797426985353087, 0.101286507323456, 0.125939180544827
QX = np.array([1 / 3, _B1, _A1, _B1, _B2, _A2, _B2])
QY = np.array([1 / 3, _B1, _B1, _A1, _B2, _B2, _A2])
QW = 0.5 * np.array([0.225, _W1, _W1, _W1, _W2, _W2, _W2])


def p2_shape(xi, eta):
    """P2 shape functions (vertices 0, 1, 2, then mid-edges 01, 12, 20), their xi and eta
    derivatives, and the barycentric (P1) functions, at the points (xi, eta)."""
    xi, eta = np.asarray(xi, float), np.asarray(eta, float)
    L = [1 - xi - eta, xi, eta]
    dL = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    N = np.stack([L[0] * (2 * L[0] - 1), L[1] * (2 * L[1] - 1), L[2] * (2 * L[2] - 1),
                  4 * L[0] * L[1], 4 * L[1] * L[2], 4 * L[2] * L[0]], -1)

    def deriv(k):
        one = np.ones_like(xi)
        return np.stack([(4 * L[a] - 1) * dL[a, k] for a in range(3)]
                        + [4 * (dL[a, k] * L[b] + L[a] * dL[b, k]) * one
                           for a, b in ((0, 1), (1, 2), (2, 0))], -1)
    return N, deriv(0), deriv(1), np.stack(L, -1)


def _jacobian_grad(Xe, Nxi, Neta):
    """det J and the maps (a, b) -> (d/dx, d/dy) of the reference derivatives a, b."""
    J11, J12 = Xe[:, :, 0] @ Nxi.T, Xe[:, :, 0] @ Neta.T
    J21, J22 = Xe[:, :, 1] @ Nxi.T, Xe[:, :, 1] @ Neta.T
    det = J11 * J22 - J12 * J21
    return det, (J22, -J21, -J12, J11)


class Mesh:
    """The body-fitted P2 mesh of the quarter box (see the module docstring)."""

    def __init__(self, nq, h):
        n_in, n_out = 3 * nq // 4, nq
        self.nq, self.h = nq, h
        dth = 0.5 * np.pi / nq
        NI, NJ = 2 * nq + 1, 2 * (n_in + n_out) + 1      # half-step node indices
        I, J = np.meshgrid(np.arange(NI), np.arange(NJ), indexing="ij")
        th = I * dth / 2
        Jif = 2 * n_in
        Rsq = h / np.maximum(np.cos(th), np.sin(th))
        r = np.where(J <= Jif, J / Jif, Rsq ** ((J - Jif) / (2.0 * n_out)))
        X = np.stack([r * np.cos(th), r * np.sin(th)], -1).reshape(-1, 2)
        g = np.arange(NI * NJ).reshape(NI, NJ)
        g[:, 0] = g[0, 0]                                 # one centre node
        elems, inside = [], []
        for i in range(nq):                               # centre fan
            a, b = 2 * i, 2 * i + 2
            elems.append([g[0, 0], g[a, 2], g[b, 2], g[a, 1], g[a + 1, 2], g[b, 1]])
            inside.append(True)
        for j in range(1, n_in + n_out):
            c, d = 2 * j, 2 * j + 2
            for i in range(nq):
                a, b = 2 * i, 2 * i + 2
                # A: (a,c) (b,c) (b,d), its edge v0-v1 on the ring J = c;
                # B: (a,c) (b,d) (a,d), its edge v1-v2 on the ring J = d
                elems.append([g[a, c], g[b, c], g[b, d], g[a + 1, c], g[b, c + 1],
                              g[a + 1, c + 1]])
                elems.append([g[a, c], g[b, d], g[a, d], g[a + 1, c + 1], g[a + 1, d],
                              g[a, c + 1]])
                inside += [j < n_in] * 2
        E = np.array(elems)
        used = np.unique(E)
        new = -np.ones(NI * NJ, int)
        new[used] = np.arange(len(used))
        self.E, self.inside = new[E], np.array(inside)
        self.X, self.theta = X[used], th.reshape(-1)[used]
        self.I, self.J = I.reshape(-1)[used], J.reshape(-1)[used]
        self.nn, self.Jif, self.Jmax = len(used), Jif, NJ - 1
        self.node45 = int(new[g[nq, Jif]])
        # element geometry at the quadrature points
        N, Nxi, Neta, self.L = p2_shape(QX, QY)
        det, (a11, a12, a21, a22) = _jacobian_grad(self.X[self.E], Nxi, Neta)
        self.Gx = (a11[..., None] * Nxi + a12[..., None] * Neta) / det[..., None]
        self.Gy = (a21[..., None] * Nxi + a22[..., None] * Neta) / det[..., None]
        self.wdet = QW * np.abs(det)
        # the interface edges: A elements of ring n_in (outside), B of ring n_in - 1
        first = nq + (n_in - 1) * 2 * nq
        self.if_out = first + 2 * np.arange(nq)
        self.if_in = first - 2 * nq + 2 * np.arange(nq) + 1
        gl, gw = np.polynomial.legendre.leggauss(6)
        t = self.t = 0.5 * (gl + 1)
        self.tw = 0.5 * gw
        self.psi = np.stack([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)], -1)
        dpsi = np.stack([4 * t - 3, 4 - 8 * t, 4 * t - 1], -1)
        self.edge_nodes = self.E[self.if_out][:, [0, 3, 1]]
        Xn = self.X[self.edge_nodes]
        self.xq = np.einsum("gk,ekd->egd", self.psi, Xn)
        dx = np.einsum("gk,ekd->egd", dpsi, Xn)
        self.ds = np.linalg.norm(dx, axis=-1)
        self.tau = dx / self.ds[..., None]                 # toward increasing theta
        self.nrm = np.stack([self.tau[..., 1], -self.tau[..., 0]], -1)   # outward
        self.thq = np.arctan2(self.xq[..., 1], self.xq[..., 0])
        for side in ("out", "in"):                       # both sides see the same points
            el, xi, eta = self._edge(side)
            xx = np.einsum("gk,ekd->egd", p2_shape(xi, eta)[0], self.X[self.E[el]])
            assert np.allclose(xx, self.xq)

    def _edge(self, side):
        t = self.t
        return (self.if_out, t, 0 * t) if side == "out" else (self.if_in, t, 1 - t)

    def grad_on_interface(self, u, side):
        """grad u at the interface Gauss points from the elements on ``side``."""
        el, xi, eta = self._edge(side)
        _, Nxi, Neta, _ = p2_shape(xi, eta)
        det, (a11, a12, a21, a22) = _jacobian_grad(self.X[self.E[el]], Nxi, Neta)
        ue = u[self.E[el]]
        da, db = ue @ Nxi.T, ue @ Neta.T
        return np.stack([(a11 * da + a12 * db) / det, (a21 * da + a22 * db) / det], -1)

    def grad_at_centre(self, u):
        _, Nxi, Neta, _ = p2_shape(np.zeros(1), np.zeros(1))
        el = np.arange(self.nq)                          # the fan, vertex 0 at the centre
        det, (a11, a12, a21, a22) = _jacobian_grad(self.X[self.E[el]], Nxi, Neta)
        ue = u[self.E[el]]
        da, db = ue @ Nxi.T, ue @ Neta.T
        return np.array([np.mean((a11 * da + a12 * db) / det),
                         np.mean((a21 * da + a22 * db) / det)])

    def mode(self, f, fun):
        """(1/pi) int_0^{2 pi} f fun(theta) d theta, from the quarter (f on the interface
        Gauss points, f fun even under both reflections)."""
        return 4 / np.pi * np.sum(self.tw * self.ds * f * fun(self.thq))


def _scatter(E, K):
    rows = np.repeat(E[:, :, None], E.shape[1], 2)
    cols = np.repeat(E[:, None, :], E.shape[1], 1)
    return rows.ravel(), cols.ravel(), K.ravel()


@lru_cache(maxsize=None)
def mesh(nq, h):
    return Mesh(nq, h)


@lru_cache(maxsize=None)
def potential(nq, h, R):
    """phi at the nodes of mesh(nq, h) for conductivity ratio R."""
    m = mesh(nq, h)
    wd = m.wdet * np.where(m.inside, R, 1.0)[:, None]
    K = np.einsum("eq,eqk,eql->ekl", wd, m.Gx, m.Gx) + \
        np.einsum("eq,eqk,eql->ekl", wd, m.Gy, m.Gy)
    r, c, v = _scatter(m.E, K)
    K = sp.csr_matrix((v, (r, c)), (m.nn, m.nn))
    phi = np.zeros(m.nn)
    electrode = (m.J == m.Jmax) & (m.I <= m.nq)          # x = L/2 (0 <= theta <= 45 deg)
    phi[electrode] = -h
    fixed = electrode | (m.I == 2 * m.nq) | (m.J == 0)   # and phi = 0 on x = 0
    free = ~fixed
    Kf = K[free]
    phi[free] = spla.spsolve(Kf[:, free].tocsc(), -Kf[:, fixed] @ phi[fixed])
    return phi


def electric(nq, h, S, R):
    """(f_n, f_t) at the interface Gauss points, the modes f_n2, f_t2 and E_x(0)."""
    m = mesh(nq, h)
    phi = potential(nq, h, R)
    Eb, Ed = -m.grad_on_interface(phi, "out"), -m.grad_on_interface(phi, "in")
    Erb, Etb = np.sum(Eb * m.nrm, -1), np.sum(Eb * m.tau, -1)
    Erd, Etd = np.sum(Ed * m.nrm, -1), np.sum(Ed * m.tau, -1)
    fn = 0.5 * (Erb**2 - Etb**2) - 0.5 * S * (Erd**2 - Etd**2)
    ft = Etb * Erb - S * Etd * Erd
    return {"fn": fn, "ft": ft, "f_n2": m.mode(fn, lambda t: np.cos(2 * t)),
            "f_t2": m.mode(ft, lambda t: np.sin(2 * t)),
            "E_centre": -m.grad_at_centre(phi)[0]}


class Stokes:
    """The factorised Taylor-Hood system of mesh(nq, h) for viscosity ratio M."""

    def __init__(self, nq, h, M):
        self.m = m = mesh(nq, h)
        nn, E = m.nn, m.E
        wd = m.wdet * np.where(m.inside, M, 1.0)[:, None]
        Kxx = np.einsum("eq,eqk,eql->ekl", wd, m.Gx, m.Gx)
        Kyy = np.einsum("eq,eqk,eql->ekl", wd, m.Gy, m.Gy)
        Kyx = np.einsum("eq,eqk,eql->ekl", wd, m.Gy, m.Gx)   # test d/dy, trial d/dx
        ux, uy = 2 * E, 2 * E + 1
        rr, cc, vv = [], [], []
        # 2 e(v):e(w) = 2 vx,x wx,x + 2 vy,y wy,y + (vx,y + vy,x)(wx,y + wy,x)
        for ri, ci, K in ((ux, ux, 2 * Kxx + Kyy), (uy, uy, 2 * Kyy + Kxx),
                          (ux, uy, Kyx), (uy, ux, np.transpose(Kyx, (0, 2, 1)))):
            rr.append(np.repeat(ri[:, :, None], 6, 2).ravel())
            cc.append(np.repeat(ci[:, None, :], 6, 1).ravel())
            vv.append(K.ravel())
        A = sp.csr_matrix((np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))),
                          (2 * nn, 2 * nn))
        V = E[:, :3]                                     # P1 pressure, one set per phase
        vin, vout = np.unique(V[m.inside]), np.unique(V[~m.inside])
        pid = -np.ones((2, nn), int)
        pid[0, vin] = np.arange(len(vin))
        pid[1, vout] = len(vin) + np.arange(len(vout))
        P = np.where(m.inside[:, None], pid[0][V], pid[1][V])
        npr = len(vin) + len(vout)
        Bx = -np.einsum("eq,qm,eql->eml", m.wdet, m.L, m.Gx)
        By = -np.einsum("eq,qm,eql->eml", m.wdet, m.L, m.Gy)
        prow = np.repeat(P[:, :, None], 6, 2).ravel()
        B = sp.csr_matrix((np.concatenate([Bx.ravel(), By.ravel()]),
                           (np.concatenate([prow, prow]),
                            np.concatenate([np.repeat(ux[:, None, :], 3, 1).ravel(),
                                            np.repeat(uy[:, None, :], 3, 1).ravel()]))),
                          (npr, 2 * nn))
        Lint = np.einsum("eq,qm->em", m.wdet, m.L)
        C = np.zeros((2, npr))                           # mean pressure of each phase
        np.add.at(C[0], P[m.inside].ravel(), Lint[m.inside].ravel())
        np.add.at(C[1], P[~m.inside].ravel(), Lint[~m.inside].ravel())
        # admissible velocity directions per node: the columns of T
        th = m.theta
        y0, x0 = m.I == 0, (m.I == 2 * m.nq) | (m.J == 0)
        iface = m.J == m.Jif
        free = ~((m.J == m.Jmax) | (m.J == 0) | (iface & (y0 | x0)))
        dirs = np.zeros((nn, 2, 2))
        has = np.zeros((nn, 2), bool)
        s = free & iface                                 # v = v_theta e_theta
        dirs[s, 0] = np.stack([-np.sin(th[s]), np.cos(th[s])], -1)
        has[s, 0] = True
        s = free & ~iface & y0                           # v_y = 0 on y = 0
        dirs[s, 0], has[s, 0] = (1.0, 0.0), True
        s = free & ~iface & ~y0 & x0                     # v_x = 0 on x = 0
        dirs[s, 0], has[s, 0] = (0.0, 1.0), True
        s = free & ~iface & ~y0 & ~x0
        dirs[s, 0], dirs[s, 1], has[s] = (1.0, 0.0), (0.0, 1.0), True
        nd, sl = np.nonzero(has)
        k = len(nd)
        T = sp.csr_matrix((np.concatenate([dirs[nd, sl, 0], dirs[nd, sl, 1]]),
                           (np.concatenate([2 * nd, 2 * nd + 1]),
                            np.concatenate([np.arange(k)] * 2))), (2 * nn, k))
        K = sp.bmat([[T.T @ A @ T, (B @ T).T, None], [B @ T, None, sp.csr_matrix(C).T],
                     [None, sp.csr_matrix(C), None]], format="csc")
        self.A, self.B, self.T, self.nr, self.npr = A, B, T, k, npr
        self.lu = spla.splu(K)
        self.iface_nodes = np.nonzero(iface)[0]

    def solve(self, ft):
        """Flow driven by the tangential traction ``ft`` (toward increasing theta) at the
        interface Gauss points: u_theta_2, u_theta_45 and [sigma_rr]_2."""
        m = self.m
        f = (m.tw * m.ds * ft)[..., None] * m.tau
        load = np.einsum("egd,gk->ekd", f, m.psi)
        b = np.zeros(2 * m.nn)
        np.add.at(b, 2 * m.edge_nodes, load[..., 0])
        np.add.at(b, 2 * m.edge_nodes + 1, load[..., 1])
        sol = self.lu.solve(np.concatenate([self.T.T @ b, np.zeros(self.npr + 2)]))
        u = self.T @ sol[:self.nr]
        p = sol[self.nr:self.nr + self.npr]
        reaction = (self.A @ u + self.B.T @ p - b).reshape(-1, 2)[self.iface_nodes]
        th = m.theta[self.iface_nodes]
        lam = reaction[:, 0] * np.cos(th) + reaction[:, 1] * np.sin(th)
        v = u.reshape(-1, 2)
        vt = np.sum(np.einsum("gk,ekd->egd", m.psi, v[m.edge_nodes]) * m.tau, -1)
        c = np.cos(m.theta[m.node45])
        return {"u_theta_2": m.mode(vt, lambda t: np.sin(2 * t)),
                "u_theta_45": float(v[m.node45] @ np.array([-c, c])),
                "sigma_rr_2": -4 / np.pi * np.sum(lam * np.cos(2 * th))}


@lru_cache(maxsize=None)
def stokes(nq, h, M):
    return Stokes(nq, h, M)


def converged_agreement(name, values, ref, nq, rows=None):
    """Check the three grids' values against box_theory's ``ref`` (module docstring);
    returns the message of the first failed check, or None."""
    qc, qm, qf = values
    d_cm, d_mf = qm - qc, qf - qm
    p = np.log2(abs(d_cm / d_mf)) if d_mf != 0 else np.inf
    q_ext = qf + d_mf / (2**p - 1) if np.isfinite(p) and p > 0 else qf
    tol = max(SAFETY * abs(d_mf), FLOOR * abs(ref))
    if rows is not None:
        rows.append(f"{name:28s} " + " ".join(f"{(q / ref - 1):+.2e}" for q in values)
                    + f"  ext {q_ext / ref - 1:+.1e}  p {p:.1f}  tol {tol / abs(ref):.1e}"
                    + f"  ref {ref:.6g}  (nq {nq})")
    if not abs(d_mf) < 0.5 * abs(d_cm):
        return f"{name}: the grids do not converge: {values}"
    if not tol < SENSITIVITY * abs(ref):
        return f"{name}: tolerance {tol:.3g} too loose against {ref:.6g}"
    if not abs(qf - ref) <= tol:
        return f"{name}: FEM {qf:.8g} (nq {nq[-1]}) vs box_theory {ref:.8g}, tol {tol:.2g}"
    if not abs(q_ext - ref) <= tol:
        return f"{name}: extrapolated {q_ext:.8g} vs box_theory {ref:.8g}, tol {tol:.2g}"
    return None


def check_convergence(name, values, ref, nq):
    rows = []
    msg = converged_agreement(name, values, ref, nq, rows)
    print(rows[0])
    assert msg is None, msg


CASES = [  # (S, R, M, L/a)
    pytest.param(0.5, 0.05, 1.0, 8.0, id="SD4"),
    pytest.param(0.5, 2.0, 1.0, 8.0, id="SD1"),
    pytest.param(0.5, 3.0, 0.3, 8.0, id="SD3-M0.3"),
    pytest.param(0.5, 2.0, 1.0, 4.0, id="SD1-L4"),
]


@pytest.mark.parametrize("S,R", [pytest.param(0.5, 0.05, id="SD4"),
                                 pytest.param(0.5, 2.0, id="SD1")])
def test_electric_traction_and_centre_field(S, R):
    """Step 1 alone: box_theory's f_n2, f_t2 and its interior field at the centre."""
    h = 4.0
    ref = bt.drop_in_box_linear(S, R, 1.0, 2 * h)
    ns, A, beta, _ = bt._potential(R, h, 24, 200)
    runs = [electric(nq, h, S, R) for nq in NQ_POTENTIAL]
    check_convergence(f"f_n2 S={S} R={R}", [r["f_n2"] for r in runs], ref["f_n2"], NQ_POTENTIAL)
    check_convergence(f"f_t2 S={S} R={R}", [r["f_t2"] for r in runs], ref["f_t2"], NQ_POTENTIAL)
    check_convergence(f"E_centre R={R}", [r["E_centre"] for r in runs], -A[0] * (1 + beta) / h,
           NQ_POTENTIAL)


@pytest.mark.parametrize("M", [1.0, 0.3, 10.0])
def test_imposed_traction_circulation(M):
    """Step 2 alone: f_t = sin 2 theta; the surface velocity's sin 2 theta mode over its
    unbounded value 1 / (4 (1 + M))."""
    vals = [stokes(nq, 4.0, M).solve(np.sin(2 * mesh(nq, 4.0).thq))["u_theta_2"]
            * 4 * (1 + M) for nq in NQ_STOKES]
    check_convergence(f"imposed circulation M={M}", vals, bt.imposed_traction_circulation(M, 8.0),
           NQ_STOKES)


@pytest.mark.parametrize("S,R,M,L", CASES)
def test_deformation_and_circulation(S, R, M, L):
    """Steps 1 and 2 chained, nothing taken from box_theory: D (= delta_2), u_theta_2 and
    u_theta_45 against box_theory's D_moments, u_theta_2 and u_theta_45."""
    h = L / 2
    ref = bt.drop_in_box_linear(S, R, M, L)
    D, u2, u45 = [], [], []
    for nq in NQ_STOKES:
        el = electric(nq, h, S, R)
        out = stokes(nq, h, M).solve(el["ft"])
        D.append((out["sigma_rr_2"] + el["f_n2"]) / 3.0)
        u2.append(out["u_theta_2"])
        u45.append(out["u_theta_45"])
    tag = f"S={S} R={R} M={M} L={L}"
    check_convergence("D " + tag, D, ref["D_moments"], NQ_STOKES)
    check_convergence("u_theta_2 " + tag, u2, ref["u_theta_2"], NQ_STOKES)
    check_convergence("u_theta_45 " + tag, u45, ref["u_theta_45"], NQ_STOKES)
    if L == 8.0 and (S, R, M) in ((0.5, 0.05, 1.0), (0.5, 2.0, 1.0)):
        # the box factors the presets quote: 0.764 (SD4) and 0.990 (SD1) of D_2D
        factor = 0.764 if R < 1 else 0.990
        assert D[-1] / an.D_2D(S, R, 1.0) == pytest.approx(factor, abs=0.002)


def test_a_two_percent_error_fails():
    """The comparison rejects box_theory values scaled by 1.02 or 0.98 (it can fail)."""
    h, S, R, M = 4.0, 0.5, 0.05, 1.0
    ref = bt.drop_in_box_linear(S, R, M, 2 * h)
    D, u2 = [], []
    for nq in NQ_STOKES:
        el = electric(nq, h, S, R)
        out = stokes(nq, h, M).solve(el["ft"])
        D.append((out["sigma_rr_2"] + el["f_n2"]) / 3.0)
        u2.append(out["u_theta_2"])
    circ = [stokes(nq, h, M).solve(np.sin(2 * mesh(nq, h).thq))["u_theta_2"] * 8
            for nq in NQ_STOKES]
    for values, value in ((D, ref["D_moments"]), (u2, ref["u_theta_2"]),
                          (circ, bt.imposed_traction_circulation(M, 2 * h))):
        assert converged_agreement("unscaled", values, value, NQ_STOKES) is None
        for factor in (1.02, 0.98):
            assert converged_agreement("scaled", values, factor * value, NQ_STOKES) \
                is not None
