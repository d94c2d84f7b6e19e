"""A generic simulated real plant: any :class:`virhc.codegen.model.MechanicalModel` in continuous time.

:class:`virhc.host.plant.CranePlant` is the crane's own plant, written in pendulum coordinates.
:class:`ModelPlant` builds the same kind of plant from a model description: the dynamic
configurations follow the Euler-Lagrange equations of the model's Lagrangian, forces and
holonomic constraints, integrated with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10,
atol 1e-12); the kinematic configurations follow velocity servos (:mod:`virhc.host.servo`, one per
kinematic configuration) whose motion over a control period is known in closed form. The
interface is CranePlant's (``advance``, ``measure``, ``configs``, ``velocities``,
``discrete_state``, ``time``), so a host loop can drive either.

Equations. ``q = [q_d (nd dynamic), q_k (nk kinematic)]``, Lagrangian ``L(q, q')``, forces
``F(q, q')`` on the dynamic configurations, constraints ``h(q) = 0`` (nc, possibly none),
``J = dh/dq = [J_d, J_k]``, ``g = dL/dq'`` (the generalized momentum ``p_d = g_d``) and
``M = dg/dq'``. The servos give ``q_k, q_k', q_k''`` at every instant; the dynamic rows of the
Euler-Lagrange equations with a constraint force ``J_d^T lambda`` and the constraint twice
differentiated form the linear system, solved at every right-hand-side evaluation:

    [ M_dd  -J_d^T ] [ q_d'' ]   [ dL/dq_d + F_d - M_dk q_k'' - (dg_d/dq) q' ]
    [ J_d     0    ] [ lambda] = [ -J_k q_k'' - (d(J q')/dq) q'               ]

(``d/dt g_d = M_dd q_d'' + M_dk q_k'' + (dg_d/dq) q'``; rewritten with ``-J_d^T`` on the left
so the force is ``+J_d^T lambda`` on the right). The signs are :mod:`virhc.codegen.vi`'s: ``L = T - V``
and the forces enter as ``d/dt g_d = dL/dq_d + F_d`` (the VI's ``f^- = dt f`` adds to the
momentum). Only lambda's sign is a convention: the VI's multiplier is an impulse with the
opposite sign, ``lambda_VI ~ -dt lambda``. For the crane ``J_d = e_r`` (unit vector from the
robot to the payload), so the string tension is ``-lambda``.

All of ``M``, ``g``, ``J`` and the right-hand side are CasADi ``SX`` expressions with exact
derivatives, turned into ``ca.Function`` s once per model and parameter set (the parameters
substituted as constants) and evaluated numerically.

Constraint drift: the acceleration-level constraint lets ``h`` and ``J q'`` drift with the
integration error (~1e-12 per piece at these tolerances). At the end of every smooth piece
``q_d`` is projected back onto ``h = 0`` (Gauss-Newton, the minimum-norm correction) and
``q_d'`` onto ``J q' = 0``; ``max_constraint_drift`` is the largest ``|h|`` or ``|J q'|``
seen at an accepted solver step before projection.

Ideal servos (``tau = 0``, no acceleration limit) make ``q_k'`` jump at the start of a period.
The jump is resisted by a constraint impulse only: ``p_d+ = p_d- + J_d^T Lambda`` with
``J_d q_d'+ + J_k q_k'+ = 0``, solved for ``(q_d'+, Lambda)`` by Newton (one step when ``L``
is quadratic in ``q'``). For the crane this is CranePlant's rule (the payload keeps its
tangential velocity, the winch sets the radial one); without constraints (the pendulum on a
cart) the momentum ``p_theta`` is kept, as the VI keeps its discrete momentum.

Measurements: ``q`` at ``time - latency_s`` (the initial configuration before t = 0) plus
Gaussian noise per configuration; with probability ``dropout_prob`` a measurement is missing
(the last valid one is returned). Exactly CranePlant's semantics.

Parameters: ``params`` (default the model's) times ``config.param_scale`` per name, e.g.
``{"m": 1.1, "c": 2.0}`` for the crane's mismatch scenario (:func:`config_from_crane`).
"""
from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence, Union

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from virhc.codegen.model import MechanicalModel

