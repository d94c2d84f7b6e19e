"""The C++ Riccati code against SciPy (DARE) and a brute-force solve of a small LQ."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from optimizer_problems import WEIGHTS_Q, WEIGHTS_R, OptimizerDriver


def _core(built):
    return OptimizerDriver(built).core


@pytest.mark.parametrize("rate", [6.0, 10.0, 30.0])
def test_lqr_gain_matches_scipy_dare(built, rate):
    q_eq = [0.0, 0.0, 0.0, 1.0]
    rows = _core(built).dare(1.0 / rate, WEIGHTS_Q, WEIGHTS_R, np.array(q_eq))
    assert "K" in rows, rows
    K, A, B = rows["K"], rows["A"], rows["B"]
    assert K.shape == (2, 8) and A.shape == (8, 8) and B.shape == (8, 2)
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
    dU, dX = _core(built).lq(A, B, q, r, Qs, Ss, Rs, QN)
    assert dU.shape == (N, nu) and dX.shape == (N + 1, nx)
    dU_ref, dX_ref = _brute_force_lq(A, B, q, r, Qs, Ss, Rs, QN)
    assert np.abs(dU - dU_ref).max() <= 1e-9 * max(1.0, np.abs(dU_ref).max())
    assert np.abs(dX - dX_ref).max() <= 1e-9 * max(1.0, np.abs(dX_ref).max())


def test_lq_without_a_minimizer_is_reported(built):
    N, nx, nu = 2, 8, 2
    eye = np.eye(nx)
    A = np.array([eye] * N)
    B = np.zeros((N, nx, nu))
    Rs = np.array([-np.eye(nu)] * N)  # negative curvature in u: no minimizer
    with pytest.raises(RuntimeError, match="not positive definite"):
        _core(built).lq(A, B, np.zeros((N + 1, nx)), np.zeros((N, nu)), np.array([eye] * N), np.zeros((N, nx, nu)),
                        Rs, eye)
