import numpy as np
import pytest
import scipy.sparse as sp

from sphehd.linalg import LinearSolver, SolverError, solve


def poisson2d(n):
    e = np.ones(n)
    T = sp.diags([-e, 2 * e, -e], [-1, 0, 1], shape=(n, n))
    return (sp.kron(sp.eye(n), T) + sp.kron(T, sp.eye(n))).tocsr()


@pytest.mark.parametrize("method", ["cg", "bicgstab"])
@pytest.mark.parametrize("amg", ["sa", "rs"])
def test_solve_converges_and_reports(method, amg):
    A = poisson2d(30)
    x_true = np.random.default_rng(0).random(A.shape[0])
    b = A @ x_true
    x, info = solve(A, b, rtol=1e-10, method=method, amg=amg)
    assert np.linalg.norm(x - x_true) / np.linalg.norm(x_true) < 1e-7
    assert info.iterations > 0 and info.residual < 1e-9 and info.setup_s > 0


def test_nonconvergence_raises():
    A = poisson2d(30)
    s = LinearSolver("test", method="cg", rtol=1e-14, maxiter=1)
    with pytest.raises(SolverError, match="did not converge"):
        s.solve(A, np.ones(A.shape[0]))


def test_hierarchy_reused_then_rebuilt_by_age():
    A = poisson2d(20)
    s = LinearSolver("test", method="cg", rtol=1e-8, max_age=3)
    rebuilt = [s.solve(A, np.ones(A.shape[0]) * (k + 1))[1].rebuilt for k in range(7)]
    assert rebuilt == [True, False, False, True, False, False, True]


def test_parallel_vcycle_symmetric_thread_independent_and_effective():
    """The Numba V-cycle (hybrid Gauss-Seidel) is a symmetric operator (CG may use it),
    gives bitwise the same result on 1 and 2 threads, and preconditions CG about as
    well as pyamg's own cycle with the same smoothing sweeps (iterations within 2)."""
    import numba
    import scipy.sparse.linalg as spla

    from sphehd.amg import ParallelMatrix, ParallelVCycle
    from sphehd.linalg import _build_hierarchy
    A = poisson2d(60)
    ml = _build_hierarchy(A, "rs")
    M = ParallelVCycle(ml)
    rng = np.random.default_rng(1)
    u, v = rng.random(A.shape[0]), rng.random(A.shape[0])
    assert abs(u @ (M @ v) - v @ (M @ u)) <= 1e-12 * abs(u @ (M @ v))
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        y1 = M @ v
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        y2 = M @ v
    finally:
        numba.set_num_threads(old)
    assert np.array_equal(y1, y2)
    np.testing.assert_allclose(ParallelMatrix(A) @ v, A @ v, rtol=1e-14)
    b = A @ u
    counts = {}
    for name, prec in (("numba", M), ("pyamg", ml.aspreconditioner(cycle="V"))):
        its = [0]
        x, info = spla.cg(A, b, rtol=1e-10, M=prec, callback=lambda _x: its.__setitem__(0, its[0] + 1))
        assert info == 0
        counts[name] = its[0]
    assert counts["numba"] <= counts["pyamg"] + 2, counts


def test_extrapolated_warm_start_in_state():
    A = poisson2d(20)
    s = LinearSolver("test", method="cg", rtol=1e-10, extrapolate=True)
    for k in range(3):
        s.solve(A, np.ones(A.shape[0]) * (k + 1))
    st = s.state()
    assert "x_prev2" in st and "excess" in st
    t = LinearSolver("test", method="cg", rtol=1e-10, extrapolate=True)
    t.set_state(st)
    b = np.ones(A.shape[0]) * 4
    xa, ia = s.solve(A, b)
    xb, ib = t.solve(A, b)
    assert np.array_equal(xa, xb) and ia.iterations == ib.iterations


def test_amg_setup_failure_is_a_solver_error():
    A = poisson2d(20).tolil()
    A[5, :] = 0.0
    A[:, 5] = 0.0
    A = A.tocsr()
    with pytest.raises(SolverError, match="AMG set-up failed"):
        LinearSolver("bad", method="cg").solve(A, np.ones(A.shape[0]))


def test_pcg_matches_scipy_cg_and_is_thread_independent():
    """The Numba PCG takes SciPy's iterations (same stopping rule) to the same solution,
    bitwise the same on 1 and 2 threads."""
    import numba
    import scipy.sparse.linalg as spla

    from sphehd.amg import ParallelMatrix, ParallelVCycle, pcg
    from sphehd.linalg import _build_hierarchy
    A = poisson2d(50)
    M = ParallelVCycle(_build_hierarchy(A, "rs"))
    b = A @ np.random.default_rng(2).random(A.shape[0])
    its = [0]
    xs, info = spla.cg(A, b, rtol=1e-9, M=M, callback=lambda _x: its.__setitem__(0, its[0] + 1))
    old = numba.get_num_threads()
    try:
        out = []
        for t in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(t)
            out.append(pcg(ParallelMatrix(A), b, None, M, 1e-9, 0.0, 500))
    finally:
        numba.set_num_threads(old)
    (x1, n1, r1, ok1), (x2, n2, r2, ok2) = out
    assert ok1 and info == 0 and n1 == its[0]
    assert np.array_equal(x1, x2) and n1 == n2
    assert np.linalg.norm(x1 - xs) <= 1e-8 * np.linalg.norm(xs)
    assert r1 <= 1e-9 * np.linalg.norm(b)
    # the reported residual is the recursive one: within round-off of the true one
    assert abs(r1 - np.linalg.norm(b - A @ x1)) <= 1e-12 * np.linalg.norm(b)