from .servo import Piece, VelocityServo

RTOL, ATOL = 1e-10, 1e-12
CONSTRAINT_TOL = 1e-9  # how consistent q0 and qdot0 must be (in the constraint's units)
PROJECTION_TOL = 1e-15  # Gauss-Newton on h = 0 stops below this |h|
IMPULSE_MAX_ITER = 20

PerAxis = Union[float, Sequence[float]]


# --- configuration ------------------------------------------------------------------------
def _axis_values(value: PerAxis, name: str) -> tuple[float, ...]:
    """A servo setting as a tuple (one float means the same for every kinematic axis)."""
    if isinstance(value, (int, float)):
        return (float(value),)
    values = tuple(float(v) for v in value)
    if not values:
        raise ValueError(f"{name} must be a float or a non-empty tuple, got {value!r}")
    return values


@dataclass(frozen=True)
class ModelPlantConfig:
    """Servos, sensing and parameter mismatch of a :class:`ModelPlant` (cf. ``PlantConfig``).

    ``servo_tau`` (s, 0 = ideal), ``accel_max`` and ``speed_max`` (inf = none) are one value
    for every kinematic configuration or a tuple with one per kinematic configuration, in the
    configuration's units. ``noise_std`` has one entry per configuration (``q``'s order).
    ``param_scale`` maps parameter names to factors: true value = given value * factor.
    Sizes are checked against the model when a plant is built.
    """

    servo_tau: PerAxis
    accel_max: PerAxis
    speed_max: PerAxis
    noise_std: tuple[float, ...]
    latency_s: float
    dropout_prob: float
    param_scale: Mapping[str, float] = field(default_factory=dict)
    description: str = ""
    # The controller is told to plan within the servos' limits (CONFIGURE flags input_bounds,
    # virhc/host/prediction.py): servos whose acceleration limit the motion needs.
    plan_within_limits: bool = False

    def __post_init__(self):
        for name, ok, what in (("servo_tau", lambda v: math.isfinite(v) and v >= 0, "finite and >= 0"),
                               ("accel_max", lambda v: v > 0, "> 0 (inf = none)"),
                               ("speed_max", lambda v: v > 0, "> 0 (inf = none)")):
            raw = getattr(self, name)
            values = _axis_values(raw, name)
            if not all(ok(v) for v in values):
                raise ValueError(f"{name} must be {what}, got {raw!r}")
            object.__setattr__(self, name, values[0] if isinstance(raw, (int, float)) else values)
        noise = tuple(float(s) for s in self.noise_std)
        if not all(s >= 0 and math.isfinite(s) for s in noise):
            raise ValueError(f"noise_std must be finite values >= 0, got {self.noise_std!r}")
        object.__setattr__(self, "noise_std", noise)
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0):
            raise ValueError(f"latency_s must be finite and >= 0, got {self.latency_s!r}")
        if not 0 <= self.dropout_prob < 1:
            raise ValueError(f"dropout_prob must be in [0, 1), got {self.dropout_prob!r}")
        scale = dict(self.param_scale)
        for name, s in scale.items():
            if not (isinstance(s, (int, float)) and math.isfinite(s) and s >= 0):
                raise ValueError(f"param_scale[{name!r}] must be finite and >= 0, got {s!r}")
        # Read-only, so the frozen config cannot be changed through the mapping either.
        object.__setattr__(self, "param_scale", MappingProxyType({k: float(v) for k, v in scale.items()}))

    def servo_settings(self, nk: int) -> list[tuple[float, float, float]]:
        """``(tau, accel_max, speed_max)`` per kinematic configuration; checks tuple sizes."""
        per = []
        for name in ("servo_tau", "accel_max", "speed_max"):
            values = _axis_values(getattr(self, name), name)
            if len(values) == 1:
                values = values * nk
            if len(values) != nk:
                raise ValueError(f"{name} needs 1 or {nk} values (one per kinematic configuration), "
                                 f"got {len(values)}: {getattr(self, name)!r}")
            per.append(values)
        return list(zip(*per))


