"""The C++ Riccati code against SciPy (DARE) and a brute-force solve of a small LQ."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from optimizer_problems import WEIGHTS_Q, WEIGHTS_R, OptimizerDriver


def _rows(built, request):
    return {row[0]: row[1:] for row in OptimizerDriver(built).run(request)}


@pytest.mark.parametrize("rate", [6.0, 10.0, 30.0])
def test_lqr_gain_matches_scipy_dare(built, rate):
    q_eq = [0.0, 0.0, 0.0, 1.0]
    nums = np.r_[WEIGHTS_Q, WEIGHTS_R, q_eq]
    rows = _rows(built, f"dare {1.0 / rate!r} " + " ".join(repr(float(v)) for v in nums))
    assert "K" in rows, rows
    K = np.array(rows["K"], float).reshape(2, 8)
    A = np.array(rows["A"], float).reshape(8, 8)
    B = np.array(rows["B"], float).reshape(8, 2)
    # The linearization the C++ used is the one the Python API gives.
    from virhc import codegen
    mdl = codegen.load_model("crane", dt=1.0 / rate)
    x_eq = mdl.rest_state(q_eq)
    A_py, B_py = mdl.linearize(x_eq, q_eq[2:])
    assert np.allclose(A, A_py, atol=1e-12) and np.allclose(B, B_py, atol=1e-12)
    Q, R = np.diag(WEIGHTS_Q), np.diag(WEIGHTS_R)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K_ref = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    assert np.abs(K - K_ref).max() <= 1e-7 * max(1.0, np.abs(K_ref).max())
    # The closed loop is stable.
    assert np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0


def _brute_force_lq(A, B, q, r, Qs, Ss, Rs, QN):
    """Minimize the LQ over dU directly: dX is linear in dU, the cost quadratic."""
    N, nx, nu = len(A), A.shape[1], B.shape[2]
    # dX_k = sum_j M[k, j] dU_j
    M = np.zeros((N + 1, N, nx, nu))
    for k in range(1, N + 1):
        M[k, :k] = np.einsum("ij,kjl->kil", A[k - 1], M[k - 1, :k])
        M[k, k - 1] = B[k - 1]
    H = np.zeros((N * nu, N * nu))
    g = np.zeros(N * nu)
    for k in range(N + 1):
        Mk = M[k].transpose(1, 0, 2).reshape(nx, N * nu)
        Qk = QN if k == N else Qs[k]
        H += Mk.T @ Qk @ Mk
        g += Mk.T @ q[k]
        if k < N:
            E = np.zeros((nu, N * nu))
            E[:, k * nu:(k + 1) * nu] = np.eye(nu)
            H += E.T @ Rs[k] @ E + Mk.T @ Ss[k] @ E + E.T @ Ss[k].T @ Mk
            g += E.T @ r[k]
    dU = np.linalg.solve(H, -g).reshape(N, nu)
    dX = np.zeros((N + 1, nx))
    for k in range(N):
        dX[k + 1] = A[k] @ dX[k] + B[k] @ dU[k]
    return dU, dX


def test_lq_recursion_matches_a_brute_force_solve(built):
    rng = np.random.default_rng(4)
    N, nx, nu = 6, 8, 2
    A = rng.normal(0, 0.4, (N, nx, nx)) + np.eye(nx)
    B = rng.normal(0, 1, (N, nx, nu))
    q = rng.normal(0, 1, (N + 1, nx))
    r = rng.normal(0, 1, (N, nu))

    def spd(n):
        L = rng.normal(0, 1, (n, n))
        return L @ L.T + n * np.eye(n)

    Qs = np.array([spd(nx) for _ in range(N)])
    Rs = np.array([spd(nu) for _ in range(N)])
    Ss = rng.normal(0, 0.3, (N, nx, nu))
    QN = spd(nx)
    cm = lambda a: np.concatenate([np.ravel(m, order="F") for m in a])
    nums = np.concatenate([cm(A), cm(B), q.ravel(), r.ravel(), cm(Qs), cm(Ss), cm(Rs), np.ravel(QN, order="F")])
    rows = _rows(built, f"lq {N} " + " ".join(repr(float(v)) for v in nums))
    dU = np.array(rows["dU"], float).reshape(N, nu)
    dX = np.array(rows["dX"], float).reshape(N + 1, nx)
    dU_ref, dX_ref = _brute_force_lq(A, B, q, r, Qs, Ss, Rs, QN)
    assert np.abs(dU - dU_ref).max() <= 1e-9 * max(1.0, np.abs(dU_ref).max())
    assert np.abs(dX - dX_ref).max() <= 1e-9 * max(1.0, np.abs(dX_ref).max())


def test_lq_without_a_minimizer_is_reported(built):
    N, nx, nu = 2, 8, 2
    eye = np.eye(nx)
    A = np.array([eye] * N)
    B = np.zeros((N, nx, nu))
    Rs = np.array([-np.eye(nu)] * N)  # negative curvature in u: no minimizer
    cm = lambda a: np.concatenate([np.ravel(m, order="F") for m in a])
    nums = np.concatenate([cm(A), cm(B), np.zeros((N + 1) * nx), np.zeros(N * nu), cm(np.array([eye] * N)),
                           cm(np.zeros((N, nx, nu))), cm(Rs), np.ravel(eye)])
    rows = _rows(built, f"lq {N} " + " ".join(repr(float(v)) for v in nums))
    assert "error" in rows and rows["error"] == ["not-positive-definite"]
