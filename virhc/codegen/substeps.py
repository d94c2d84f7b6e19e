"""K VI steps per control interval: the Python twin of the chaining in runtime/core/model.cpp.

Substep ``j`` of ``K`` steps over ``dt / K`` with the kinematic inputs at ``q + (j / K)(u - q)``
(``q`` the kinematic configuration in the interval's state ``x``: a straight path to the
commanded configuration at the interval's speed) and the force inputs held. The last substep
takes ``u`` itself. The map of the interval is the composition, and its derivatives are the
composition's: ``A, B`` by the chain rule, and the second-order term of ``z^T f`` as the sum over
the substeps of ``J_j^T [l_j^T D^2 f_j] J_j``, with ``l_K = z``, ``l_{j-1} = A_j^T l_j`` and
``J_j`` the Jacobian of substep ``j``'s ``(state, input)`` by ``(x, u)`` (the inputs are affine in
``(x, u)``, so no other term).
"""
from __future__ import annotations

import numpy as np


class SubstepModel:
    """A model over one control interval of ``k`` steps of ``substep`` (a :class:`DiscreteModel`,
    or one wrapped by :class:`ServoLagModel`, at ``dt / k``).

    ``w`` of the interval is the ``k`` substep solutions, flattened (``k * nw`` numbers, substep
    after substep: the layout of the firmware's StepSolution). Every other attribute is the
    substep model's, except ``dt`` (the interval's).
    """

    def __init__(self, substep, k: int):
        k = int(k)
        if k < 1:
            raise ValueError(f"substeps must be at least 1, got {k}")
        self.base, self.k = substep, k
        self.dt = substep.dt * k
        self.nw = substep.nw * k
        nk = len(substep.model.kinematic)
        self.nk = nk
        self.q_rows = substep.nq - nk + np.arange(nk)
        nx, nu = substep.nx, substep.nu
        # E_j = d u_j / d(x, u), one (nu, nx + nu) matrix per substep.
        self.E = []
        for j in range(1, k + 1):
            c = j / k
            e = np.zeros((nu, nx + nu))
            e[:, nx:] = np.eye(nu)
            if j < k:
                for i in range(nk):
                    e[i, self.q_rows[i]] = 1.0 - c
                    e[i, nx + i] = c
            self.E.append(e)

    def __getattr__(self, name):
        return getattr(self.base, name)

    def __repr__(self) -> str:
        return f"SubstepModel({self.base!r}, k={self.k})"

    def inputs(self, x, u) -> list[np.ndarray]:
        """Each substep's input (the last one is ``u``)."""
        x, u = np.asarray(x, float), np.asarray(u, float)
        out = []
        for j in range(1, self.k + 1):
            if j == self.k:
                out.append(u.copy())
                continue
            uj = u.copy()
            c = j / self.k
            q = x[self.q_rows]
            uj[:self.nk] = q + c * (u[:self.nk] - q)
            out.append(uj)
        return out

    def _ws(self, w):
        return np.asarray(w, float).reshape(self.k, self.base.nw)

    def _states(self, x, u, w):
        """The substeps' start states, inputs and solutions."""
        us, ws = self.inputs(x, u), self._ws(w)
        xs = [np.asarray(x, float)]
        for j in range(self.k - 1):
            xs.append(self.base.state(xs[j], us[j], ws[j]))
        return xs, us, ws

    def solve(self, x, u) -> tuple[np.ndarray, int]:
        """The substeps' converged solutions (flattened) and their Newton iterations in all."""
        us = self.inputs(x, u)
        xj, ws, iterations = np.asarray(x, float), [], 0
        for uj in us:
            wj, it = self.base.solve(xj, uj)
            ws.append(wj)
            iterations += it
            xj = self.base.state(xj, uj, wj)
        return np.concatenate(ws), iterations

    def state(self, x, u, w) -> np.ndarray:
        xs, us, ws = self._states(x, u, w)
        return self.base.state(xs[-1], us[-1], ws[-1])

    def step(self, x, u) -> np.ndarray:
        w, _ = self.solve(x, u)
        return self.state(x, u, w)

    def linearize(self, x, u, w=None) -> tuple[np.ndarray, np.ndarray]:
        w = self.solve(x, u)[0] if w is None else w
        xs, us, ws = self._states(x, u, w)
        nx = self.base.nx
        J = np.eye(nx, nx + self.base.nu)  # d x_j / d(x, u)
        for j in range(self.k):
            a, b = self.base.linearize(xs[j], us[j], ws[j])
            J = a @ J + b @ self.E[j]
        return J[:, :nx], J[:, nx:]

    def hessian_z(self, x, u, z, w=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.solve(x, u)[0] if w is None else w
        xs, us, ws = self._states(x, u, w)
        nx, nu = self.base.nx, self.base.nu
        lin = [self.base.linearize(xs[j], us[j], ws[j]) for j in range(self.k)]
        lam = [None] * self.k
        lam[-1] = np.asarray(z, float)
        for j in range(self.k - 1, 0, -1):
            lam[j - 1] = lin[j][0].T @ lam[j]
        H = np.zeros((nx + nu, nx + nu))
        P = np.eye(nx, nx + nu)
        for j in range(self.k):
            hxx, hxu, huu = self.base.hessian_z(xs[j], us[j], lam[j], ws[j])
            Hj = np.block([[hxx, hxu], [hxu.T, huu]])
            Jj = np.vstack([P, self.E[j]])
            H += Jj.T @ Hj @ Jj
            a, b = lin[j]
            P = a @ P + b @ self.E[j]
        return H[:nx, :nx], H[:nx, nx:], H[nx:, nx:]