def config_from_crane(config) -> ModelPlantConfig:
    """The crane's :class:`virhc.host.plant.PlantConfig` as a ModelPlantConfig (m, c scaled)."""
    return ModelPlantConfig(servo_tau=config.servo_tau, accel_max=config.accel_max,
                            speed_max=config.speed_max, noise_std=tuple(config.noise_std),
                            latency_s=config.latency_s, dropout_prob=config.dropout_prob,
                            param_scale={"m": config.mass_scale, "c": config.damping_scale},
                            description=config.description, plan_within_limits=config.plan_within_limits)


# --- the model's continuous dynamics as numeric functions ---------------------------------
@dataclass(frozen=True)
class _Dynamics:
    """CasADi functions of one model at one parameter set (parameters are constants)."""

    nd: int
    nk: int
    nc: int
    # [q, qdot, qdd_k, f] -> [vec(A), b, h, J qdot] (f: the force inputs): the system in the docstring. One packed
    # input and output because the call overhead dominates a right-hand-side evaluation.
    accel: ca.Function
    geometry: ca.Function  # (q, qdot) -> (h, J, g_d, M_dd)
    energy: ca.Function  # (q, qdot) -> qdot . dL/dqdot - L
    output: ca.Function  # (q) -> y


_CACHE: dict[tuple, _Dynamics] = {}


def _dynamics(model: MechanicalModel, params: Mapping[str, float]) -> _Dynamics:
    """Build (once per model and parameter set) the functions the plant evaluates."""
    key = (model.fingerprint(), tuple(float(params[n]) for n in model.params))
    if key not in _CACHE:
        _CACHE[key] = _build_dynamics(model, params)
    return _CACHE[key]


def _build_dynamics(model: MechanicalModel, params: Mapping[str, float]) -> _Dynamics:
    nd, nk, nq = model.nd, model.nk, model.nq
    prm, p = model.symbolic_params()
    # dt is the VI's step; the continuous plant has none (any value would do).
    prm_value = ca.DM([0.0] + [float(params[n]) for n in model.params])
    q, qd, ak = ca.SX.sym("q", nq), ca.SX.sym("qdot", nq), ca.SX.sym("qdd_k", nk)
    fu = ca.SX.sym("f", model.nf)  # the force inputs, held over a command period

    lag = model.lagrangian(q, qd, p)
    g = ca.gradient(lag, qd)
    mass = ca.jacobian(g, qd)
    forces = model.forces_expr(q, qd, p, fu)
    if forces.numel() != nd:
        raise ValueError(f"model {model.name!r}: forces have {forces.numel()} entries, need nd = {nd}")
    h = model.constraints_expr(q, p)
    nc = int(h.numel())
    jac = ca.jacobian(h, q)
    j_d, j_k = jac[:, :nd], jac[:, nd:]
    m_dd, m_dk = mass[:nd, :nd], mass[:nd, nd:]

    lhs = ca.vertcat(ca.horzcat(m_dd, -j_d.T), ca.horzcat(j_d, ca.SX(nc, nc)))
    rhs = ca.vertcat(ca.gradient(lag, q)[:nd] + forces - m_dk @ ak - ca.jacobian(g[:nd], q) @ qd,
                     -j_k @ ak - ca.jacobian(jac @ qd, q) @ qd)
    energy = ca.dot(qd, g) - lag
    out = model.output_expr(q, p)

    def fn(name, ins, outs):
        outs = [ca.densify(ca.substitute(o, prm, prm_value)) for o in outs]
        return ca.Function(f"{model.name}_plant_{name}", ins, outs)

    return _Dynamics(nd, nk, nc,
                     accel=fn("accel", [ca.vertcat(q, qd, ak, fu)],
                              [ca.vertcat(ca.vec(lhs), rhs, h, jac @ qd)]),
                     geometry=fn("geometry", [q, qd], [h, jac, g[:nd], m_dd]),
                     energy=fn("energy", [q, qd], [energy]),
                     output=fn("output", [q], [out]))


def _np(dm, shape=None) -> np.ndarray:
    arr = dm.full() if isinstance(dm, ca.DM) else np.asarray(dm, dtype=float)
    return arr.reshape(-1) if shape is None else arr.reshape(shape)


