"""Metrics of a generic model's closed-loop run (:class:`virhc.host.model_loop.ModelLoopResult`), and
the energy behaviour of its discrete maps.

* :func:`normed_cost`: the paper's normed cost for any model, the crane's
  :func:`virhc.host.metrics.normed_cost` written with the model's own reference map and sizes:

      ( sum_{k=0}^{M-1} [ 1/2 |x_k - xref_k|_Q^2 + 1/2 |u_k - uref_k|_R^2 ] + 1/2 |x_M - xref_M|_P^2 ) / (M + 1)

  ``x_k`` the plant's true state in the controller's layout ``[q, p_d, v_k]``, ``xref_k`` the
  reference configurations (the model's reference map of the output reference) with zero
  momenta and velocities, ``u_k`` the command in force for tick k (kinematic configurations
  for tick k+1, then force inputs), ``uref_k`` the reference's kinematic configurations at
  tick k+1 and zero force (what the firmware's reference input is). Weights: the run's
  CONFIGURE (``q_diag``, ``r_diag``, ``p_diag``). With output weights (``y_weight``,
  ``y_weight_terminal``) the sum has the output cost's terms too, as the optimizer's cost:
  ``1/2 |y(x_k, u_k) - y(xref_k, uref_k)|_W^2`` per tick and the terminal one at ``uref_{M-1}``.
* :func:`estimator_errors`: RMS of TELEMETRY's estimate minus the true state.
* :func:`prediction_errors`: what a discrete map predicts along the run: from every true
  state, the commands that were applied, over the horizon; its constraint drift ``|h(q)|``
  and its output error against what the plant did.
* :func:`undamped_energy`: a discrete map rolled out long from a swing, damping off, inputs
  held: does the swing's energy drift, and how much does it oscillate?
"""
from __future__ import annotations

import numpy as np

from virhc.codegen.api import VIStepError
from virhc.codegen.model import MechanicalModel

from .reference import BuiltinReference


def controller_params(model: MechanicalModel, configure) -> dict[str, float]:
    """The model parameters the controller ran with (CONFIGURE params, by name)."""
    return {name: float(v) for name, v in zip(model.params, configure.params)}


def reference_configs(model: MechanicalModel, result) -> np.ndarray:
    """The reference configurations of every row of ``result.y_ref`` (the controller's
    parameters and reference, through the model's reference map)."""
    ref = BuiltinReference(model, tuple(result.configure.reference), controller_params(model, result.configure))
    return ref.configs_of(result.y_ref)


def normed_cost_of(x_true: np.ndarray, u_cmd: np.ndarray, q_ref: np.ndarray, q_diag, r_diag, p_diag,
                   nd: int, output=None) -> float:
    """The normed cost (module docstring) of ``x_true`` (M+1, nx), ``u_cmd`` (M, nu) against
    ``q_ref`` (M+1, nq); ``nd`` dynamic configurations come first in ``q``. ``output``: None, or
    ``(cost_output, y_weight, y_weight_terminal)`` with ``cost_output(x, u) -> y``."""
    x_true, u_cmd, q_ref = (np.asarray(a, dtype=float) for a in (x_true, u_cmd, q_ref))
    nq = q_ref.shape[1]
    xref = np.zeros_like(x_true)
    xref[:, :nq] = q_ref
    uref = np.zeros_like(u_cmd)
    uref[:, :nq - nd] = q_ref[1:, nd:]  # force inputs: reference zero
    dx, du = x_true - xref, u_cmd - uref
    q, r, p = (np.asarray(w, dtype=float) for w in (q_diag, r_diag, p_diag))
    running = np.sum(dx[:-1] ** 2 * q) + np.sum(du**2 * r)
    total = running + np.sum(dx[-1] ** 2 * p)
    if output is not None:
        y, w, w_n = output
        w, w_n = np.asarray(w, dtype=float), np.asarray(w_n, dtype=float)
        m = len(u_cmd)
        for k in range(m):
            if np.any(w):
                e = y(x_true[k], u_cmd[k]) - y(xref[k], uref[k])
                total += float(e @ (w * e))
        if np.any(w_n) and m:
            e = y(x_true[m], uref[m - 1]) - y(xref[m], uref[m - 1])
            total += float(e @ (w_n * e))
    return float(0.5 * total / len(x_true))


def normed_cost(model: MechanicalModel, result) -> float:
    """The run's normed cost (module docstring), with the run's weights."""
    cfg = result.configure
    output = None
    if any(cfg.y_weight) or any(cfg.y_weight_terminal):
        from virhc.codegen.api import DiscreteModel

        dm = DiscreteModel(model, 1.0 / cfg.rate_hz, **controller_params(model, cfg))
        output = (dm.cost_output, cfg.y_weight, cfg.y_weight_terminal)
    return normed_cost_of(result.x_true, result.target, reference_configs(model, result), cfg.q_diag, cfg.r_diag,
                          cfg.p_diag, model.nd, output)