def test_split_rows_keep_the_matrix_and_put_block_entries_first():
    from sphehd.amg import _Csr, _split
    A = sp.random(300, 300, density=0.05, random_state=3, format="csr")
    A = (A + A.T + sp.eye(300) * 50).tocsr()
    nb = 7
    S, dinv = _split(_Csr(A), nb)
    np.testing.assert_array_equal(dinv, 1.0 / A.diagonal())
    B = sp.csr_matrix((S.data, S.indices.astype(np.int64), S.indptr.astype(np.int64)),
                      shape=A.shape)
    assert abs(B - A).max() == 0.0
    n = A.shape[0]
    for blk in range(nb):
        lo, hi = blk * n // nb, (blk + 1) * n // nb
        for i in range(lo, hi):
            a, s, e = int(S.indptr[i]), int(S.split[i]), int(S.indptr[i + 1])
            inner, outer = S.indices[a:s], S.indices[s:e - 1]
            assert np.all((inner >= lo) & (inner < hi) & (inner != i))
            assert np.all((outer < lo) | (outer >= hi))
            assert S.indices[e - 1] == i


def test_missing_diagonal_is_refused_by_the_smoother():
    from sphehd.amg import _Csr, _split
    A = poisson2d(6).tolil()
    A[3, 3] = 0.0
    A = A.tocsr()
    A.eliminate_zeros()
    with pytest.raises(ValueError, match="diagonal"):
        _split(_Csr(A), 2)


def test_singular_neumann_system_converges_with_cg():
    """An all-Neumann (singular) Laplacian: the coarse pseudo-inverse cuts the constant
    mode (rcond), so CG converges on the consistent right-hand side."""
    n = 40
    e = np.ones(n)
    T = sp.diags([-e, 2 * e, -e], [-1, 0, 1], shape=(n, n)).tolil()
    T[0, 0] = T[-1, -1] = 1.0
    T = T.tocsr()
    A = (sp.kron(sp.eye(n), T) + sp.kron(T, sp.eye(n))).tocsr()
    b = np.random.default_rng(4).random(A.shape[0])
    x, info = solve(A, b, rtol=1e-10, method="cg", amg="rs", nullspace_constant=True)
    r = (b - b.mean()) - A @ x
    assert np.linalg.norm(r) <= 1e-9 * np.linalg.norm(b - b.mean())
    assert info.iterations < 30


def test_vcycle_arrays_round_trip_bitwise():
    """A hierarchy saved with ParallelVCycle.arrays (the checkpoint) and loaded with
    from_arrays applies bitwise the same cycle; the solver state carries it."""
    from sphehd.amg import ParallelVCycle
    A = poisson2d(40)
    s = LinearSolver("test", method="cg", amg="rs", rtol=1e-8)
    s.solve(A, np.ones(A.shape[0]))
    st = s.state()
    s2 = LinearSolver("test", method="cg", amg="rs", rtol=1e-8)
    s2.set_state(st)
    v = np.random.default_rng(6).random(A.shape[0])
    assert np.array_equal(s._M @ v, s2._M @ v)
    M3 = ParallelVCycle.from_arrays(s._M.arrays())
    assert np.array_equal(s._M @ v, M3 @ v)
    b = A @ v
    x1, i1 = s.solve(A, b)
    x2, i2 = s2.solve(A, b)
    assert np.array_equal(x1, x2) and i1.iterations == i2.iterations and not i2.rebuilt


def test_coupled_block_solve_converges_and_fails_by_name():
    """Two Helmholtz blocks tied by a nonsymmetric coupling (as the full viscous step):
    GMRES with the block AMG preconditioner solves it; a tolerance it cannot reach in
    its iteration budget is a SolverError that names the system."""
    from sphehd.linalg import solve_coupled
    A = (poisson2d(20) + 0.5 * sp.eye(400)).tocsr()
    n = A.shape[0]
    C = sp.random(n, n, density=0.01, random_state=1, format="csr") * 0.3

    def apply(u):
        return np.concatenate([A @ u[:n] + C @ u[n:], A @ u[n:] - C.T @ u[:n] + C @ u[:n]])
    x_true = np.random.default_rng(2).random(2 * n)
    b = apply(x_true)
    s = LinearSolver("coupled", method="cg", rtol=1e-10)
    x, info = solve_coupled(apply, A, b, np.zeros(2 * n), s, b_scale=float(np.linalg.norm(b)))
    assert np.linalg.norm(x - x_true) / np.linalg.norm(x_true) < 1e-7
    assert 0 < info.iterations < 60 and info.residual < 1e-9
    tight = LinearSolver("coupled", method="cg", rtol=1e-15, maxiter=2)
    with pytest.raises(SolverError, match="coupled.*did not converge"):
        solve_coupled(apply, A, b, np.zeros(2 * n), tight, restart=1)