# --- the plant ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Segment:
    """``[t0, t1]`` on which every servo is on one smooth piece; ``sol`` gives ``(q_d, q_d')``."""

    t0: float
    t1: float
    sol: object  # scipy OdeSolution
    pieces: tuple[Piece, ...]


class ModelPlant:
    """The true plant of ``model`` driven by velocity commands (see the module docstring).

    ``q0`` (nq) must satisfy the constraints and ``qdot0`` (nq, default rest) ``J qdot0 = 0``,
    both within 1e-9; ``params`` overrides the model's defaults (then ``config.param_scale``
    applies). Attributes: ``model``, ``config``, ``params`` (the true values), ``time``,
    ``max_constraint_drift`` and ``multiplier_min`` / ``multiplier_max`` (per constraint, the
    extremes of ``lambda`` at accepted solver steps; for the crane the tension is ``-lambda``).
    """

    def __init__(self, model: MechanicalModel, config: ModelPlantConfig, q0, qdot0=None,
                 seed: int = 0, params: Mapping[str, float] | None = None):
        self.model, self.config = model, config
        nd, nk, nq = model.nd, model.nk, model.nq
        self.params = true_params(model, config, params)
        self._fn = _dynamics(model, self.params)
        self.nc = self._fn.nc
        if len(config.noise_std) != nq:
            raise ValueError(f"noise_std needs {nq} values (one per configuration {model.configs}), "
                             f"got {len(config.noise_std)}: {config.noise_std!r}")
        servo_settings = config.servo_settings(nk)
        q0 = np.asarray(q0, dtype=float).reshape(-1)
        qdot0 = np.zeros(nq) if qdot0 is None else np.asarray(qdot0, dtype=float).reshape(-1)
        if q0.size != nq or qdot0.size != nq:
            raise ValueError(f"q0 and qdot0 must have {nq} entries {model.configs}, got {q0.size}, {qdot0.size}")
        if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qdot0))):
            raise ValueError(f"q0 and qdot0 must be finite, got {q0}, {qdot0}")
        self._check_consistent(q0, qdot0)
        # [q_d, q_d'], moved exactly onto the constraints (q0 may be off by up to 1e-9).
        self._y = self._project(q0[:nd], qdot0[:nd], q0[nd:], qdot0[nd:])
        self._servos = tuple(VelocityServo(tau, a_max, v_max, x, v) for (tau, a_max, v_max), x, v
                             in zip(servo_settings, q0[nd:], qdot0[nd:]))
        self._t = 0.0
        self._q_start = np.r_[self._y[:nd], q0[nd:]]
        self._history: deque[_Segment] = deque()
        self._rng = np.random.default_rng(seed)
        self._last_valid = np.zeros(nq)
        self._force = np.zeros(model.nf)  # the force inputs applied now (held per command)
        self.max_constraint_drift = 0.0
        self.multiplier_min = np.full(self.nc, math.inf)
        self.multiplier_max = np.full(self.nc, -math.inf)

    @classmethod
    def at_rest(cls, model: MechanicalModel, config: ModelPlantConfig, q_rest=None, seed: int = 0,
                params: Mapping[str, float] | None = None) -> "ModelPlant":
        """A plant standing still at ``q_rest`` (default: the model's rest configuration).

        The default needs the model to be the registered one of its name (the reference map
        is evaluated by :class:`virhc.codegen.api.DiscreteModel`), at the plant's true parameters.
        """
        if q_rest is None:
            from virhc.codegen.api import DiscreteModel
            from virhc.models import MODELS
            known = MODELS.get(model.name)
            if known is None or known.fingerprint() != model.fingerprint():
                raise ValueError(f"model {model.name!r} is not the registered one: pass q_rest")
            q_rest = DiscreteModel(model, 1.0, **true_params(model, config, params)).rest_configuration()
        return cls(model, config, q_rest, None, seed, params)

    # -- checks and projections --------------------------------------------------------
    def _check_consistent(self, q0: np.ndarray, qdot0: np.ndarray) -> None:
        if not self.nc:
            return
        h, jac, _, _ = self._geometry(q0, qdot0)
        i = int(np.argmax(np.abs(h)))
        if abs(h[i]) > CONSTRAINT_TOL:
            raise ValueError(f"q0 violates constraint {i} of model {self.model.name!r}: "
                             f"h[{i}] = {h[i]:.3g} (mismatch beyond {CONSTRAINT_TOL:g}) at q0 = {q0}")
        rate = jac @ qdot0
        i = int(np.argmax(np.abs(rate)))
        if abs(rate[i]) > CONSTRAINT_TOL:
            raise ValueError(f"qdot0 violates constraint {i} of model {self.model.name!r}: "
                             f"(J qdot0)[{i}] = {rate[i]:.3g} (mismatch beyond {CONSTRAINT_TOL:g}) "
                             f"at qdot0 = {qdot0}")

    def _geometry(self, q, qdot):
        nd, nc = self.model.nd, self.nc
        h, jac, g_d, m_dd = self._fn.geometry(q, qdot)
        return _np(h), _np(jac, (nc, len(q))), _np(g_d), _np(m_dd, (nd, nd))

    def _project(self, q_d, v_d, q_k, v_k) -> np.ndarray:
        """``[q_d, v_d]`` moved onto ``h = 0`` and ``J q' = 0`` by minimum-norm corrections.

        The drift is ~1e-12, so the metric of the correction does not matter; Gauss-Newton
        converges quadratically from there.
        """
        q_d, v_d = np.array(q_d, dtype=float), np.array(v_d, dtype=float)
        if not self.nc:
            return np.r_[q_d, v_d]
        nd = self.model.nd
        for _ in range(5):
            h, jac, _, _ = self._geometry(np.r_[q_d, q_k], np.r_[v_d, v_k])
            if np.max(np.abs(h)) <= PROJECTION_TOL:
                break
            j_d = jac[:, :nd]
            q_d = q_d - j_d.T @ np.linalg.solve(j_d @ j_d.T, h)
        _, jac, _, _ = self._geometry(np.r_[q_d, q_k], np.r_[v_d, v_k])
        j_d = jac[:, :nd]
        v_d = v_d - j_d.T @ np.linalg.solve(j_d @ j_d.T, jac @ np.r_[v_d, v_k])
        return np.r_[q_d, v_d]

    # -- true state now ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._t

    def configs(self) -> np.ndarray:
        """True ``q`` now (model.configs order)."""
        return np.r_[self._y[:self.model.nd], [s.x for s in self._servos]]

    def velocities(self) -> np.ndarray:
        """True ``qdot`` now (servo velocities before the next command)."""
        return np.r_[self._y[self.model.nd:], [s.v for s in self._servos]]

    def output(self) -> np.ndarray:
        """The tracked output ``y = model.output_expr(q)`` now."""
        return _np(self._fn.output(self.configs()))

    def momentum(self) -> np.ndarray:
        """Continuous momentum ``p_d = dL/dq_d'`` of the dynamic configurations now."""
        return self._geometry(self.configs(), self.velocities())[2]

    def discrete_state(self) -> np.ndarray:
        """True state in the controller's layout ``[q, p_d, q_k']``.

        The momentum is the continuous ``dL/dq_d'``, not the VI's discrete momentum
        ``D2 Ld(q_{k-1}, q_k)``, which differs by O(dt) impulses (see CranePlant).
        """
        return np.r_[self.configs(), self.momentum(), self.velocities()[self.model.nd:]]

    def energy(self) -> float:
        """The energy function ``q' . dL/dq' - L`` now.

        For ``L = T - V`` with ``T`` quadratic in ``q'`` this is ``T + V``. It is conserved
        when the forces vanish and the servos stand still (then the constraint forces do no
        work); moving servos and damping change it.
        """
        return float(self._fn.energy(self.configs(), self.velocities()))

    def constraint_forces(self) -> np.ndarray:
        """``lambda`` now (force ``J_d^T lambda`` on the dynamic configurations), with the
        servo accelerations of the current piece (0 before the first command)."""
        seg = self._history[-1] if self._history else None
        acc = [p.eval(self._t)[2] for p in seg.pieces] if seg else [0.0] * self.model.nk
        return self._solve(self.configs(), self.velocities(), np.array(acc))[1]

    # -- dynamics ------------------------------------------------------------------------
    def _solve(self, q, qdot, qdd_k):
        """``(q_d'', lambda)`` and the drift ``(h, J q')`` at one instant."""
        nd, nc = self.model.nd, self.nc
        n = nd + nc
        out = self._fn.accel(np.concatenate((q, qdot, qdd_k, self._force))).full().reshape(-1)
        lhs = out[:n * n].reshape(n, n, order="F")  # CasADi is column-major
        sol = np.linalg.solve(lhs, out[n * n:n * n + n])
        return sol[:nd], sol[nd:], out[n * n + n:n * n + n + nc], out[n * n + n + nc:]

    def _rhs(self, pieces: tuple[Piece, ...]):
        nd = self.model.nd

        def f(t, y):
            kin = np.array([p.eval(t) for p in pieces]).reshape(-1, 3)
            qdd_d = self._solve(np.concatenate((y[:nd], kin[:, 0])), np.concatenate((y[nd:], kin[:, 1])),
                                kin[:, 2])[0]
            return np.concatenate((y[nd:], qdd_d))
        return f

    def _jump(self, q_k: np.ndarray, v_k_old: np.ndarray, v_k_new: np.ndarray) -> None:
        """Ideal-servo velocity jump at ``q_k``: ``p_d`` changes by a constraint impulse only."""
        nd, nc = self.model.nd, self.nc
        q_d, v_d = self._y[:nd], self._y[nd:].copy()
        q = np.r_[q_d, q_k]
        p_old = self._geometry(q, np.r_[v_d, v_k_old])[2]
        lam = np.zeros(nc)
        tol = 1e-13 * (1.0 + np.max(np.abs(p_old)))
        for _ in range(IMPULSE_MAX_ITER):
            _, jac, g_d, m_dd = self._geometry(q, np.r_[v_d, v_k_new])
            j_d = jac[:, :nd]
            res = np.r_[g_d - p_old - j_d.T @ lam, jac @ np.r_[v_d, v_k_new]]
            if np.max(np.abs(res)) <= tol:
                break
            kkt = np.block([[m_dd, -j_d.T], [j_d, np.zeros((nc, nc))]])
            step = np.linalg.solve(kkt, res)
            v_d, lam = v_d - step[:nd], lam - step[nd:]
        else:
            raise RuntimeError(f"velocity jump: Newton on the momentum balance did not converge "
                               f"(residual {np.max(np.abs(res)):.3g})")
        self._y = np.r_[q_d, v_d]

    def advance(self, velocity_cmd, duration: float, force=None) -> None:
        """Hold the kinematic velocity command (nk values) and the force inputs ``force`` (nf
        values; a model without force inputs takes none) for ``duration`` s (0 does nothing)."""
        nd, nk, nf = self.model.nd, self.model.nk, self.model.nf
        cmd = np.asarray(velocity_cmd, dtype=float).reshape(-1)
        if cmd.size != nk:
            raise ValueError(f"velocity command must have {nk} entries {list(self.model.kinematic)}, "
                             f"got {cmd.size} values")
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"velocity command must be finite, got {cmd}")
        force = np.zeros(0) if force is None else np.asarray(force, dtype=float).reshape(-1)
        if force.size != nf or not np.all(np.isfinite(force)):
            raise ValueError(f"force inputs must be {nf} finite values {list(self.model.force_inputs)}, "
                             f"got {force}")
        self._force = force
        duration = float(duration)
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be finite and >= 0 s, got {duration!r}")
        if duration == 0:
            return
        t0, t1 = self._t, self._t + duration
        v_old = np.array([s.v for s in self._servos])
        # plan() moves the servos to the end of the period: the start is in the first pieces.
        plans = [s.plan(t0, v, duration) for s, v in zip(self._servos, cmd)]
        v_new = np.array([plan[0].v0 for plan in plans])
        if np.any(v_new != v_old):  # an ideal servo jumped: impulsive constraint force only
            self._jump(np.array([plan[0].x0 for plan in plans]), v_old, v_new)
        y = self._y
        breaks = sorted({t0, t1, *(p.t1 for plan in plans for p in plan)})
        for a, b in zip(breaks[:-1], breaks[1:]):
            if b <= a:
                continue
            pieces = tuple(next(p for p in plan if p.t0 <= a < p.t1) for plan in plans)
            sol = solve_ivp(self._rhs(pieces), (a, b), y, method="DOP853", rtol=RTOL, atol=ATOL,
                            dense_output=True)
            if not sol.success:
                raise RuntimeError(f"plant integration failed on [{a}, {b}]: {sol.message}")
            self._history.append(_Segment(a, b, sol.sol, pieces))
            self._track(sol, pieces)
            kin_end = np.array([p.eval(b) for p in pieces]).reshape(-1, 3)
            y = self._project(sol.y[:nd, -1], sol.y[nd:, -1], kin_end[:, 0], kin_end[:, 1])
        self._y = y
        self._t = t1
        # Keep enough dense output to serve the delayed measurement.
        cutoff = self._t - self.config.latency_s
        while len(self._history) > 1 and self._history[0].t1 < cutoff:
            self._history.popleft()

    def _track(self, sol, pieces: tuple[Piece, ...]) -> None:
        """Drift and constraint multipliers at the accepted solver steps of one piece."""
        if not self.nc:
            return
        nd = self.model.nd
        for t, y in zip(sol.t, sol.y.T):
            kin = np.array([p.eval(t) for p in pieces]).reshape(-1, 3)
            _, lam, h, rate = self._solve(np.r_[y[:nd], kin[:, 0]], np.r_[y[nd:], kin[:, 1]], kin[:, 2])
            self.max_constraint_drift = max(self.max_constraint_drift, float(np.max(np.abs(h))),
                                            float(np.max(np.abs(rate))))
            self.multiplier_min = np.minimum(self.multiplier_min, lam)
            self.multiplier_max = np.maximum(self.multiplier_max, lam)

    def _configs_at(self, t: float) -> np.ndarray:
        """True ``q`` at a past time ``t`` within the kept history (the start before t = 0)."""
        if not self._history or t < self._history[0].t0:
            if t <= 0 or not self._history:
                return self._q_start.copy()
            raise ValueError(f"t = {t} is older than the kept history (from {self._history[0].t0})")
        i = max(0, bisect.bisect_right([s.t0 for s in self._history], t) - 1)
        seg = self._history[i]
        t = min(t, seg.t1)
        q_d = seg.sol(t)[:self.model.nd]
        return np.r_[q_d, [p.eval(t)[0] for p in seg.pieces]]

    # -- sensing -------------------------------------------------------------------------
    def measure(self) -> tuple[bool, np.ndarray]:
        """``(valid, q)``: the sensors' ``q`` showing the plant ``latency_s`` ago.

        A dropout returns ``valid = False`` with the last valid measurement (zeros if none yet),
        never NaN. Both random draws happen on every call, so the noise sequence does not depend
        on which measurements drop out.
        """
        cfg = self.config
        dropped = self._rng.random() < cfg.dropout_prob
        noise = self._rng.standard_normal(self.model.nq) * np.asarray(cfg.noise_std)
        if dropped:
            return False, self._last_valid.copy()
        q = self._configs_at(self._t - cfg.latency_s) if cfg.latency_s > 0 else self.configs()
        self._last_valid = q + noise
        return True, self._last_valid.copy()


def true_params(model: MechanicalModel, config: ModelPlantConfig,
                 params: Mapping[str, float] | None) -> dict[str, float]:
    """The model's defaults, overridden by ``params``, times ``config.param_scale``."""
    given = dict(params or {})
    for what, names in (("params", given), ("param_scale", config.param_scale)):
        unknown = sorted(set(names) - set(model.params))
        if unknown:
            raise ValueError(f"{what} names unknown parameter(s) {unknown} of model {model.name!r}; "
                             f"known: {list(model.params)}")
    for name, value in given.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"params[{name!r}] must be a finite number, got {value!r}")
    values = {**model.params, **given}
    return {n: float(values[n]) * config.param_scale.get(n, 1.0) for n in model.params}