def true_states(dm, discretization: str, result) -> np.ndarray:
    """The plant's state at every tick in the map's own coordinates.

    An explicit map's momentum is the continuous one: the plant's ``x_true``. The VI's is the
    discrete ``D2 Ld(q_{k-1}, q_k)``, which differs from the continuous momentum by the
    constraint's impulse (at rest ``-dt/2 dV/dq``: for the crane at 2 Hz 0.3 N s against a
    swing's 0.1 N s); its state through the true configurations ``q_{k-1}``, ``q_k`` is what
    the runtime's ``state_through`` gives (the first tick: through ``q_0`` twice, the plant
    starts at rest).
    """
    if discretization not in ("vi", "vi-left"):
        return result.x_true
    model = dm.model
    nd, nk = model.nd, model.nk
    out = np.array(result.x_true, dtype=float)
    for k, q in enumerate(result.q_true):
        q_prev = result.q_true[max(k - 1, 0)]
        x1 = np.r_[q_prev, np.zeros(nd + nk)]
        u = np.r_[q[nd:], np.zeros(model.nf)]  # force inputs do not enter the state function
        w = np.r_[q[:nd], np.zeros(dm.nw - nd)]
        out[k] = np.asarray(dm.fn.state(x1, u, w, dm.prm)).reshape(-1)
    return out


def estimator_errors(model: MechanicalModel, result, discretization: str = "vi") -> dict[str, float | None]:
    """RMS over the ticks with an estimate of ``estimate - true state``: the configurations'
    (``configs``, in their units) and the whole state's (``state``, mixed units), the true
    state in the map's coordinates (:func:`true_states`).
    """
    from virhc.codegen.discretizations import load

    dm = load(model, discretization, float(result.t[1] - result.t[0]), **controller_params(model, result.configure))
    est, true = result.estimate, true_states(dm, discretization, result)[:-1]
    ok = np.all(np.isfinite(est), axis=1)
    if not ok.any():
        return {"configs": None, "state": None}
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged map's estimate: inf, not a warning
        d = est[ok] - true[ok]
        return _rms_errors(d, model.nq)


def _rms_errors(d: np.ndarray, nq: int) -> dict[str, float]:
    return {"configs": float(np.sqrt(np.mean(np.sum(d[:, :nq] ** 2, axis=1)))),
            "state": float(np.sqrt(np.mean(np.sum(d**2, axis=1))))}


def prediction_errors(model: MechanicalModel, result, discretization: str, horizon: int) -> dict:
    """Roll ``discretization`` (at the run's rate and the controller's parameters) out from the
    run's true state (in the map's coordinates, :func:`true_states`) at every tick over
    ``horizon`` steps with the commands that were applied (fewer near the end of the run).

    Returns ``constraint_drift``: max ``|h(q)|`` over every predicted state; ``rms_m`` /
    ``max_m``: the predicted output's distance from the plant's; ``failed``: rollouts that
    stopped on a step without a solution or diverged (a non-finite state, or one beyond
    ``DIVERGED_NORM``); their states until then count.
    """
    from virhc.codegen.discretizations import load

    dt = float(result.t[1] - result.t[0])
    dm = load(model, discretization, dt, **controller_params(model, result.configure))
    steps, nq = len(result.target), model.nq
    starts = true_states(dm, discretization, result)
    drift, errors, failed = 0.0, [], 0
    for k in range(steps):
        x = starts[k]
        if not np.all(np.isfinite(x)):
            continue
        for j in range(k, min(k + horizon, steps)):
            try:
                x = dm.step(x, result.target[j])
            except VIStepError:
                x = None
            if x is None or not np.all(np.isfinite(x)) or np.linalg.norm(x) > DIVERGED_NORM:
                failed += 1
                break
            q = x[:nq]
            h = dm.constraint(q)
            drift = max(drift, float(np.max(np.abs(h))) if h.size else 0.0)
            errors.append(float(np.linalg.norm(dm.output(q) - result.y_true[j + 1])))
    e = np.asarray(errors)
    with np.errstate(over="ignore"):  # a diverged map's error squares to inf: reported as such
        rms = float(np.sqrt(np.mean(e**2))) if e.size else None
    return {"constraint_drift": drift, "rms_m": rms,
            "max_m": float(e.max()) if e.size else None, "failed": failed}


# --- the energy behaviour of a map ---------------------------------------------------------
# The swing: the first dynamic configuration moved from rest by sin(0.4) (for the crane's 1 m
# string, 0.4 rad: the swing docs/discretizations.md releases), the others back onto h = 0.
SWING_OFFSET = float(np.sin(0.4))
# Windows the drift compares (averaged: a symplectic map's energy oscillates about its value).
ENERGY_WINDOW_S = 10.0
# A rollout whose state grows past this has diverged (the payload 1 km away for the crane).
DIVERGED_NORM = 1e3


def passive_force_params(model: MechanicalModel) -> list[str]:
    """The parameters the passive forces depend on (damping): zero them for an undamped run."""
    import casadi as ca

    prm, p = model.symbolic_params()
    q, qd = ca.SX.sym("q", model.nq), ca.SX.sym("qd", model.nq)
    f = model.forces_expr(q, qd, p, ca.SX.zeros(model.nf)) if model.nf else model.forces_expr(q, qd, p)
    return [n for n in model.params if ca.depends_on(f, p[n])]


def _jacobian(fun, x: np.ndarray, idx, eps: float = 1e-7) -> np.ndarray:
    base = fun(x)
    cols = []
    for i in idx:
        xp = x.copy()
        xp[i] += eps
        cols.append((fun(xp) - base) / eps)
    return np.stack(cols, axis=1)


def swing_start(dm) -> np.ndarray:
    """A configuration on ``h = 0``: rest, the first dynamic configuration moved by
    ``SWING_OFFSET``, the other dynamic ones corrected by Gauss-Newton (minimum norm)."""
    model = dm.model
    q = dm.rest_configuration().copy()
    q[0] += SWING_OFFSET
    free = list(range(1, model.nd))
    if dm.constraint(q).size == 0:
        return q
    if len(free) < dm.constraint(q).size:
        free = list(range(model.nd))  # not enough other coordinates: correct all of them
    for _ in range(20):
        h = dm.constraint(q)
        if np.max(np.abs(h)) < 1e-14:
            break
        j = _jacobian(dm.constraint, q, free)
        q[free] -= j.T @ np.linalg.solve(j @ j.T, h)
    return q


def step_energies(dm, qs: np.ndarray) -> np.ndarray:
    """The energy of every step between consecutive configurations ``qs`` (rows): at the mean
    configuration with the mean velocity. It needs no momentum, so it is the same measure for
    every map (a map's momentum convention differs: the VI's discrete momentum agrees with the
    continuous one only to O(dt^2), which at 2 Hz on the crane is no longer small)."""
    mid, vel = 0.5 * (qs[1:] + qs[:-1]), np.diff(qs, axis=0) / dm.dt
    return np.array([dm.energy(q, v) for q, v in zip(mid, vel)])


def undamped_energy(model: MechanicalModel, discretization: str, rate_hz: float, duration_s: float = 200.0,
                    params=None) -> dict:
    """Roll ``discretization`` at ``rate_hz`` out for ``duration_s`` from :func:`swing_start`
    released with zero momentum, passive forces off, the inputs held.

    The swing's energy per step ``e = (E - E_rest) / (E_0 - E_rest)`` (:func:`step_energies`;
    1 as released, 0 at rest) over the first and the last ``ENERGY_WINDOW_S``:
    ``energy_drift`` is the change of its mean between them (0: none, -1: all gone),
    ``energy_end`` its mean in the last, ``energy_oscillation`` its range in the first;
    ``amplitude_ratio`` is the largest output distance from rest in the last window over that
    in the first. A rollout whose step fails or whose state passes ``DIVERGED_NORM`` gives
    ``diverged_at_s`` and none of these.
    """
    from virhc.codegen.discretizations import load

    given = {**(params or {}), **{n: 0.0 for n in passive_force_params(model)}}
    dm = load(model, discretization, 1.0 / rate_hz, **given)
    q0 = swing_start(dm)
    nd, nq = model.nd, model.nq
    q_rest = dm.rest_configuration()
    e_rest, e0 = dm.energy(q_rest, np.zeros(nq)), dm.energy(q0, np.zeros(nq))
    y_rest = dm.output(q_rest)
    x = dm.state_from_continuous(q0, np.zeros(nq))
    u = np.r_[q0[nd:], np.zeros(model.nf)]
    steps = int(round(duration_s * rate_hz))
    qs = [q0]
    result = {"discretization": discretization, "rate_hz": rate_hz, "duration_s": duration_s,
              "swing_start": [float(v) for v in q0], "diverged_at_s": None, "energy_drift": None,
              "energy_end": None, "energy_oscillation": None, "amplitude_ratio": None}
    for k in range(1, steps + 1):
        try:
            x = dm.step(x, u)
        except VIStepError:
            x = None
        if x is None or not np.all(np.isfinite(x)) or np.linalg.norm(x) > DIVERGED_NORM:
            return {**result, "diverged_at_s": k / rate_hz}
        qs.append(x[:nq])
    qs = np.asarray(qs)
    e = (step_energies(dm, qs) - e_rest) / (e0 - e_rest)
    a = np.array([np.linalg.norm(dm.output(q) - y_rest) for q in qs])
    window = max(1, int(round(min(ENERGY_WINDOW_S, duration_s / 2) * rate_hz)))
    first, last = e[:window], e[-window:]
    return {**result, "energy_drift": float(last.mean() - first.mean()), "energy_end": float(last.mean()),
            "energy_oscillation": float(first.max() - first.min()),
            "amplitude_ratio": float(a[-window:].max() / a[:window].max())}


__all__ = ["controller_params", "estimator_errors", "normed_cost", "normed_cost_of",
           "passive_force_params", "prediction_errors", "reference_configs", "step_energies", "swing_start", "true_states",
           "undamped_energy"]
